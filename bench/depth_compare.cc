#include "bench/depth_compare.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>

#include "absl/strings/str_format.h"
#include "bench/bench_scene.h"
#include "render/depth_fusion.h"
#include "scene/io/synth.h"

namespace ibr {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// A scene's references as the estimators take them, rendered only where
// needed (the samples, the maps computed and their neighbours).
struct Views {
  SynthPreset preset;
  std::vector<DepthView> views;
  std::vector<cv::Mat> truth;

  void Render(size_t i) {
    if (!views[i].grey.empty()) return;
    cv::Mat bgr, grey;
    RenderSynthView(*preset.world, views[i].camera, 2, &bgr, &truth[i],
                    preset.references[i].photometry);
    views[i] = DepthViewOf(views[i].camera, bgr, truth[i]);
  }
};

// Surface pixels of the truth: within 1%, confident, both.
struct Counts {
  double surface = 0, within = 0, confident = 0, confident_within = 0;
  void Add(const ReferenceDepth& map, const cv::Mat& truth) {
    for (int r = 0; r < truth.rows; ++r) {
      for (int c = 0; c < truth.cols; ++c) {
        const float t = truth.at<float>(r, c);
        if (!(t > 0)) continue;
        const bool right = std::abs(map.depth.at<float>(r, c) - t) <= 0.01f * t;
        const bool sure = map.confidence.at<float>(r, c) > 0;
        ++surface;
        within += right;
        confident += sure;
        confident_within += right && sure;
      }
    }
  }
};

const char* NameOf(DepthEstimator e) {
  return e == DepthEstimator::kPatchMatch ? "patchmatch" : "sweep";
}

}  // namespace

std::vector<DepthCompareRow> CompareDepthEstimators(
    const DepthCompareOptions& options, const std::vector<ReferenceDepthOptions>& estimators) {
  std::vector<std::string> scenes = options.scenes;
  if (scenes.empty()) scenes = {"corridor", "orbit", "object", "forward"};
  std::vector<DepthCompareRow> rows;
  for (const std::string& name : scenes) {
    Views v{*MakeSynthPreset(name, options.width, options.height), {}, {}};
    for (const NamedCamera& reference : v.preset.references) {
      v.views.push_back({reference.camera, {}, {1, 2}});
    }
    v.truth.resize(v.views.size());
    const int n = static_cast<int>(v.views.size());
    const int neighbours = estimators.front().neighbours;
    std::vector<int> samples;
    for (int s = 0; s < std::min(options.samples, n); ++s)
      samples.push_back(s * n / options.samples);
    // The maps: the samples and their neighbours; each map's own neighbours rendered too.
    std::set<int> computed(samples.begin(), samples.end());
    for (int s : samples) {
      v.Render(s);
      for (int j : SelectDepthNeighbours(v.views, s, neighbours)) computed.insert(j);
    }
    std::map<int, std::vector<int>> matched;
    for (int j : computed) {
      v.Render(j);
      matched[j] = SelectDepthNeighbours(v.views, j, neighbours);
      for (int k : matched[j]) v.Render(k);
    }
    for (const ReferenceDepthOptions& o : estimators) {
      std::vector<ReferenceDepth> maps(v.views.size());
      const auto start = Clock::now();
      for (int j : computed) {
        auto map = EstimateReferenceDepth(v.views, j, matched[j], o);
        if (map.ok()) maps[j] = *std::move(map);
      }
      const double photometric = MsSince(start);
      ApplyGeometricConsistency(v.views, maps, o);
      const double total = MsSince(start);
      std::vector<ReferenceDepth> filled = maps;  // deep: fusion writes into its maps
      for (ReferenceDepth& map : filled) {
        map.depth = map.depth.clone();
        map.confidence = map.confidence.clone();
        map.provenance = map.provenance.clone();
      }
      FuseAndCompleteDepthMaps(v.views, filled, DepthFusionOptions());
      const double fusion = MsSince(start) - total;
      Counts counts, after;
      for (int s : samples) {
        if (maps[s].depth.empty()) continue;
        counts.Add(maps[s], v.truth[s]);
        after.Add(filled[s], v.truth[s]);
      }
      const double m = static_cast<double>(computed.size());
      rows.push_back({name, NameOf(o.estimator), static_cast<int>(computed.size()),
                      counts.surface > 0 ? counts.within / counts.surface : 0,
                      counts.confident > 0 ? counts.confident_within / counts.confident : 0,
                      counts.surface > 0 ? counts.confident / counts.surface : 0,
                      after.surface > 0 ? after.confident_within / after.surface : 0, total / m,
                      photometric / m, fusion / m});
    }
  }
  return rows;
}

std::string DepthCompareTable(const std::vector<DepthCompareRow>& rows) {
  std::string out =
      "| scene | estimator | within 1%, all | within 1%, confident | confident | shipped within "
      "1% after fusion and completion | ms/ref | ms/ref before consistency | ms/ref fusion and "
      "completion | maps |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const DepthCompareRow& r : rows) {
    out += absl::StrFormat("| %s | %s | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.0f | %.0f | %.0f | %d |\n",
                           r.scene, r.estimator, 100 * r.within, 100 * r.confident_within,
                           100 * r.confident, 100 * r.shipped_within, r.ms_per_reference,
                           r.ms_photometric, r.ms_fusion, r.maps);
  }
  return out;
}

}  // namespace ibr
