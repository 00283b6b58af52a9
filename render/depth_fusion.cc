#include "render/depth_fusion.h"

#include <glog/logging.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <set>

#include "absl/strings/str_format.h"
#include "render/depth_warp.h"
#include "render/internal/sampling.h"
#include "scene/io/depth_io.h"

namespace ibr {
namespace {

constexpr auto kNone = static_cast<uchar>(DepthProvenance::kNone);
constexpr auto kEstimated = static_cast<uchar>(DepthProvenance::kEstimated);
constexpr auto kFused = static_cast<uchar>(DepthProvenance::kFused);
constexpr auto kCompleted = static_cast<uchar>(DepthProvenance::kCompleted);

absl::Status Rule(bool ok, const char* field, const std::string& rule) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat("DepthFusionOptions.%s: %s", field, rule));
}

// The provenance of a map as estimated (ReferenceDepth::provenance's rule),
// or its own.
cv::Mat ProvenanceOf(const ReferenceDepth& map) {
  if (!map.provenance.empty()) return map.provenance;
  cv::Mat provenance(map.depth.size(), CV_8UC1, cv::Scalar(kNone));
  provenance.setTo(kEstimated, (map.confidence > 0) & (map.depth > 0));
  return provenance;
}

// The other maps drawn into view `i`: its depth neighbours, then the views
// that have it as theirs, at most `count`.
std::vector<int> FusionSources(const std::vector<ReferenceDepth>& maps, int i, int count) {
  std::vector<int> sources;
  auto add = [&](int j) {
    if (j == i || maps[j].depth.empty() || static_cast<int>(sources.size()) >= count) return;
    if (std::find(sources.begin(), sources.end(), j) == sources.end()) sources.push_back(j);
  };
  for (int j : maps[i].neighbours) add(j);
  for (int j = 0; j < static_cast<int>(maps.size()); ++j) {
    const std::vector<int>& theirs = maps[j].neighbours;
    if (std::find(theirs.begin(), theirs.end(), i) != theirs.end()) add(j);
  }
  return sources;
}

// The front-most depth among `candidates` (sorted, all positive) on which
// `required` of them agree within `tolerance`, their mean; 0 if none.
float AgreedDepth(const std::vector<float>& candidates, int required, double tolerance) {
  for (size_t a = 0; a < candidates.size(); ++a) {
    double sum = 0;
    int agree = 0;
    for (size_t b = a; b < candidates.size(); ++b) {
      if (candidates[b] > candidates[a] * (1 + tolerance)) break;
      sum += candidates[b];
      ++agree;
    }
    if (agree >= required) return static_cast<float>(sum / agree);
  }
  return 0;
}

// Fusion of every map from the others' depth as they were estimated (their
// confident, estimated pixels): the fills are decided first, then applied.
void Fuse(const std::vector<DepthView>& views, std::vector<ReferenceDepth>& maps,
          const DepthFusionOptions& options) {
  const int n = static_cast<int>(maps.size());
  std::vector<DepthMapView> seen(n);
  for (int j = 0; j < n; ++j) {
    if (maps[j].depth.empty()) continue;
    cv::Mat depth = cv::Mat::zeros(maps[j].depth.size(), CV_32FC1);
    maps[j].depth.copyTo(depth, (ProvenanceOf(maps[j]) == kEstimated) & (maps[j].confidence > 0));
    seen[j] = {views[j].camera, depth, {}};
  }
  std::vector<cv::Mat> fused(n);
  for (int i = 0; i < n; ++i) {
    if (maps[i].depth.empty()) continue;
    const std::vector<int> sources = FusionSources(maps, i, options.fusion_maps);
    if (sources.empty()) continue;
    std::vector<cv::Mat> drawn;
    for (int j : sources) {
      drawn.push_back(RasteriseDepthMaps(views[i].camera, {seen[j]}, DepthWarpOptions()));
    }
    const cv::Mat holes = (maps[i].confidence <= 0) & (ProvenanceOf(maps[i]) == kNone);
    fused[i] = cv::Mat::zeros(maps[i].depth.size(), CV_32FC1);
#pragma omp parallel for schedule(static)
    for (int r = 0; r < holes.rows; ++r) {
      std::vector<float> candidates;
      for (int c = 0; c < holes.cols; ++c) {
        if (!holes.at<uchar>(r, c)) continue;
        candidates.clear();
        for (const cv::Mat& d : drawn) {
          if (d.at<float>(r, c) > 0) candidates.push_back(d.at<float>(r, c));
        }
        if (candidates.empty()) continue;
        std::sort(candidates.begin(), candidates.end());
        fused[i].at<float>(r, c) =
            AgreedDepth(candidates, options.min_fused_support, options.fusion_depth);
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if (fused[i].empty()) continue;
    maps[i].provenance = ProvenanceOf(maps[i]).clone();
    const cv::Mat fill = fused[i] > 0;
    fused[i].copyTo(maps[i].depth, fill);
    maps[i].confidence.setTo(options.fused_confidence, fill);
    maps[i].provenance.setTo(kFused, fill);
  }
}

// A plane of inverse depth over the pixel grid: s = a x + b y + c.
struct Plane {
  double a = 0, b = 0, c = 0;
  double At(double x, double y) const { return a * x + b * y + c; }
};

struct Point {
  float x, y, s;  // pixel centre and inverse depth
};

bool Fits(const Plane& plane, const Point& p, double tolerance) {
  return std::abs(plane.At(p.x, p.y) - p.s) <= tolerance * p.s;
}

// Least squares through `points`; false where they do not fix a plane.
bool FitPlane(const std::vector<Point>& points, Plane* plane) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (const Point& p : points) {
    const Eigen::Vector3d row(p.x, p.y, 1.0);
    ata += row * row.transpose();
    atb += row * p.s;
  }
  Eigen::LDLT<Eigen::Matrix3d> solver(ata);
  if (solver.info() != Eigen::Success || solver.rcond() < 1e-12) return false;
  const Eigen::Vector3d x = solver.solve(atb);
  *plane = {x[0], x[1], x[2]};
  return x.allFinite();
}

// Whether `points` spread in both directions of the image: the smaller
// standard deviation of their positions at least an eighth of the larger
// and 1 px (not one line of pixels, from which a plane would be extrapolated).
bool Spans(const std::vector<Point>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Point& p : points) mean += Eigen::Vector2d(p.x, p.y);
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  for (const Point& p : points) {
    const Eigen::Vector2d d = Eigen::Vector2d(p.x, p.y) - mean;
    covariance += d * d.transpose();
  }
  covariance /= static_cast<double>(points.size());
  const Eigen::Vector2d eigen =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(covariance).eigenvalues();  // ascending
  return eigen[0] >= 1.0 && eigen[0] >= eigen[1] / 64.0;
}

// The plane of `points` by RANSAC (seeded by `seed`), refitted to its
// inliers, and those inliers; false where none has `min_plane_support` of
// them spanning it (Spans).
bool RansacPlane(const std::vector<Point>& points, uint32_t seed, const DepthFusionOptions& options,
                 Plane* plane, std::vector<Point>* inliers) {
  const int n = static_cast<int>(points.size());
  if (n < options.min_plane_support) return false;
  std::mt19937 random(seed);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int best_count = 0;
  Plane best;
  for (int trial = 0; trial < 64; ++trial) {
    const std::array<int, 3> k{pick(random), pick(random), pick(random)};
    if (k[0] == k[1] || k[1] == k[2] || k[0] == k[2]) continue;
    Plane candidate;
    if (!FitPlane({points[k[0]], points[k[1]], points[k[2]]}, &candidate)) continue;
    int count = 0;
    for (const Point& p : points) count += Fits(candidate, p, options.plane_tolerance);
    if (count > best_count) {
      best_count = count;
      best = candidate;
    }
  }
  if (best_count == 0) return false;
  auto fitting = [&](const Plane& plane) {
    inliers->clear();
    for (const Point& p : points) {
      if (Fits(plane, p, options.plane_tolerance)) inliers->push_back(p);
    }
  };
  fitting(best);
  if (!FitPlane(*inliers, &best)) return false;
  fitting(best);
  if (static_cast<int>(inliers->size()) < options.min_plane_support || !Spans(*inliers)) {
    return false;
  }
  *plane = best;
  return true;
}

// A plane a region might be completed with, and the share of its border
// that fits it.
struct Candidate {
  Plane plane;
  double fit = 0;
};

// The planes of a region's border `points`: the one most of them fit, then
// the one most of the rest fit (a region beside a silhouette borders two
// surfaces, and the one with more border is not always its own).
std::vector<Candidate> BorderPlanes(const std::vector<Point>& points, uint32_t seed,
                                    const DepthFusionOptions& options) {
  std::vector<Candidate> candidates;
  std::vector<Point> rest = points, inliers;
  for (int k = 0; k < 2; ++k) {
    Plane plane;
    if (!RansacPlane(rest, seed + k, options, &plane, &inliers)) break;
    int count = 0;
    for (const Point& p : points) count += Fits(plane, p, options.plane_tolerance);
    candidates.push_back({plane, static_cast<double>(count) / points.size()});
    std::erase_if(rest, [&](const Point& p) { return Fits(plane, p, options.plane_tolerance); });
  }
  return candidates;
}

// How well a plane explains a region where the reference's neighbours see
// it: the region's pixels near its edge (where a wrong depth moves them off
// the surface in a neighbour) lifted onto the plane and sampled in each
// neighbour's grey image; the cost in a neighbour is the mean absolute
// difference of the two sets of grey levels once each is centred on its
// mean (blind to an exposure offset), and the plane's cost the least over
// the neighbours that see at least half of them. Infinity where none does.
class PlaneJudge {
 public:
  PlaneJudge(const std::vector<DepthView>& views, int index, const std::vector<int>& neighbours)
      : views_(views), index_(index), neighbours_(neighbours) {}

  bool empty() const { return neighbours_.empty(); }

  float Cost(const Plane& plane, const std::vector<int>& band, int width) const {
    const Camera& ref = views_[index_].camera;
    const cv::Mat& grey = views_[index_].grey;
    std::vector<Eigen::Vector3d> points;
    std::vector<float> own;
    for (int p : band) {
      const double x = p % width + 0.5, y = p / width + 0.5, s = plane.At(x, y);
      if (!(s > 0)) continue;
      points.push_back(ref.WorldFromImg({x, y}, 1 / s));
      own.push_back(grey.at<float>(p / width, p % width));
    }
    float best = std::numeric_limits<float>::infinity();
    std::vector<float> a, b;
    for (int j : neighbours_) {
      a.clear();
      b.clear();
      for (size_t k = 0; k < points.size(); ++k) {
        const std::optional<Eigen::Vector2d> q = views_[j].camera.ImgFromWorld(points[k]);
        float value = 0;
        if (q && SamplePatch(views_[j].grey, q->x(), q->y(), 0, &value)) {
          a.push_back(own[k]);
          b.push_back(value);
        }
      }
      if (a.empty() || 2 * a.size() < band.size()) continue;
      const float mean_a = std::accumulate(a.begin(), a.end(), 0.0f) / a.size();
      const float mean_b = std::accumulate(b.begin(), b.end(), 0.0f) / b.size();
      float sum = 0;
      for (size_t k = 0; k < a.size(); ++k) sum += std::abs((a[k] - mean_a) - (b[k] - mean_b));
      best = std::min(best, sum / a.size());
    }
    return best;
  }

 private:
  const std::vector<DepthView>& views_;
  const int index_;
  const std::vector<int>& neighbours_;
};

// The pixels of a region (`label` in `labels`) within `reach` pixels of one
// outside it, at most `max_count` of them, evenly spaced in scan order.
std::vector<int> EdgeBand(const cv::Mat& labels, const std::vector<int>& pixels, int label,
                          int reach, size_t max_count) {
  std::vector<int> band;
  const int w = labels.cols, h = labels.rows;
  for (int p : pixels) {
    const int r = p / w, c = p % w;
    bool near_edge = false;
    for (int y = std::max(0, r - reach); y <= std::min(h - 1, r + reach) && !near_edge; ++y) {
      for (int x = std::max(0, c - reach); x <= std::min(w - 1, c + reach); ++x) {
        if (labels.at<int>(y, x) != label) {
          near_edge = true;
          break;
        }
      }
    }
    if (near_edge) band.push_back(p);
  }
  if (band.size() > max_count) {
    std::vector<int> sampled;
    const double step = static_cast<double>(band.size()) / max_count;
    for (size_t k = 0; k < max_count; ++k) sampled.push_back(band[static_cast<size_t>(k * step)]);
    band = std::move(sampled);
  }
  return band;
}

// The plane a region is completed with, of its border's candidates: the
// first where it fits half the border, else none; with a judge, two
// candidates and a region of at least `kMinJudged` pixels, the one whose
// cost is under `kMaxCost` grey levels, `kClearly` times the other's and
// `kGap` grey levels below it is
// chosen instead (a region beside a silhouette, the border of its own
// surface the smaller part), even where the first fits too little.
std::optional<Candidate> ChoosePlane(const std::vector<Candidate>& candidates,
                                     const PlaneJudge* judge, const cv::Mat& labels,
                                     const std::vector<int>& pixels, int label) {
  constexpr size_t kMinJudged = 64;
  constexpr float kClearly = 0.7f, kGap = 2.0f, kMaxCost = 6.0f;
  if (candidates.empty()) return std::nullopt;
  std::optional<Candidate> chosen;
  if (2 * candidates[0].fit >= 1) chosen = candidates[0];
  // A lone candidate is not judged: on a uniform background every plane
  // lands on the same patch, so only a difference between two says anything.
  if (judge == nullptr || judge->empty() || pixels.size() < kMinJudged || candidates.size() < 2) {
    return chosen;
  }
  const std::vector<int> band = EdgeBand(labels, pixels, label, 3, 512);
  std::vector<float> cost;
  for (const Candidate& c : candidates) cost.push_back(judge->Cost(c.plane, band, labels.cols));
  for (size_t k = 0; k < candidates.size(); ++k) {
    bool clear = cost[k] <= kMaxCost;
    for (size_t other = 0; other < candidates.size(); ++other) {
      if (other != k) {
        clear = clear && cost[k] < kClearly * cost[other] && cost[other] - cost[k] >= kGap;
      }
    }
    if (clear) return candidates[k];
  }
  return chosen;
}

}  // namespace

absl::Status DepthFusionOptions::Validate() const {
  for (const absl::Status& s : {
           Rule(fusion_maps >= 1 && fusion_maps <= 32, "fusion_maps",
                absl::StrFormat("must be in [1, 32] (got %d)", fusion_maps)),
           Rule(min_fused_support >= 1 && min_fused_support <= fusion_maps, "min_fused_support",
                absl::StrFormat("must be in [1, fusion_maps = %d] (got %d)", fusion_maps,
                                min_fused_support)),
           Rule(fusion_depth > 0 && fusion_depth < 1, "fusion_depth",
                absl::StrFormat("must be in (0, 1) (got %g)", fusion_depth)),
           Rule(fused_confidence > 0 && fused_confidence <= 1, "fused_confidence",
                absl::StrFormat("must be in (0, 1] (got %g)", fused_confidence)),
           Rule(edge_gradient > 0, "edge_gradient",
                absl::StrFormat("must be positive (got %g)", edge_gradient)),
           Rule(min_plane_support >= 3, "min_plane_support",
                absl::StrFormat("must be at least 3 (got %d)", min_plane_support)),
           Rule(plane_tolerance > 0 && plane_tolerance < 1, "plane_tolerance",
                absl::StrFormat("must be in (0, 1) (got %g)", plane_tolerance)),
           Rule(completed_confidence > 0 && completed_confidence <= 1, "completed_confidence",
                absl::StrFormat("must be in (0, 1] (got %g)", completed_confidence)),
       }) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

namespace {

// CompleteDepthMap, its planes chosen by `judge` where it has neighbours.
void Complete(const cv::Mat& grey, const DepthRange& range, ReferenceDepth& map,
              const DepthFusionOptions& options, const PlaneJudge* judge) {
  CHECK_EQ(grey.size(), map.depth.size());
  map.provenance = ProvenanceOf(map).clone();
  const cv::Mat has_depth = (map.confidence > 0) & (map.depth > 0);
  cv::Mat dx, dy, gradient;
  cv::Sobel(grey, dx, CV_32F, 1, 0, 3);
  cv::Sobel(grey, dy, CV_32F, 0, 1, 3);
  cv::magnitude(dx, dy, gradient);
  const cv::Mat regions_mask =
      (map.provenance == kNone) & (gradient <= 8.0 * options.edge_gradient) & ~has_depth;
  cv::Mat labels;
  const int count = cv::connectedComponents(regions_mask, labels, 4, CV_32S);
  if (count <= 1) return;
  // The edges without depth go to the region beside them (2 px each way), so
  // that a region reaches the pixels with depth across them.
  const cv::Mat open = (map.provenance == kNone) & ~has_depth;
  for (int pass = 0; pass < 2; ++pass) {
    const cv::Mat before = labels.clone();
    for (int r = 0; r < labels.rows; ++r) {
      for (int c = 0; c < labels.cols; ++c) {
        if (before.at<int>(r, c) != 0 || !open.at<uchar>(r, c)) continue;
        int label = 0;  // the largest around: a deterministic pick
        if (r > 0) label = std::max(label, before.at<int>(r - 1, c));
        if (r + 1 < labels.rows) label = std::max(label, before.at<int>(r + 1, c));
        if (c > 0) label = std::max(label, before.at<int>(r, c - 1));
        if (c + 1 < labels.cols) label = std::max(label, before.at<int>(r, c + 1));
        labels.at<int>(r, c) = label;
      }
    }
  }
  // Each region's pixels, and its border: the pixels with depth next to it.
  std::vector<std::vector<int>> pixels(count);
  std::vector<std::vector<Point>> border(count);
  const int w = labels.cols, h = labels.rows;
  for (int r = 0; r < h; ++r) {
    const int* row = labels.ptr<int>(r);
    for (int c = 0; c < w; ++c) {
      if (row[c] > 0) {
        pixels[row[c]].push_back(r * w + c);
        continue;
      }
      if (!has_depth.at<uchar>(r, c)) continue;
      std::array<int, 8> seen{};
      int found = 0;
      for (int y = std::max(0, r - 1); y <= std::min(h - 1, r + 1); ++y) {
        for (int x = std::max(0, c - 1); x <= std::min(w - 1, c + 1); ++x) {
          const int label = labels.at<int>(y, x);
          if (label <= 0 ||
              std::find(seen.begin(), seen.begin() + found, label) != seen.begin() + found) {
            continue;
          }
          seen[found++] = label;
          border[label].push_back({static_cast<float>(c + 0.5), static_cast<float>(r + 0.5),
                                   1.0f / map.depth.at<float>(r, c)});
        }
      }
    }
  }
  const double s_near = 1.0 / range.near, s_far = 1.0 / range.far;
#pragma omp parallel for schedule(dynamic, 16)
  for (int label = 1; label < count; ++label) {
    const std::optional<Candidate> chosen =
        ChoosePlane(BorderPlanes(border[label], static_cast<uint32_t>(label), options), judge,
                    labels, pixels[label], label);
    if (!chosen) continue;
    const Plane& plane = chosen->plane;
    const double fit = chosen->fit;
    // Every pixel's depth on the plane, within the range searched (slack of
    // a few per cent: a surface just outside is still that surface).
    bool inside = true;
    for (int p : pixels[label]) {
      const double s = plane.At(p % w + 0.5, p / w + 0.5);
      if (!(s >= 0.95 * s_far && s <= 1.05 * s_near)) {
        inside = false;
        break;
      }
    }
    if (!inside) continue;
    const auto confidence = static_cast<float>(options.completed_confidence * fit);
    for (int p : pixels[label]) {
      const int r = p / w, c = p % w;
      map.depth.at<float>(r, c) = static_cast<float>(1.0 / plane.At(c + 0.5, r + 0.5));
      map.confidence.at<float>(r, c) = confidence;
      map.provenance.at<uchar>(r, c) = kCompleted;
    }
  }
}

}  // namespace

void CompleteDepthMap(const cv::Mat& grey, const DepthRange& range, ReferenceDepth& map,
                      const DepthFusionOptions& options) {
  Complete(grey, range, map, options, nullptr);
}

void FuseAndCompleteDepthMaps(const std::vector<DepthView>& views,
                              std::vector<ReferenceDepth>& maps,
                              const DepthFusionOptions& options) {
  CHECK_EQ(views.size(), maps.size());
  for (ReferenceDepth& map : maps) {
    if (map.depth.empty()) continue;
    map.provenance = ProvenanceOf(map).clone();
    // An estimate the consistency check took the confidence of is a hole.
    map.provenance.setTo(
        kNone, (map.provenance == kEstimated) & ~((map.confidence > 0) & (map.depth > 0)));
  }
  if (options.fuse) Fuse(views, maps, options);
  if (!options.complete) return;
  for (size_t i = 0; i < maps.size(); ++i) {
    if (maps[i].depth.empty()) continue;
    const PlaneJudge judge(views, static_cast<int>(i), maps[i].neighbours);
    Complete(views[i].grey, views[i].depth_range, maps[i], options, &judge);
  }
}

DepthFillStats FillStatsOf(const ReferenceDepth& map) {
  DepthFillStats stats;
  if (map.depth.empty()) return stats;
  const cv::Mat provenance = ProvenanceOf(map);
  const double total = static_cast<double>(provenance.total());
  stats.estimated = cv::countNonZero(provenance == kEstimated) / total;
  stats.fused = cv::countNonZero(provenance == kFused) / total;
  stats.completed = cv::countNonZero(provenance == kCompleted) / total;
  stats.none = cv::countNonZero(provenance == kNone) / total;
  return stats;
}

}  // namespace ibr
