#include "render/reference_depth.h"

#include <glog/logging.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "common/status.h"
#include "render/internal/depth_views.h"
#include "render/internal/sweep_volume.h"
#include "render/internal/zncc_cost.h"
#include "render/patch_match.h"

namespace ibr {
namespace {

absl::Status Rule(bool ok, const char* field, const std::string& rule) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat("ReferenceDepthOptions.%s: %s", field, rule));
}

// The inverse depths searched: uniform between 1/far and 1/near, as many as
// make one step move the widest neighbour's pixels by `step_px` at the
// reference's centre.
std::vector<double> InverseDepths(const std::vector<DepthView>& views, int index,
                                  const std::vector<int>& neighbours,
                                  const ReferenceDepthOptions& options) {
  const DepthView& ref = views[index];
  const Eigen::Vector2d centre(ref.camera.width() / 2.0, ref.camera.height() / 2.0);
  double parallax = 0;
  for (int n : neighbours) {
    const Camera& other = views[n].camera;
    const auto near = other.ImgFromWorld(ref.camera.WorldFromImg(centre, ref.depth_range.near));
    const auto far = other.ImgFromWorld(ref.camera.WorldFromImg(centre, ref.depth_range.far));
    if (near && far) parallax = std::max(parallax, (*near - *far).norm());
  }
  const double steps = std::min(std::ceil(parallax / options.plane_step_px) + 1,
                                static_cast<double>(options.max_planes));
  const int planes = std::max(static_cast<int>(steps), options.min_planes);
  const double s_far = 1.0 / ref.depth_range.far, s_near = 1.0 / ref.depth_range.near;
  std::vector<double> s(planes);
  for (int i = 0; i < planes; ++i) s[i] = s_far + (s_near - s_far) * i / (planes - 1);
  return s;
}

// The views at half the size (only the reference and its neighbours get a
// grey image; the others keep just their camera): continuous image
// coordinates scale by the size ratio, so the intrinsics do too.
std::vector<DepthView> HalfSize(const std::vector<DepthView>& views, int index,
                                const std::vector<int>& neighbours) {
  std::vector<DepthView> half;
  half.reserve(views.size());
  for (const DepthView& v : views) {
    half.push_back(
        {v.camera.Resized(std::max(1, v.camera.width() / 2), std::max(1, v.camera.height() / 2)),
         cv::Mat(), v.depth_range});
  }
  auto shrink = [&](int i) {
    cv::resize(views[i].grey, half[i].grey,
               cv::Size(half[i].camera.width(), half[i].camera.height()), 0, 0, cv::INTER_AREA);
  };
  shrink(index);
  for (int n : neighbours) shrink(n);
  return half;
}

// Per pixel, the mean of the `best_of` lowest neighbour costs of the
// hypotheses `s` (CV_32FC1 of the reference's size), into `cost`.
void HypothesisCost(const std::vector<DepthView>& views, int index,
                    const std::vector<int>& neighbours, const WindowStats& stats,
                    const std::vector<cv::Mat>& centred, const cv::Mat& s,
                    const ReferenceDepthOptions& options, cv::Mat& cost) {
  const int k = static_cast<int>(neighbours.size());
  std::vector<NeighbourBuffers> buffers(k);
#pragma omp parallel for schedule(dynamic, 1)
  for (int j = 0; j < k; ++j) {
    cv::Mat map_x, map_y;
    PerPixelNeighbourCost(stats, centred[j], views[index].camera, views[neighbours[j]].camera, s,
                          options.window, buffers[j], map_x, map_y);
  }
  const int best_of = std::min(options.best_of, k);
  cost.create(s.size(), CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < s.rows; ++r) {
    float* out = cost.ptr<float>(r);
    for (int c = 0; c < s.cols; ++c) {
      std::array<float, 16> v;
      for (int j = 0; j < k; ++j) v[j] = buffers[j].cost.ptr<float>(r)[c];
      std::partial_sort(v.begin(), v.begin() + best_of, v.begin() + k);
      float total = 0;
      for (int j = 0; j < best_of; ++j) total += v[j];
      out[c] = total / static_cast<float>(best_of);
    }
  }
}

// Full-resolution refinement of an inverse depth `s` upsampled from the half
// size (after the propagation of PatchMatch stereo, Bleyer et al. 2011, and
// the coarse-to-fine search of multi-resolution stereo): first each pixel
// tries the hypotheses of the pixels `window` away left, right, above and
// below (where the coarse map smeared an edge, the right side's depth is
// there), then `refine_steps` plane steps either side of its own, a
// parabola through the best and its two neighbours giving the sub-step, then
// a 3x3 median. Every hypothesis is scored by the same ZNCC as the sweep;
// textureless pixels keep what they had. Returns the best ZNCC per pixel,
// -1 where the median moved the pixel by more than a plane step.
cv::Mat RefineInverseDepth(const std::vector<DepthView>& views, int index,
                           const std::vector<int>& neighbours, const WindowStats& stats,
                           const cv::Mat& textured, double step,
                           const ReferenceDepthOptions& options, cv::Mat& s) {
  const std::vector<cv::Mat> centred = CentredGreys(views, neighbours);
  const DepthView& ref = views[index];
  const float s_lo = static_cast<float>(1.0 / ref.depth_range.far);
  const float s_hi = static_cast<float>(1.0 / ref.depth_range.near);
  cv::Mat best_cost, cost, candidate;
  HypothesisCost(views, index, neighbours, stats, centred, s, options, best_cost);
  // Propagation: the hypotheses `window` pixels away (the border replicated).
  const int d = options.window;
  for (const auto& [dx, dy] : {std::pair{d, 0}, {-d, 0}, {0, d}, {0, -d}}) {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, -dx, 0, 1, -dy);
    cv::warpAffine(s, candidate, shift, s.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    HypothesisCost(views, index, neighbours, stats, centred, candidate, options, cost);
    const cv::Mat better = (cost < best_cost) & textured;
    candidate.copyTo(s, better);
    cost.copyTo(best_cost, better);
  }
  // Steps either side, then the parabola.
  cv::Mat zncc(s.size(), CV_32FC1);
  auto search = [&](int n, double h) {
    std::vector<cv::Mat> costs(2 * n + 1);
    best_cost.copyTo(costs[n]);
    for (int i = -n; i <= n; ++i) {
      if (i == 0) continue;
      candidate = s + static_cast<double>(i) * h;
      HypothesisCost(views, index, neighbours, stats, centred, candidate, options, costs[i + n]);
    }
#pragma omp parallel for schedule(static)
    for (int r = 0; r < s.rows; ++r) {
      float* sr = s.ptr<float>(r);
      float* zr = zncc.ptr<float>(r);
      const uint8_t* has_texture = textured.ptr<uint8_t>(r);
      for (int c = 0; c < s.cols; ++c) {
        int best = n;
        for (int i = 0; i <= 2 * n; ++i) {
          if (costs[i].at<float>(r, c) < costs[best].at<float>(r, c)) best = i;
        }
        const float b = costs[best].at<float>(r, c);
        zr[c] = 1.0f - 2.0f * b;
        if (!has_texture[c]) continue;
        double offset = 0;
        if (best > 0 && best < 2 * n) {
          const double a = costs[best - 1].at<float>(r, c), e = costs[best + 1].at<float>(r, c);
          const double curvature = a - 2 * b + e;
          if (curvature > 0) offset = std::clamp(0.5 * (a - e) / curvature, -0.5, 0.5);
        }
        sr[c] = std::clamp(static_cast<float>(sr[c] + (best - n + offset) * h), s_lo, s_hi);
      }
    }
  };
  search(options.refine_steps, step);
  // The per-pixel choice has no smoothness term: a 3x3 median removes its
  // isolated outliers (edges and ramps pass through it), and a pixel that
  // was more than a plane step off its median is not trusted.
  cv::Mat median;
  cv::medianBlur(s, median, 3);
  zncc.setTo(-1.0f, cv::abs(s - median) > step);
  median.copyTo(s, textured);
  return zncc;
}

}  // namespace

absl::Status CheckDepthViews(const std::vector<DepthView>& views, int index,
                             const std::vector<int>& neighbours) {
  if (index < 0 || index >= static_cast<int>(views.size())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("reference %d: not one of the %d views", index, views.size()));
  }
  for (int n : neighbours) {
    if (n < 0 || n >= static_cast<int>(views.size()) || n == index) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "reference %d: neighbour %d is not another of the %d views", index, n, views.size()));
    }
  }
  auto grey_fits = [&](int i) {
    const DepthView& v = views[i];
    return v.grey.type() == CV_32FC1 && v.grey.cols == v.camera.width() &&
           v.grey.rows == v.camera.height();
  };
  auto grey_misfits = [](int i) {
    return absl::InvalidArgumentError(
        absl::StrFormat("view %d: grey must be a CV_32FC1 image of its camera's size", i));
  };
  for (int i : neighbours) {
    if (!grey_fits(i)) return grey_misfits(i);
  }
  if (!grey_fits(index)) return grey_misfits(index);
  {
    const DepthView& v = views[index];
    if (!(v.depth_range.near > 0 && v.depth_range.far > v.depth_range.near &&
          std::isfinite(v.depth_range.far))) {
      return absl::InvalidArgumentError(
          absl::StrFormat("view %d: depth range %g..%g: need 0 < near < far, finite", index,
                          v.depth_range.near, v.depth_range.far));
    }
  }
  if (neighbours.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "reference %d: no neighbour to match against (one view, or none that sees what it "
        "sees with parallax)",
        index));
  }
  return absl::OkStatus();
}

namespace {

// Coarse to fine: the depth at half the size (one coarse level fewer),
// refined at full size (RefineInverseDepth), confident as well as the
// refinement's ZNCC says.
absl::StatusOr<ReferenceDepth> RefineHalfSize(const std::vector<DepthView>& views, int index,
                                              const std::vector<int>& neighbours,
                                              const std::vector<double>& s,
                                              const WindowStats& stats, const cv::Mat& textured,
                                              const ReferenceDepthOptions& options) {
  const DepthView& ref = views[index];
  ReferenceDepthOptions coarse = options;
  coarse.coarse_levels = options.coarse_levels - 1;
  IBR_ASSIGN_OR_RETURN(
      ReferenceDepth half,
      EstimateReferenceDepth(HalfSize(views, index, neighbours), index, neighbours, coarse));
  cv::Mat inverse;
  cv::divide(1.0, half.depth, inverse);
  cv::resize(inverse, inverse, ref.grey.size(), 0, 0, cv::INTER_LINEAR);
  const cv::Mat zncc =
      RefineInverseDepth(views, index, neighbours, stats, textured, s[1] - s[0], options, inverse);
  ReferenceDepth out;
  out.neighbours = neighbours;
  out.planes = half.planes;
  cv::divide(1.0, inverse, out.depth);
  const float min_zncc = static_cast<float>(options.min_zncc);
  out.confidence = (zncc - min_zncc) / (1.0f - min_zncc);
  out.confidence = cv::max(cv::min(out.confidence, 1.0), 0.0);
  out.confidence.setTo(0.0f, textured == 0);
  return out;
}

// Step 3's winner-take-all over the aggregated costs `sum` of `volume`, a
// parabola for the sub-plane depth, and step 4's confidence from the
// chosen plane's own cost.
ReferenceDepth DepthFromVolume(const CostVolume& volume, const std::vector<uint16_t>& sum,
                               const std::vector<double>& s, const cv::Mat& textured,
                               const std::vector<int>& neighbours,
                               const ReferenceDepthOptions& options) {
  ReferenceDepth out;
  out.neighbours = neighbours;
  out.planes = volume.planes;
  out.depth = cv::Mat::zeros(textured.size(), CV_32FC1);
  out.confidence = cv::Mat::zeros(textured.size(), CV_32FC1);
  const int d = volume.planes;
  const double step = s[1] - s[0];
  const float min_zncc = static_cast<float>(options.min_zncc);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < volume.height; ++r) {
    for (int c = 0; c < volume.width; ++c) {
      const uint16_t* total = &sum[(static_cast<size_t>(r) * volume.width + c) * d];
      const int best = static_cast<int>(std::min_element(total, total + d) - total);
      double offset = 0;
      if (best > 0 && best + 1 < d) {
        const double a = total[best - 1], b = total[best], e = total[best + 1];
        const double curvature = a - 2 * b + e;
        if (curvature > 0) offset = std::clamp(0.5 * (a - e) / curvature, -0.5, 0.5);
      }
      const double inverse = s[best] + offset * step;
      if (!(inverse > 0)) continue;
      out.depth.at<float>(r, c) = static_cast<float>(1.0 / inverse);
      if (!textured.at<uint8_t>(r, c)) continue;
      // How well the chosen depth matches, undoing the cost's scale.
      const float zncc = 1.0f - 2.0f * volume.At(r, c)[best] / static_cast<float>(kCostScale);
      out.confidence.at<float>(r, c) =
          std::clamp((zncc - min_zncc) / (1.0f - min_zncc), 0.0f, 1.0f);
    }
  }
  return out;
}

}  // namespace

absl::Status ReferenceDepthOptions::Validate() const {
  for (const absl::Status& s : {
           Rule(neighbours >= 1 && neighbours <= 16, "neighbours",
                absl::StrFormat("must be in [1, 16] (got %d)", neighbours)),
           Rule(best_of >= 1 && best_of <= neighbours, "best_of",
                absl::StrFormat("must be in [1, neighbours = %d] (got %d)", neighbours, best_of)),
           Rule(min_planes >= 2, "min_planes",
                absl::StrFormat("must be at least 2 (got %d)", min_planes)),
           Rule(max_planes >= min_planes && max_planes <= 1024, "max_planes",
                absl::StrFormat("must be in [min_planes = %d, 1024] (got %d)", min_planes,
                                max_planes)),
           Rule(plane_step_px > 0 && std::isfinite(plane_step_px), "plane_step_px",
                absl::StrFormat("must be positive (got %g)", plane_step_px)),
           Rule(window >= 3 && window <= 31 && window % 2 == 1, "window",
                absl::StrFormat("must be odd and in [3, 31] (got %d)", window)),
           Rule(min_texture >= 0, "min_texture",
                absl::StrFormat("must not be negative (got %g)", min_texture)),
           Rule(min_zncc >= -1 && min_zncc < 1, "min_zncc",
                absl::StrFormat("must be in [-1, 1) (got %g)", min_zncc)),
           Rule(p1 >= 0 && p1 <= 1, "p1", absl::StrFormat("must be in [0, 1] (got %g)", p1)),
           Rule(p2 >= p1 && p2 <= 4, "p2",
                absl::StrFormat("must be in [p1 = %g, 4] (got %g)", p1, p2)),
           Rule(consistency_depth > 0, "consistency_depth",
                absl::StrFormat("must be positive (got %g)", consistency_depth)),
           Rule(consistency_px > 0, "consistency_px",
                absl::StrFormat("must be positive (got %g)", consistency_px)),
           Rule(min_consistent >= 0 && min_consistent <= neighbours, "min_consistent",
                absl::StrFormat("must be in [0, neighbours = %d] (got %d)", neighbours,
                                min_consistent)),
           Rule(coarse_levels >= 0 && coarse_levels <= 4, "coarse_levels",
                absl::StrFormat("must be in [0, 4] (got %d)", coarse_levels)),
           Rule(refine_steps >= 1 && refine_steps <= 8, "refine_steps",
                absl::StrFormat("must be in [1, 8] (got %d)", refine_steps)),
       }) {
    if (!s.ok()) return s;
  }
  if (estimator == DepthEstimator::kPatchMatch) {
    return Annotate(patch_match.Validate(), "ReferenceDepthOptions.patch_match");
  }
  return absl::OkStatus();
}

std::vector<int> SelectDepthNeighbours(const std::vector<DepthView>& views, int index, int count) {
  const Camera& ref = views[index].camera;
  const DepthRange& range = views[index].depth_range;
  const Eigen::Vector3d centre = ref.Center();
  const Eigen::Vector3d focus = ref.WorldFromImg(
      Eigen::Vector2d(ref.width() / 2.0, ref.height() / 2.0), std::sqrt(range.near * range.far));
  const Eigen::Vector3d forward =
      ref.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
  constexpr double kBestAngle = 12.0 * M_PI / 180.0;
  std::vector<std::pair<double, int>> scored;
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    if (i == index) continue;
    const Camera& other = views[i].camera;
    const auto seen = other.ImgFromWorld(focus);
    if (!seen || !other.InImage(*seen)) continue;
    const Eigen::Vector3d other_forward =
        other.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
    if (forward.dot(other_forward) < std::cos(60.0 * M_PI / 180.0)) continue;
    const Eigen::Vector3d a = (centre - focus).normalized(),
                          b = (other.Center() - focus).normalized();
    const double angle = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
    if (angle < 1e-6) continue;  // the same centre: no parallax at all
    scored.push_back({std::abs(std::log(angle / kBestAngle)), i});
  }
  std::sort(scored.begin(), scored.end());
  std::vector<int> best;
  for (size_t i = 0; i < scored.size() && static_cast<int>(i) < count; ++i) {
    best.push_back(scored[i].second);
  }
  return best;
}

absl::StatusOr<ReferenceDepth> EstimateReferenceDepth(const std::vector<DepthView>& views,
                                                      int index, const std::vector<int>& neighbours,
                                                      const ReferenceDepthOptions& options) {
  if (absl::Status valid = options.Validate(); !valid.ok()) return valid;
  if (options.estimator == DepthEstimator::kPatchMatch) {
    return EstimatePatchMatchDepth(views, index, neighbours, options.patch_match);
  }
  IBR_RETURN_IF_ERROR(CheckDepthViews(views, index, neighbours));
  const DepthView& ref = views[index];
  const std::vector<double> s = InverseDepths(views, index, neighbours, options);
  const WindowStats stats = StatsOf(ref.grey, options.window);
  cv::Mat standard_deviation;
  cv::sqrt(cv::max(stats.variance, 0.0), standard_deviation);
  const cv::Mat textured = standard_deviation >= options.min_texture;
  if (options.coarse_levels > 0 &&
      std::min(ref.camera.width(), ref.camera.height()) / 2 >= 4 * options.window) {
    return RefineHalfSize(views, index, neighbours, s, stats, textured, options);
  }
  const CostVolume volume = BuildCostVolume(views, index, neighbours, s, stats, textured, options);
  return DepthFromVolume(volume, AggregateSemiGlobally(volume, options.p1, options.p2), s, textured,
                         neighbours, options);
}

void ApplyGeometricConsistency(const std::vector<DepthView>& views,
                               std::vector<ReferenceDepth>& maps,
                               const ReferenceDepthOptions& options) {
  CHECK_EQ(views.size(), maps.size());
  if (options.estimator == DepthEstimator::kPatchMatch) {
    RefineWithGeometricConsistency(views, maps, options.patch_match);
    return;
  }
  // Decide every map from the unfiltered depths of the others, then apply.
  std::vector<cv::Mat> keep(maps.size());
  for (size_t i = 0; i < maps.size(); ++i) {
    if (maps[i].depth.empty()) continue;
    const Camera& ref = views[i].camera;
    keep[i] = cv::Mat::zeros(maps[i].depth.size(), CV_8UC1);
    // A map matched against fewer neighbours than min_consistent needs all of them.
    const int required =
        std::min(options.min_consistent, static_cast<int>(maps[i].neighbours.size()));
#pragma omp parallel for schedule(static)
    for (int r = 0; r < ref.height(); ++r) {
      for (int c = 0; c < ref.width(); ++c) {
        const float z = maps[i].depth.at<float>(r, c);
        if (!(z > 0) || !(maps[i].confidence.at<float>(r, c) > 0)) continue;
        const Eigen::Vector2d pixel(c + 0.5, r + 0.5);
        const Eigen::Vector3d point = ref.WorldFromImg(pixel, z);
        int agree = 0;
        for (int n : maps[i].neighbours) {
          if (maps[n].depth.empty()) continue;
          const Camera& other = views[n].camera;
          const Eigen::Vector3d in_other = other.cam_from_world() * point;
          const auto seen = other.ImgFromCam(in_other);
          if (!seen || !other.InImage(*seen)) continue;
          const int oc = std::min(static_cast<int>(seen->x()), other.width() - 1);
          const int orow = std::min(static_cast<int>(seen->y()), other.height() - 1);
          const float z_other = maps[n].depth.at<float>(orow, oc);
          if (!(maps[n].confidence.at<float>(orow, oc) > 0) || !(z_other > 0) ||
              std::abs(z_other - in_other.z()) > options.consistency_depth * in_other.z()) {
            continue;
          }
          const auto back = ref.ImgFromWorld(other.WorldFromImg(*seen, z_other));
          if (back && (*back - pixel).norm() <= options.consistency_px) ++agree;
        }
        if (agree >= required) keep[i].at<uint8_t>(r, c) = 1;
      }
    }
  }
  for (size_t i = 0; i < maps.size(); ++i) {
    if (!keep[i].empty()) maps[i].confidence.setTo(0.0f, keep[i] == 0);
  }
}

}  // namespace ibr