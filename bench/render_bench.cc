#include "bench/render_bench.h"

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/stats.h"
#include "common/status.h"
#include "render/metrics.h"
#include "render/reference_depth.h"
#include "render/scene_depth.h"
#include "render/renderer.h"
#include "scene/io/synth.h"
#include "bench/plot.h"
#include "common/progress.h"

namespace ibr {
namespace {

// References blended by the shipped-depth configurations, and the spare
// ones given after them to fill what those do not see.
constexpr int kShippedDepthReferences = 6;
constexpr int kSpareReferences = 3;

struct Config {
  RenderMethod method;
  RenderOptions options;
  std::string params;  // as written to results.csv
  bool shipped_depth = false;  // the references carry the depth maps computed once
};

// How the references' own depth maps came out.
struct ReferenceDepthStats {
  double ms_per_reference = 0;            // to compute, all of a scene's over its count
  double ms_at_640x480 = 0;               // one reference's EstimateReferenceDepth at 640x480
  struct Accuracy {                       // of that reference's map (or all, at 640x480)
    double within_1_percent = 0, confident = 0, confident_within_1_percent = 0;
  };
  Accuracy at_640x480;
  double within_1_percent = 0;            // share of surface pixels within 1% of the truth
  double confident = 0;                   // share of surface pixels with confidence > 0
  double confident_within_1_percent = 0;  // of those, within 1%
  double background_confident = 0;        // share of background pixels with confidence > 0
};

struct Row {
  std::string scene;
  Config config;
  double ms = 0, psnr = 0, ssim = 0, coverage = 0;  // PSNR and SSIM over the whole image
  double psnr_covered = 0;  // PSNR over the pixels some reference sees
  double depth_right = 0;  // share of pixels whose depth is within 2 px of parallax of the truth
};

// The share of pixels whose depth moves them by at most 2 px, at the largest
// baseline of the references used, from where the true depth would put them.
double DepthRight(const cv::Mat& depth, const cv::Mat& truth, const Camera& target,
                  const std::vector<ReferenceView>& refs) {
  if (depth.empty()) return 0;
  double baseline = 0;
  for (const ReferenceView& ref : refs) {
    baseline = std::max(baseline, (ref.camera.Center() - target.Center()).norm());
  }
  const double parallax = std::max(target.intrinsics().fx, target.intrinsics().fy) * baseline;
  int right = 0;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const double d = depth.at<float>(r, c), t = truth.at<float>(r, c);
      right += d > 0 && t > 0 && std::abs(1 / d - 1 / t) * parallax <= 2;
    }
  }
  return static_cast<double>(right) / static_cast<double>(depth.total());
}

// Every parameter of an epipolar configuration, as results.csv shows it:
// step=coarse>finest, samples=coarse+refined.
std::string EpipolarParams(const RenderOptions& o) {
  return absl::StrFormat(
      "step=%d>%d;samples=%d+%d;patch=%d;cost=%s;smooth=%g;jump=%g;%s%s%s%srefs=%d", o.mesh_step,
      o.min_step, o.depth_samples, o.refine_samples, o.patch_radius, MatchCostName(o.match_cost),
      o.smoothness, o.jump_px, o.inverse_depth ? "" : "depth-uniform;",
      o.textureless_std > 0 ? "" : "no-textureless-skip;", o.occlusion ? "occlusion;" : "",
      o.consistency > 0 ? absl::StrFormat("consistency=%g;", o.consistency) : "", o.refs);
}

std::vector<Config> Configs(bool quick) {
  std::vector<Config> configs;
  auto add = [&](RenderMethod method, RenderOptions o, std::string params) {
    o.method = method;
    configs.push_back({method, o, std::move(params)});
  };
  const RenderOptions base;
  // With the references' depth maps, computed once per scene, blending
  // kShippedDepthReferences: each reference's own depth says what it sees, so
  // more of them average noise without ghosting, but blur more where the
  // depth is off. Measured (`--quick`, 160x120, `depth` PSNR forward / object
  // / orbit / corridor) before exposure compensation: 3 references 25.71 /
  // 27.14 / 21.68 / 24.43 dB, 4: 26.99 / 27.29 / 21.77 / 24.16, 6: 28.31 /
  // 27.24 / 21.99 / 24.06, 8: 28.61 / 26.50 / 22.18 / 23.80; with it (what
  // six had averaged on forward was mostly exposure), 3: 28.74 / 28.76 /
  // 21.67 / 24.40, 4: 29.48 / 28.83 / 21.76 / 24.13, 6: 29.57 / 28.25 /
  // 22.01 / 24.04. At 640x480 with the meshes' small holes closed (the whole
  // bench, 2026-12-22), 3: 29.21 / 30.97 / 24.02 / 23.63, 4: 29.85 / 30.31
  // / 24.17 / 23.54, 6: 29.78 / 29.03 / 24.45 / 23.60, 4 in 73-82% of the
  // time of 6; but on the LLFF export of `forward` (504x378, `ibr eval`), 4
  // lose 0.57 dB to 6 (28.16 against 28.73), so 6 stay: the rows with 3 and
  // 4, and with 6 without compensation, show the trade.
  RenderOptions shipped = base;
  shipped.refs = kShippedDepthReferences;
  auto shipped_params = [](const RenderOptions& o) {
    return absl::StrFormat("refs=%d;spare=%d;%sshipped-depth", o.refs, kSpareReferences,
                           o.compensate_exposure ? "" : "no-exposure-compensation;");
  };
  for (RenderMethod method : {RenderMethod::kDepth, RenderMethod::kAuto}) {
    add(method, shipped, shipped_params(shipped));
    configs.back().shipped_depth = true;
  }
  RenderOptions three = shipped, four = shipped;
  three.refs = 3;
  four.refs = 4;
  RenderOptions uncompensated = shipped;
  uncompensated.compensate_exposure = false;
  for (const RenderOptions& o : {three, four, uncompensated}) {
    add(RenderMethod::kDepth, o, shipped_params(o));
    configs.back().shipped_depth = true;
  }
  // The oracle with the shipped-depth rows' own blend (the same references,
  // each one's depth for its occlusion test, the spare ones into what those
  // leave): what that blend gives with the true depth of the target.
  add(RenderMethod::kOracle, shipped, shipped_params(shipped));
  configs.back().shipped_depth = true;
  add(RenderMethod::kNearest, base, "refs=1");
  add(RenderMethod::kHomography, base, "refs=3");
  add(RenderMethod::kOracle, base, "refs=3");
  RenderOptions occluding = base;
  occluding.occlusion = true;
  add(RenderMethod::kOracle, occluding, "refs=3;occlusion");
  RenderOptions consistent = base;
  consistent.consistency = 10;
  add(RenderMethod::kOracle, consistent, "refs=3;consistency=10");
  // The defaults with one change each (a full grid would take hours).
  auto epipolar = [&](auto change) {
    RenderOptions o = base;
    change(o);
    add(RenderMethod::kEpipolar, o, EpipolarParams(o));
  };
  epipolar([](RenderOptions&) {});
  if (!quick) {
    for (auto [coarse, finest] : {std::pair{4, 4}, {8, 8}, {16, 16}, {8, 4}, {16, 8}, {32, 4},
                                  {32, 8}}) {
      epipolar([&](RenderOptions& o) { o.mesh_step = coarse, o.min_step = finest; });
    }
    for (int n : {32, 128}) epipolar([&](RenderOptions& o) { o.depth_samples = n; });
    for (int n : {6, 24}) epipolar([&](RenderOptions& o) { o.refine_samples = n; });
    for (int r : {1, 3}) epipolar([&](RenderOptions& o) { o.patch_radius = r; });
    for (auto cost : {RenderOptions::MatchCost::kZncc, RenderOptions::MatchCost::kCensus}) {
      epipolar([&](RenderOptions& o) { o.match_cost = cost; });
    }
    for (double p : {0.0, 0.5, 2.0, 4.0}) epipolar([&](RenderOptions& o) { o.smoothness = p; });
    for (double j : {0.5, 2.0}) epipolar([&](RenderOptions& o) { o.jump_px = j; });
    epipolar([](RenderOptions& o) { o.inverse_depth = false; });
    epipolar([](RenderOptions& o) { o.textureless_std = 0; });
    epipolar([](RenderOptions& o) { o.occlusion = true; });
    epipolar([](RenderOptions& o) { o.consistency = 10; });
    epipolar([](RenderOptions& o) { o.consistency = 10, o.refs = 2; });
    for (int k : {2, 4}) epipolar([&](RenderOptions& o) { o.refs = k; });
  }
  const std::vector<int> planes = quick ? std::vector<int>{24} : std::vector<int>{24, 48, 96};
  const std::vector<int> windows = quick ? std::vector<int>{7} : std::vector<int>{5, 9};
  for (int n : planes) {
    for (int w : windows) {
      RenderOptions o = base;
      o.planes = n;
      o.window = w;
      add(RenderMethod::kPlaneSweep, o, absl::StrFormat("planes=%d;window=%d;refs=3", n, w));
    }
  }
  if (!quick) {  // the blending options the mesh gets, for a baseline as strong
    RenderOptions o = base;
    o.planes = 96;
    o.window = 9;
    o.consistency = 10;
    add(RenderMethod::kPlaneSweep, o, "planes=96;window=9;consistency=10;refs=3");
  }
  return configs;
}

struct SceneData {
  SynthPreset preset;
  DepthRange range;  // of the references, as `ibr scene synth` writes it
  std::vector<ReferenceView> refs;
  std::vector<NamedCamera> targets;
  std::vector<cv::Mat> truth, depth;
  std::vector<ReferenceDepth> ref_depth;  // computed once, as `ibr scene depth` would
  std::vector<ReferenceDepth> shipped;    // the same, quantised as a scene ships it
  std::vector<cv::Mat> mesh_depth;        // of each shipped map, as a viewer derives it
  ReferenceDepthStats depth_stats;
};

// The map as a scene ships it (ShippedDepthMap), so that the bench measures
// what users get.
ReferenceDepth AsShipped(const ReferenceDepth& map, const DepthRange& range) {
  const DepthMap shipped = ShippedDepthMap(map, range);
  return {shipped.depth, shipped.confidence, map.neighbours, map.planes};
}

// Every reference's depth map from its own pixels (render/reference_depth.h),
// timed, and how it compares with the truth (before quantisation); what the
// renderer gets is the map as shipped (AsShipped).
void ComputeReferenceDepth(const std::vector<cv::Mat>& truth, SceneData& data) {
  std::vector<DepthView> views;
  for (size_t i = 0; i < data.refs.size(); ++i) {
    double lo, hi;
    cv::minMaxLoc(truth[i], &lo, &hi, nullptr, nullptr, truth[i] > 0);
    cv::Mat grey, grey_f;
    cv::cvtColor(data.refs[i].bgr, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(grey_f, CV_32F);
    views.push_back({data.refs[i].camera, grey_f, {lo / 1.05, hi * 1.05}});
  }
  const ReferenceDepthOptions options;
  data.ref_depth.resize(views.size());
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    absl::StatusOr<ReferenceDepth> map = EstimateReferenceDepth(
        views, i, SelectDepthNeighbours(views, i, options.neighbours), options);
    if (map.ok()) data.ref_depth[i] = *std::move(map);  // else (no parallax): none
  }
  ApplyGeometricConsistency(views, data.ref_depth, options);
  data.depth_stats.ms_per_reference =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
          .count() / static_cast<double>(views.size());
  data.shipped.clear();
  data.mesh_depth.clear();
  for (size_t i = 0; i < views.size(); ++i) {
    data.shipped.push_back(AsShipped(data.ref_depth[i], views[i].depth_range));
    data.mesh_depth.push_back(
        MeshDepthOf(ReferenceView(data.refs[i].id, data.refs[i].camera, {}, data.shipped[i].depth,
                                  data.shipped[i].confidence)));
  }
  double surface = 0, within = 0, confident = 0, confident_within = 0;
  double background = 0, background_confident = 0;
  for (size_t i = 0; i < views.size(); ++i) {
    if (data.ref_depth[i].depth.empty()) continue;
    for (int r = 0; r < truth[i].rows; ++r) {
      for (int c = 0; c < truth[i].cols; ++c) {
        const float t = truth[i].at<float>(r, c);
        const bool sure = data.ref_depth[i].confidence.at<float>(r, c) > 0;
        if (!(t > 0)) {
          ++background;
          background_confident += sure;
          continue;
        }
        const bool right = std::abs(data.ref_depth[i].depth.at<float>(r, c) - t) <= 0.01f * t;
        ++surface;
        within += right;
        confident += sure;
        confident_within += right && sure;
      }
    }
  }
  data.depth_stats.within_1_percent = surface > 0 ? within / surface : 0;
  data.depth_stats.confident = surface > 0 ? confident / surface : 0;
  data.depth_stats.confident_within_1_percent = confident > 0 ? confident_within / confident : 0;
  data.depth_stats.background_confident = background > 0 ? background_confident / background : 0;
}

// The depth precompute of one reference (the scene's first) at 640x480, the
// size the target is stated for: the median of 3 runs of
// EstimateReferenceDepth against its neighbours (the consistency check over
// all maps adds a few per cent and needs them all), and how its map compares
// with the truth (before the consistency check) into `stats`.
double PrecomputeMsAt640x480(const std::string& name, ReferenceDepthStats::Accuracy& stats) {
  const SynthPreset preset = *MakeSynthPreset(name, 640, 480);
  const ReferenceDepthOptions options;
  std::vector<DepthView> views;
  for (const NamedCamera& reference : preset.references) {
    views.push_back({reference.camera, {}, {1, 2}});
  }
  auto render = [&](int i, cv::Mat* depth) {
    cv::Mat bgr, grey;
    RenderSynthView(*preset.world, views[i].camera, 2, &bgr, depth,
                    preset.references[i].photometry);
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(views[i].grey, CV_32F);
  };
  cv::Mat depth;
  render(0, &depth);
  double lo, hi;
  cv::minMaxLoc(depth, &lo, &hi, nullptr, nullptr, depth > 0);
  views[0].depth_range = {lo / 1.05, hi * 1.05};
  const std::vector<int> neighbours = SelectDepthNeighbours(views, 0, options.neighbours);
  if (neighbours.empty()) return 0;
  cv::Mat truth;
  render(0, &truth);
  for (int n : neighbours) render(n, &depth);
  std::vector<double> times;
  absl::StatusOr<ReferenceDepth> map;
  for (int run = 0; run < 3; ++run) {
    const auto start = std::chrono::steady_clock::now();
    map = EstimateReferenceDepth(views, 0, neighbours, options);
    if (!map.ok()) return 0;
    times.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
  }
  double surface = 0, within = 0, confident = 0, confident_within = 0;
  for (int r = 0; r < truth.rows; ++r) {
    for (int c = 0; c < truth.cols; ++c) {
      const float t = truth.at<float>(r, c);
      if (!(t > 0)) continue;
      const bool right = std::abs(map->depth.at<float>(r, c) - t) <= 0.01f * t;
      const bool sure = map->confidence.at<float>(r, c) > 0;
      ++surface;
      within += right;
      confident += sure;
      confident_within += right && sure;
    }
  }
  stats.within_1_percent = surface > 0 ? within / surface : 0;
  stats.confident = surface > 0 ? confident / surface : 0;
  stats.confident_within_1_percent = confident > 0 ? confident_within / confident : 0;
  return Median(times);
}

SceneData MakeScene(const std::string& name, int width, int height, int max_targets) {
  SceneData data{*MakeSynthPreset(name, width, height), {1e300, 0}, {}, {}, {}, {}, {}, {}, {}, {}};
  std::vector<cv::Mat> ref_truth;
  for (size_t i = 0; i < data.preset.references.size(); ++i) {
    const NamedCamera& reference = data.preset.references[i];
    ReferenceView view{ImageId(static_cast<uint32_t>(i + 1)), reference.camera, {}};
    cv::Mat depth;
    RenderSynthView(*data.preset.world, view.camera, 2, &view.bgr, &depth, reference.photometry);
    double lo, hi;
    cv::minMaxLoc(depth, &lo, &hi, nullptr, nullptr, depth > 0);  // 0: the background
    data.range = {std::min(data.range.near, lo / 1.05), std::max(data.range.far, hi * 1.05)};
    data.refs.push_back(view);
    ref_truth.push_back(depth);
  }
  ComputeReferenceDepth(ref_truth, data);
  if (width == 640 && height == 480) {
    data.depth_stats.ms_at_640x480 = data.depth_stats.ms_per_reference;
    data.depth_stats.at_640x480 = {data.depth_stats.within_1_percent, data.depth_stats.confident,
                                   data.depth_stats.confident_within_1_percent};
  } else {
    data.depth_stats.ms_at_640x480 = PrecomputeMsAt640x480(name, data.depth_stats.at_640x480);
  }
  // Targets spread over the preset's list.
  const int n = static_cast<int>(data.preset.targets.size());
  for (int i = 0; i < std::min(max_targets, n); ++i) {
    const NamedCamera& target = data.preset.targets[i * n / std::min(max_targets, n)];
    cv::Mat truth, depth;
    RenderSynthView(*data.preset.world, target.camera, 2, &truth, &depth, target.photometry);
    data.targets.push_back(target);
    data.truth.push_back(truth);
    data.depth.push_back(depth);
  }
  return data;
}

absl::StatusOr<Row> Measure(const SceneData& scene, const std::string& name, const Config& config,
                            int runs) {
  Row row{name, config};
  std::vector<Camera> cameras;
  for (const ReferenceView& ref : scene.refs) cameras.push_back(ref.camera);
  for (size_t t = 0; t < scene.targets.size(); ++t) {
    const Camera& target = scene.targets[t].camera;
    RenderOptions o = config.options;
    std::vector<ReferenceView> refs;
    // With shipped depth, kSpareReferences more after the blended ones:
    // `depth` fills from them what those do not see.
    const int k = config.method == RenderMethod::kNearest ? 1
                  : config.shipped_depth                  ? o.refs + kSpareReferences
                                                          : o.refs;
    const double focus = std::sqrt(scene.range.near * scene.range.far);  // as `ibr render`
    for (size_t i : SelectReferences(target, cameras, k, focus)) {
      refs.push_back(scene.refs[i]);
      if (config.shipped_depth) {
        refs.back().depth = scene.shipped[i].depth;
        refs.back().confidence = scene.shipped[i].confidence;
        refs.back().mesh_depth = scene.mesh_depth[i];
      }
    }
    o.depth_range = TargetDepthRange(scene.range, target, refs);  // as `ibr render` does
    // The true depth; the background (at infinity, depth 0 in the truth) at
    // the far end of the range, where every reference sees it too.
    o.oracle_depth = scene.depth[t].clone();
    o.oracle_depth.setTo(static_cast<float>(o.depth_range.far), scene.depth[t] == 0);
    absl::StatusOr<RenderResult> result;
    std::vector<double> times;
    for (int run = 0; run <= runs; ++run) {  // run 0 is the warm-up
      const auto start = std::chrono::steady_clock::now();
      result = RenderView(target, refs, o);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      if (!result.ok()) return Annotate(result.status(), name + " " + scene.targets[t].name);
      if (run > 0) times.push_back(ms);
    }
    row.ms += Median(times);
    row.psnr += Psnr(result->bgr, scene.truth[t]);
    row.psnr_covered += Psnr(result->bgr, scene.truth[t], result->coverage);
    row.ssim += Ssim(result->bgr, scene.truth[t]);
    row.coverage += Coverage(result->coverage);
    row.depth_right += DepthRight(result->depth, scene.depth[t], target, refs);
  }
  const double n = static_cast<double>(scene.targets.size());
  row.ms /= n;
  row.psnr /= n;
  row.psnr_covered /= n;
  row.ssim /= n;
  row.coverage /= n;
  row.depth_right /= n;
  return row;
}

// The rows no other row of the same scene and method beats in both time and PSNR.
std::vector<Row> Frontier(std::vector<Row> rows) {
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.ms < b.ms; });
  std::vector<Row> frontier;
  double best = -1e300;
  for (const Row& r : rows) {
    if (r.psnr > best) {
      frontier.push_back(r);
      best = r.psnr;
    }
  }
  return frontier;
}

// The lines of a scene's summary about the depth maps computed once per
// reference, and the targets of the depth issue, each met or not.
std::string ShippedDepthSummary(const std::vector<Row>& of, const std::string& scene,
                                const ReferenceDepthStats& stats, const Row& sweep,
                                const Row& epipolar, const Row& nearest, const Row& oracle,
                                int width, int height) {
  const Row* depth = nullptr;
  const Row* automatic = nullptr;
  const Row* same_blend = nullptr;  // the oracle with the same blend
  for (const Row& r : of) {
    // The default shipped-depth configuration's rows, not the trade's.
    if (!r.config.shipped_depth || r.config.options.refs != kShippedDepthReferences ||
        !r.config.options.compensate_exposure) {
      continue;
    }
    if (r.config.method == RenderMethod::kDepth) depth = &r;
    if (r.config.method == RenderMethod::kAuto) automatic = &r;
    if (r.config.method == RenderMethod::kOracle) same_blend = &r;
  }
  if (depth == nullptr || automatic == nullptr) {
    return "- shipped depth: none (no reference has a neighbour with parallax to compute its "
           "depth from).\n";
  }
  auto met = [](bool ok) { return ok ? "met" : "**not met**"; };
  const double per_vga = stats.ms_at_640x480;
  std::string md = absl::StrFormat(
      "- shipped depth, computed once: %.0f ms per %dx%d reference (one reference at 640x480: "
      "%.0f ms); %.1f%% of the references' surface pixels within 1%% of the true depth, %.1f%% "
      "confident, %.1f%% of those within 1%%; %.2f%% of the background (no surface) "
      "confident; at 640x480 (one reference, before the consistency check): %.1f%% within "
      "1%%, %.1f%% confident, %.1f%% of those within 1%%. `depth` %.2f dB in %.1f ms, `auto` "
      "with it %.2f dB in %.1f ms (%s).\n",
      stats.ms_per_reference, width, height, per_vga, 100 * stats.within_1_percent,
      100 * stats.confident, 100 * stats.confident_within_1_percent,
      100 * stats.background_confident, 100 * stats.at_640x480.within_1_percent,
      100 * stats.at_640x480.confident, 100 * stats.at_640x480.confident_within_1_percent,
      depth->psnr, depth->ms, automatic->psnr,
      automatic->ms, RenderMethodName(automatic->config.method));
  const double a = automatic->psnr;
  md += absl::StrFormat(
      "- depth targets: auto >= best plane sweep + 1 dB: %s (%+.2f); >= best epipolar + 1 dB: "
      "%s (%+.2f); within 1.5 dB of the oracle: %s (%+.2f); time <= the oracle's: %s (%.2fx); "
      "precompute <= 2 s per 640x480 reference: %s",
      met(a >= sweep.psnr + 1), a - sweep.psnr, met(a >= epipolar.psnr + 1), a - epipolar.psnr,
      met(a >= oracle.psnr - 1.5), a - oracle.psnr, met(automatic->ms <= oracle.ms),
      automatic->ms / oracle.ms, met(per_vga <= 2000));
  if (scene == "object" || scene == "forward") {
    const double over = scene == "object" ? 8 : 6;
    md += absl::StrFormat("; >= nearest + %.0f dB: %s (%+.2f)", over, met(a >= nearest.psnr + over),
                          a - nearest.psnr);
  }
  md += ".\n";
  if (same_blend != nullptr) {
    md += absl::StrFormat(
        "- the same blend with the true depth of the target (oracle, %s): %.2f dB (%+.2f over "
        "nearest) in %.1f ms; `depth` %+.2f dB from it, in %.2fx its time (the rest is the "
        "rasterisation of the maps).\n",
        same_blend->config.params, same_blend->psnr, same_blend->psnr - nearest.psnr,
        same_blend->ms, depth->psnr - same_blend->psnr, depth->ms / same_blend->ms);
  }
  return md;
}

// "3.1x faster" for a time ratio (theirs / ours) of 3.1, "2.0x slower" for 0.5:
// a ratio under 1 is not "0.5x faster".
std::string FasterOrSlower(double ratio) {
  return ratio >= 1 ? absl::StrFormat("**%.1fx faster**", ratio)
                    : absl::StrFormat("%.1fx slower", 1 / ratio);
}

std::string Summary(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                    const std::map<std::string, ReferenceDepthStats>& depth_stats,
                    const RenderBenchOptions& o, int width, int height, int targets) {
  std::string md = absl::StrFormat(
      "# Run time against error: `ibr bench render%s`\n\n"
      "Built-in scenes at %dx%d, %d targets each (no target coincides with a reference), "
      "references chosen by angular weight. ms: the mean over targets of the median of %d "
      "timed runs after a warm-up, on this machine, 2 threads; PSNR (dB) and SSIM over the "
      "whole image (what an uncovered, black pixel costs counts), PSNR also over the covered "
      "pixels, coverage the share of pixels some reference sees, means over targets. "
      "All methods share the texture mapping; they differ in the depth they map with (the "
      "oracle uses the ground truth). The oracle is timed with the same blending as the "
      "others' defaults (no occlusion test); with the test it shows what the references see. "
      "The oracle's background (no depth in the truth) lies at the far end of the depth range. "
      "`shipped-depth` rows use the references' maps quantised as a scene ships them (16-bit "
      "inverse depth, 8-bit confidence).\n\n",
      o.quick ? " --quick" : "", width, height, targets, o.runs);
  if (o.quick) {
    md += "**--quick**: tiny images, few configurations and one timed run each: this shows "
          "that the bench runs, not how fast the methods are. The speed figures the README "
          "quotes come from the full run (`ibr bench render --out DIR`).\n\n";
  }
  for (const std::string& scene : scenes) {
    std::vector<Row> of;
    for (const Row& r : rows) {
      if (r.scene == scene) of.push_back(r);
    }
    auto best_of = [&](RenderMethod m) {
      const Row* best = nullptr;
      for (const Row& r : of) {
        if (r.config.method == m && (best == nullptr || r.psnr > best->psnr)) best = &r;
      }
      return best;
    };
    const Row* sweep = best_of(RenderMethod::kPlaneSweep);
    const Row* nearest = best_of(RenderMethod::kNearest);
    const Row* best_epipolar = best_of(RenderMethod::kEpipolar);
    // The time floor: the oracle with the blending the other methods use by default.
    const Row* oracle = nullptr;
    const Row* oracle_occlusion = nullptr;
    for (const Row& r : of) {
      if (r.config.method != RenderMethod::kOracle) continue;
      if (r.config.shipped_depth) continue;  // the shipped-depth blend's, in its own line
      if (r.config.options.occlusion) {
        oracle_occlusion = &r;
      } else if (r.config.options.consistency == 0) {
        oracle = &r;
      }
    }
    md += absl::StrFormat("## %s\n\n", scene);
    if (sweep == nullptr || nearest == nullptr || best_epipolar == nullptr || oracle == nullptr) {
      md += "(not every method ran)\n\n";
      continue;
    }
    const Row* fast = nullptr;
    for (const Row& r : of) {
      if (r.config.method == RenderMethod::kEpipolar && r.psnr >= sweep->psnr - 0.5 &&
          (fast == nullptr || r.ms < fast->ms)) {
        fast = &r;
      }
    }
    md += absl::StrFormat("- plane sweep, best PSNR: %.2f dB in %.1f ms (%s).\n", sweep->psnr,
                          sweep->ms, sweep->config.params);
    if (fast != nullptr) {
      md += absl::StrFormat(
          "- fastest epipolar within 0.5 dB of it: %.2f dB in %.1f ms (%s): %s than plane "
          "sweep.\n",
          fast->psnr, fast->ms, fast->config.params, FasterOrSlower(sweep->ms / fast->ms));
    } else {
      md += absl::StrFormat(
          "- no epipolar configuration comes within 0.5 dB of it: the best is %.2f dB in %.1f ms "
          "(%s), %.2f dB short, %s than plane sweep.\n",
          best_epipolar->psnr, best_epipolar->ms, best_epipolar->config.params,
          sweep->psnr - best_epipolar->psnr, FasterOrSlower(sweep->ms / best_epipolar->ms));
    }
    md += absl::StrFormat("- nearest: %.2f dB; best epipolar %+.2f dB above it (%s).\n",
                          nearest->psnr, best_epipolar->psnr - nearest->psnr,
                          best_epipolar->config.params);
    md += absl::StrFormat(
        "- oracle (the floor): %.2f dB in %.1f ms. Time as a multiple of the oracle's:",
        oracle->psnr, oracle->ms);
    for (RenderMethod m : {RenderMethod::kNearest, RenderMethod::kHomography,
                           RenderMethod::kEpipolar, RenderMethod::kPlaneSweep}) {
      const Row* r = m == RenderMethod::kEpipolar && fast ? fast : best_of(m);
      if (r != nullptr)
        md += absl::StrFormat(" %s %.2fx;", RenderMethodName(m), r->ms / oracle->ms);
    }
    md += "\n";
    md += ShippedDepthSummary(of, scene, depth_stats.at(scene), *sweep, *best_epipolar, *nearest,
                              *oracle, width, height);
    if (oracle_occlusion != nullptr) {
      md += absl::StrFormat(
          "- oracle with the occlusion test: %.2f dB over %.1f%% of the view (without: %.1f%%): "
          "the rest is hidden from every reference used, or outside them.\n",
          oracle_occlusion->psnr, 100 * oracle_occlusion->coverage, 100 * oracle->coverage);
    }
    // The targets, each met or not.
    const Row* timed = fast != nullptr ? fast : best_epipolar;
    const double speedup = fast != nullptr ? sweep->ms / fast->ms : 0;
    const double over_oracle = timed->ms / oracle->ms;
    const double over_nearest = best_epipolar->psnr - nearest->psnr;
    md += absl::StrFormat(
        "- targets: 10x plane sweep's speed at equal PSNR: %s (%.1fx); within 3x of the oracle's "
        "time: %s (%.2fx); 5 dB above nearest: %s (%+.2f dB; the oracle itself is %+.2f dB "
        "above it).\n",
        speedup >= 10 ? "met" : "**not met**", speedup, over_oracle <= 3 ? "met" : "**not met**",
        over_oracle, over_nearest >= 5 ? "met" : "**not met**", over_nearest,
        oracle->psnr - nearest->psnr);
    // What holds a missed target back, measured.
    md += absl::StrFormat(
        "- depth within 2 px of parallax of the truth: best epipolar %.0f%% of the pixels, plane "
        "sweep's best %.0f%%.\n",
        100 * best_epipolar->depth_right, 100 * sweep->depth_right);
    if (speedup < 10 && fast != nullptr) {
      md += absl::StrFormat(
          "- held back (speed-up): the mesh's search takes %.1f ms of its %.1f ms, plane sweep's "
          "%.1f ms of %.1f ms; the blend both share is the rest.\n",
          fast->ms - oracle->ms, fast->ms, sweep->ms - oracle->ms, sweep->ms);
    }
    if (over_oracle > 3) {
      md += absl::StrFormat(
          "- held back (time against the oracle): the search itself takes %.1f ms, %.1fx the "
          "blend's %.1f ms.\n",
          timed->ms - oracle->ms, (timed->ms - oracle->ms) / oracle->ms, oracle->ms);
    }
    if (over_nearest < 5) {
      md += absl::StrFormat(
          "- held back (quality): with the true depth the same blend is %+.2f dB above nearest, so "
          "the loss is the depth's: the search is right on %.0f%% of the pixels, and plane sweep "
          "(%.0f%%) does no better; what remains is ambiguous texture (repetitive stripes and "
          "tiles, low-contrast noise) and points hidden from some of the references.\n",
          oracle->psnr - nearest->psnr, 100 * best_epipolar->depth_right, 100 * sweep->depth_right);
    }
    md += "\n\n| method | params | ms | PSNR | PSNR covered | SSIM | coverage |\n"
          "|---|---|---|---|---|---|---|\n";
    for (const Row& r : of) {
      md += absl::StrFormat("| %s | %s | %.1f | %.2f | %.2f | %.3f | %.3f |\n",
                            RenderMethodName(r.config.method), r.config.params, r.ms, r.psnr,
                            r.psnr_covered, r.ssim, r.coverage);
    }
    md += "\n";
  }
  return md;
}

}  // namespace

absl::Status RunRenderBench(const RenderBenchOptions& options) {
  if (options.runs < 1) return absl::InvalidArgumentError("--runs must be at least 1");
  const int width = options.quick ? 160 : 640, height = options.quick ? 120 : 480;
  const int targets = options.quick ? 1 : 4;
  const int runs = options.quick ? 1 : options.runs;
  RenderBenchOptions effective = options;
  effective.runs = runs;
  std::error_code ec;
  std::filesystem::create_directories(options.out, ec);
  if (ec)
    return absl::PermissionDeniedError(options.out.string() + ": cannot create: " + ec.message());

  const std::vector<Config> configs = Configs(options.quick);
  std::vector<std::string> scenes = SynthPresetNames();
  if (!options.scenes.empty()) {
    for (const std::string& name : options.scenes) {
      if (std::find(scenes.begin(), scenes.end(), name) == scenes.end()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--scenes: unknown scene '", name, "' (known: ", absl::StrJoin(scenes, ", "), ")"));
      }
    }
    scenes = options.scenes;
  }
  std::vector<Row> rows;
  Progress progress("bench render");
  int done = 0;
  const int total = static_cast<int>(scenes.size() * configs.size());
  std::map<std::string, ReferenceDepthStats> depth_stats;
  for (const std::string& name : scenes) {
    const SceneData scene = MakeScene(name, width, height, targets);
    depth_stats[name] = scene.depth_stats;
    const bool any_depth = std::any_of(scene.ref_depth.begin(), scene.ref_depth.end(),
                                       [](const ReferenceDepth& d) { return !d.depth.empty(); });
    for (const Config& config : configs) {
      progress.Update(++done, total);
      if (config.shipped_depth && !any_depth) continue;  // no parallax to compute depth from
      IBR_ASSIGN_OR_RETURN(Row row, Measure(scene, name, config, runs));
      rows.push_back(row);
    }
  }

  // The columns other tools read; psnr and ssim over the whole image.
  std::string csv = "scene,method,params,ms,psnr,ssim,coverage\n";
  for (const Row& r : rows) {
    absl::StrAppendFormat(&csv, "%s,%s,%s,%.3f,%.3f,%.4f,%.4f\n", r.scene,
                          RenderMethodName(r.config.method), r.config.params, r.ms, r.psnr, r.ssim,
                          r.coverage);
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options.out / "results.csv", csv));
  std::vector<LineChart> panels;
  for (const std::string& scene : scenes) {
    LineChart chart{scene + ": PSNR against run time (best per method)", "ms per view (log)",
                    "PSNR dB", true, {}};
    for (RenderMethod m :
         {RenderMethod::kNearest, RenderMethod::kHomography, RenderMethod::kEpipolar,
          RenderMethod::kPlaneSweep, RenderMethod::kOracle, RenderMethod::kDepth}) {
      std::vector<Row> of;
      for (const Row& r : rows) {
        if (r.scene == scene && r.config.method == m) of.push_back(r);
      }
      Series series{RenderMethodName(m), {}, {}};
      for (const Row& r : Frontier(of)) {
        series.points.emplace_back(std::max(r.ms, 1e-3), r.psnr);
        // What the point is, short: its first parameter (planes=24, refs=3, ...).
        series.labels.push_back(r.config.params.substr(0, r.config.params.find(';')));
      }
      chart.series.push_back(series);
    }
    panels.push_back(chart);
  }
  IBR_RETURN_IF_ERROR(WriteLineCharts(options.out / "pareto.png", panels));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options.out / "summary.md",
                                      Summary(rows, scenes, depth_stats, effective, width, height,
                                              targets)));
  std::cout << "wrote results.csv, pareto.png, summary.md\n";
  return absl::OkStatus();
}

}  // namespace ibr
