#include "render/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include <glog/logging.h>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "render/epipolar.h"
#include "render/internal/epipolar_mesh.h"
#include "scene/ranking.h"
#include "render/internal/sampling.h"

namespace ibr {
namespace {

constexpr float kNoDepth = 0.0f;
// A point is hidden from a reference when it is this much farther than what
// the reference's z-buffer holds there (3%: the z-buffer's own interpolation
// error on slanted surfaces stays under it).
constexpr double kOcclusionMargin = 1.03;

cv::Mat ToFloat(const cv::Mat& bgr) {
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3);
  return f;
}

// OpenCV puts pixel centres at integers: conjugate a homography of ours.
cv::Mat ToOpenCvHomography(const Eigen::Matrix3d& h) {
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = shift(1, 2) = 0.5;
  const Eigen::Matrix3d m = shift.inverse() * h * shift;
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

double PlaneDepth(const RenderOptions& options) {
  return options.plane_depth > 0 ? options.plane_depth
                                 : std::sqrt(options.depth_range.near * options.depth_range.far);
}

// The largest image motion, in target pixels, that depth can cause between
// the target and a reference over the depth range: below half a pixel, depth
// does not matter and the homography is exact enough.
double MaxParallax(const Camera& target, const Camera& reference, const DepthRange& range) {
  const double baseline = (target.Center() - reference.Center()).norm();
  const double f = std::max(target.intrinsics().fx, target.intrinsics().fy);
  return f * baseline * (1.0 / range.near - 1.0 / range.far);
}

bool SamePose(const Camera& a, const Camera& b) {
  const double scale = std::max({1.0, a.Center().norm(), b.Center().norm()});
  return (a.Center() - b.Center()).norm() <= 1e-9 * scale &&
         a.cam_from_world().rotation.angularDistance(b.cam_from_world().rotation) <= 1e-9 &&
         a.intrinsics() == b.intrinsics();
}

// --- plane sweep (Yang et al.; Collins' space sweep) -----------------------

cv::Mat PlaneSweepDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                        const RenderOptions& options) {
  const cv::Size size(target.width(), target.height());
  const int k = static_cast<int>(refs.size());
  std::vector<EpipolarGeometry> geometry;
  for (const ReferenceView& ref : refs) geometry.emplace_back(target, ref.camera);
  const Eigen::Matrix3d k_target_inv = target.intrinsics().K().inverse();
  std::vector<cv::Mat> grey;
  for (const ReferenceView& ref : refs) grey.push_back(ToGrey(ref.bgr));
  cv::Mat best_cost(size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat depth(size, CV_32FC1, cv::Scalar(kNoDepth));
  const int planes = std::max(options.planes, 2);
  const double s_far = 1.0 / options.depth_range.far, s_near = 1.0 / options.depth_range.near;
  const float truncation = static_cast<float>(options.truncation);
  // Out-of-image pixels warp to NaN, so that any difference with them is NaN
  // and is replaced by the truncation below.
  const float kOutside = std::numeric_limits<float>::quiet_NaN();
  std::vector<cv::Mat> warped(k);
  cv::Mat cost, diff;
  std::vector<Camera> cameras;
  for (const ReferenceView& ref : refs) cameras.push_back(ref.camera);
  const int anchor = static_cast<int>(SelectReferences(target, cameras, 1, PlaneDepth(options))[0]);
  for (int i = 0; i < planes; ++i) {
    const double d = 1.0 / (s_far + (s_near - s_far) * i / (planes - 1));
    for (int j = 0; j < k; ++j) {
      // The plane z = d of the target: x_ref ~ K_ref (R + t n^T / d) K_target^-1 x.
      Eigen::Matrix3d m = geometry[j].rotation();
      m.col(2) += geometry[j].translation() / d;
      const Eigen::Matrix3d h = refs[j].camera.intrinsics().K() * m * k_target_inv;
      cv::warpPerspective(grey[j], warped[j], ToOpenCvHomography(h), size,
                          cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                          cv::Scalar(kOutside));
    }
    // Truncated differences of the anchor with each other reference, the
    // same cost as the epipolar search.
    cost = cv::Mat::zeros(size, CV_32FC1);
    for (int b = 0; b < k; ++b) {
      if (b == anchor) continue;
      cv::absdiff(warped[anchor], warped[b], diff);
      cv::patchNaNs(diff, truncation);
      cv::min(diff, truncation, diff);
      cost += diff;
    }
    cv::boxFilter(cost, cost, -1, cv::Size(options.window, options.window));
    cv::Mat better = cost < best_cost;
    cost.copyTo(best_cost, better);
    depth.setTo(static_cast<float>(d), better);
  }
  return depth;
}

}  // namespace

const char* RenderMethodName(RenderMethod method) {
  switch (method) {
    case RenderMethod::kAuto:
      return "auto";
    case RenderMethod::kEpipolar:
      return "epipolar";
    case RenderMethod::kPlaneSweep:
      return "planesweep";
    case RenderMethod::kNearest:
      return "nearest";
    case RenderMethod::kHomography:
      return "homography";
    case RenderMethod::kOracle:
      return "oracle";
  }
  return "?";
}

absl::StatusOr<RenderMethod> ParseRenderMethod(const std::string& name) {
  for (RenderMethod m : {RenderMethod::kAuto, RenderMethod::kEpipolar, RenderMethod::kPlaneSweep,
                         RenderMethod::kNearest, RenderMethod::kHomography, RenderMethod::kOracle}) {
    if (name == RenderMethodName(m)) return m;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown method '", name, "' (known: auto, epipolar, planesweep, nearest, homography, oracle)"));
}

const char* MatchCostName(RenderOptions::MatchCost cost) {
  switch (cost) {
    case RenderOptions::MatchCost::kSad:
      return "sad";
    case RenderOptions::MatchCost::kZncc:
      return "zncc";
    case RenderOptions::MatchCost::kCensus:
      return "census";
  }
  return "?";
}

absl::StatusOr<RenderOptions::MatchCost> ParseMatchCost(const std::string& name) {
  for (auto cost : {RenderOptions::MatchCost::kSad, RenderOptions::MatchCost::kZncc,
                    RenderOptions::MatchCost::kCensus}) {
    if (name == MatchCostName(cost)) return cost;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown matching cost '", name, "' (known: sad, zncc, census)"));
}

std::vector<size_t> SelectReferences(const Camera& target, const std::vector<Camera>& cameras,
                                     int k, double focus_depth) {
  const Viewpoint view = ViewOf(target, focus_depth);
  std::vector<size_t> order(cameras.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> angular, facing, distance;
  for (const Camera& camera : cameras) {
    const Viewpoint reference = ViewOf(camera, focus_depth);
    angular.push_back(AngularWeight(view, {reference.position, reference.forward}));
    // Ties (references sharing the target's centre see the focus point along
    // the same ray) go to the one facing the same way, then the nearest.
    facing.push_back(reference.forward.dot(view.forward));
    distance.push_back((camera.Center() - view.position).norm());
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (angular[a] != angular[b]) return angular[a] > angular[b];
    if (facing[a] != facing[b]) return facing[a] > facing[b];
    return distance[a] < distance[b];
  });
  order.resize(std::min<size_t>(order.size(), static_cast<size_t>(std::max(k, 1))));
  return order;
}

DepthRange TargetDepthRange(const DepthRange& scene, const Camera& target,
                            const std::vector<ReferenceView>& refs) {
  double offset = 0;
  for (const ReferenceView& ref : refs) {
    offset = std::max(offset, (ref.camera.Center() - target.Center()).norm());
  }
  return {std::max(0.5 * scene.near, scene.near - offset), scene.far + offset};
}

void BlendWithDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                    const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                    cv::Mat* coverage) {
  const RenderOptions::Blending blending = options.blending;
  const bool occlusion = options.occlusion;
  const double consistency = options.consistency;
  CHECK_EQ(depth.type(), CV_32FC1);
  constexpr int kMaxRefs = 8;
  const int width = target.width(), height = target.height();
  const int k = std::min(static_cast<int>(refs.size()), kMaxRefs);
  bgr->create(height, width, CV_8UC3);
  coverage->create(height, width, CV_8UC1);
  // Everything in the target's camera frame. A pixel p at depth d is the point
  // X = d K^-1 p, seen in reference j at h ~ d * (H_j p) + K_j t_j with H_j the
  // infinite homography: linear along a row, so a step right adds H_j's first
  // column (the same incremental form as the epipolar search).
  std::vector<cv::Mat> colour;
  std::vector<EpipolarGeometry> geometry;
  std::vector<Eigen::Vector3d> centre;  // reference centres in the target frame
  for (int j = 0; j < k; ++j) {
    colour.push_back(ToFloat(refs[j].bgr));
    geometry.emplace_back(target, refs[j].camera);
    centre.push_back(-(geometry[j].rotation().transpose() * geometry[j].translation()));
  }
  const Eigen::Matrix3d k_inv = target.intrinsics().K().inverse();
  // Occlusion: what each reference sees of the depth, a z-buffer made by
  // splatting every target pixel's point into it (a 2x2 footprint, so a
  // surface the reference sees magnified leaves no holes). A point farther
  // than the z-buffer there is hidden from that reference by a nearer one.
  std::vector<cv::Mat> zbuffer(k);
  if (occlusion) {
    // Two halves of the target's rows per reference, each into its own
    // buffer (no write races), merged by a minimum.
    std::vector<cv::Mat> half(2 * k);
#pragma omp parallel for schedule(dynamic, 1)
    for (int task = 0; task < 2 * k; ++task) {
      const int j = task / 2;
      cv::Mat& z = half[task];
      z.create(refs[j].bgr.size(), CV_32FC1);
      z.setTo(std::numeric_limits<float>::infinity());
      const Eigen::Matrix3d h = geometry[j].InfiniteHomography();
      const Eigen::Vector3d b = refs[j].camera.intrinsics().K() * geometry[j].translation();
      const int from = task % 2 == 0 ? 0 : height / 2, to = task % 2 == 0 ? height / 2 : height;
      for (int r = from; r < to; ++r) {
        const float* row_depth = depth.ptr<float>(r);
        const Eigen::Vector3d a = h * Eigen::Vector3d(0.5, r + 0.5, 1.0);
        double ax = a.x(), ay = a.y(), az = a.z();
        for (int c = 0; c < width; ++c, ax += h(0, 0), ay += h(1, 0), az += h(2, 0)) {
          const double d = row_depth[c];
          if (!(d > 0 && d < std::numeric_limits<float>::max())) continue;
          const double pz = d * az + b.z();
          if (!(pz > 0)) continue;
          // The 2x2 pixels around the point, OpenCV indices; +1 keeps the cast a floor.
          const double x = (d * ax + b.x()) / pz + 0.5, y = (d * ay + b.y()) / pz + 0.5;
          if (!(x > 0 && y > 0 && x < z.cols + 1 && y < z.rows + 1)) continue;
          const int x1 = static_cast<int>(x), y1 = static_cast<int>(y);  // x0 + 1
          const float zf = static_cast<float>(pz);
          for (int yy = std::max(y1 - 1, 0); yy <= std::min(y1, z.rows - 1); ++yy) {
            float* zrow = z.ptr<float>(yy);
            for (int xx = std::max(x1 - 1, 0); xx <= std::min(x1, z.cols - 1); ++xx) {
              zrow[xx] = std::min(zrow[xx], zf);
            }
          }
        }
      }
    }
    for (int j = 0; j < k; ++j) cv::min(half[2 * j], half[2 * j + 1], zbuffer[j]);
  }
#pragma omp parallel for schedule(dynamic, 8)
  for (int r = 0; r < height; ++r) {
    auto* out = bgr->ptr<cv::Vec3b>(r);
    auto* seen = coverage->ptr<uchar>(r);
    const float* row_depth = depth.ptr<float>(r);
    Eigen::Vector3d a[kMaxRefs], da[kMaxRefs], b[kMaxRefs];
    for (int j = 0; j < k; ++j) {
      const Eigen::Matrix3d h = geometry[j].InfiniteHomography();
      a[j] = h * Eigen::Vector3d(0.5, r + 0.5, 1.0);
      da[j] = h.col(0);
      b[j] = refs[j].camera.intrinsics().K() * geometry[j].translation();
    }
    Eigen::Vector3d ray = k_inv * Eigen::Vector3d(0.5, r + 0.5, 1.0);
    const Eigen::Vector3d dray = k_inv.col(0);
    for (int c = 0; c < width; ++c, ray += dray) {
      const double d = row_depth[c];
      out[c] = cv::Vec3b(0, 0, 0);
      seen[c] = 0;
      if (!(d > 0) || !std::isfinite(d)) {
        for (int j = 0; j < k; ++j) a[j] += da[j];
        continue;
      }
      const Eigen::Vector3d point = d * ray;
      const Eigen::Vector3d to_target = (-point).normalized();
      // The samples and ray-angle cosines of the references that see the point.
      float samples[kMaxRefs][3];
      double cosines[kMaxRefs];
      int n = 0;
      for (int j = 0; j < k; ++j) {
        const Eigen::Vector3d hj = d * a[j] + b[j];
        a[j] += da[j];
        if (!(hj.z() > 0)) continue;
        const double x = hj.x() / hj.z(), y = hj.y() / hj.z();
        if (!SampleF<3>(colour[j], x, y, samples[n])) continue;
        if (occlusion && hj.z() > kOcclusionMargin * zbuffer[j].at<float>(static_cast<int>(y),
                                                                          static_cast<int>(x))) {
          continue;  // something nearer is in the way
        }
        cosines[n] = (centre[j] - point).normalized().dot(to_target);
        if (cosines[n] > 0) ++n;
      }
      double weights[kMaxRefs];
      if (blending == RenderOptions::Blending::kCosine || n == 1) {
        for (int j = 0; j < n; ++j) weights[j] = cosines[j];
      } else {
        // Angles from 1 - cos = 2 sin^2(angle / 2), exact and cheaper than acos.
        double angles[kMaxRefs], worst = 0;
        for (int j = 0; j < n; ++j) {
          angles[j] = 2 * std::asin(std::sqrt(std::max(0.0, 0.5 * (1 - cosines[j]))));
          worst = std::max(worst, angles[j]);
        }
        // Relative to the worst angle (plus a little, so that it keeps a small
        // weight and equal angles blend equally).
        const double scale = worst * 1.1 + 1e-12;
        for (int j = 0; j < n; ++j) weights[j] = 1.0 - angles[j] / scale;
      }
      // Photo-consistency: a sample that disagrees with the best-weighted one
      // (the best-aligned reference) by a mean |colour difference| d loses
      // weight by 1 / (1 + (d / tau)^2): where the depth is wrong, or the point
      // hidden from a reference, the references disagree, and a blend of them
      // would ghost; the best-aligned one alone is sharper.
      if (consistency > 0 && n > 1) {
        int top = 0;
        for (int j = 1; j < n; ++j) {
          if (weights[j] > weights[top]) top = j;
        }
        for (int j = 0; j < n; ++j) {
          const double d = (std::abs(samples[j][0] - samples[top][0]) +
                            std::abs(samples[j][1] - samples[top][1]) +
                            std::abs(samples[j][2] - samples[top][2])) /
                           (3 * consistency);
          weights[j] /= 1 + d * d;
        }
      }
      double total = 0, acc[3] = {0, 0, 0};
      for (int j = 0; j < n; ++j) {
        total += weights[j];
        for (int ch = 0; ch < 3; ++ch) acc[ch] += weights[j] * samples[j][ch];
      }
      if (total <= 0) continue;
      for (int ch = 0; ch < 3; ++ch) out[c][ch] = cv::saturate_cast<uchar>(acc[ch] / total);
      seen[c] = 255;
    }
  }
}

absl::StatusOr<RenderResult> RenderView(const Camera& target,
                                        const std::vector<ReferenceView>& refs,
                                        const RenderOptions& options) {
  if (refs.empty()) return absl::InvalidArgumentError("render: no reference images");
  const DepthRange& range = options.depth_range;
  if (!(range.near > 0) || !(range.far > range.near) || !std::isfinite(range.far)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "render: depth range %g..%g: need 0 < near < far, finite", range.near, range.far));
  }
  if (options.mesh_step < 1 || options.min_step < 1 || options.patch_radius < 0 ||
      options.window < 1 || options.window % 2 == 0) {
    return absl::InvalidArgumentError(
        "render: need mesh_step >= 1, min_step >= 1, patch_radius >= 0 and an odd window >= 1");
  }
  if (options.match_cost != RenderOptions::MatchCost::kSad &&
      (options.patch_radius < 1 || options.patch_radius > 3)) {
    return absl::InvalidArgumentError(
        "render: zncc and census need a patch radius of 1 to 3 (census holds 64 taps)");
  }
  for (const ReferenceView& ref : refs) {
    if (ref.bgr.type() != CV_8UC3 || ref.bgr.cols != ref.camera.width() ||
        ref.bgr.rows != ref.camera.height()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "render: reference ", ref.id.value(), " is not a CV_8UC3 image of its camera's size"));
    }
  }

  if (refs.size() < 2 &&
      (options.method == RenderMethod::kEpipolar || options.method == RenderMethod::kPlaneSweep)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "render: ", RenderMethodName(options.method),
        " compares references and needs at least 2 (got 1)"));
  }
  RenderResult result;
  RenderMethod method = options.method;
  // The homography's plane: fronto-parallel at PlaneDepth, unless auto finds the scene's.
  InverseDepthPlane plane{0, 0, 1.0 / PlaneDepth(options)};
  if (method == RenderMethod::kAuto) {
    // Skip what the scene does not need, cheapest test first.
    for (const ReferenceView& ref : refs) {
      if (SamePose(target, ref.camera)) {
        result.bgr = ref.bgr.clone();
        result.coverage = cv::Mat(ref.bgr.size(), CV_8UC1, cv::Scalar(255));
        result.method = RenderMethod::kNearest;
        result.reason = absl::StrCat("target coincides with reference ", ref.id.value());
        return result;
      }
    }
    double parallax = 0;
    bool pure_rotation = true;
    for (const ReferenceView& ref : refs) {
      parallax = std::max(parallax, MaxParallax(target, ref.camera, range));
      pure_rotation = pure_rotation && EpipolarGeometry(target, ref.camera).centres_coincide();
    }
    if (pure_rotation) {
      method = RenderMethod::kHomography;
      result.reason = "all centres coincide (pure rotation): the homography is exact";
    } else if (refs.size() < 2) {
      method = RenderMethod::kHomography;
      result.reason = "one reference: nothing to compare depths with, the plane proxy";
    } else if (parallax < 0.5) {
      method = RenderMethod::kHomography;
      result.reason = absl::StrFormat(
          "depth moves pixels by at most %.2f px over the depth range: the homography is "
          "exact to half a pixel",
          parallax);
    } else if (double residual = 0; auto fit = ProbeScenePlane(target, refs, options, &residual)) {
      method = RenderMethod::kHomography;
      plane = *fit;
      result.reason = absl::StrFormat(
          "the view shows one plane (90%% of the probes within %.2f px of it): its homography",
          residual);
    } else {
      method = RenderMethod::kEpipolar;
      result.reason = absl::StrFormat("parallax up to %.0f px: depth search", parallax);
    }
  } else {
    result.reason = RenderMethodName(method);
  }
  result.method = method;

  const int width = target.width(), height = target.height();
  switch (method) {
    case RenderMethod::kNearest: {
      std::vector<Camera> cameras;
      for (const ReferenceView& ref : refs) cameras.push_back(ref.camera);
      const size_t best = SelectReferences(target, cameras, 1, PlaneDepth(options))[0];
      cv::resize(refs[best].bgr, result.bgr, cv::Size(width, height), 0, 0, cv::INTER_AREA);
      result.coverage = cv::Mat(height, width, CV_8UC1, cv::Scalar(255));
      break;
    }
    case RenderMethod::kHomography:
      result.depth = PlaneDepthMap(plane, width, height);
      break;
    case RenderMethod::kOracle:
      if (options.oracle_depth.type() != CV_32FC1 || options.oracle_depth.cols != width ||
          options.oracle_depth.rows != height) {
        return absl::InvalidArgumentError("render: oracle needs the target's depth (CV_32FC1)");
      }
      result.depth = options.oracle_depth;
      break;
    case RenderMethod::kEpipolar:
      result.depth = EpipolarMeshDepth(target, refs, options, &result.mesh);
      break;
    case RenderMethod::kPlaneSweep:
      result.depth = PlaneSweepDepth(target, refs, options);
      break;
    case RenderMethod::kAuto:
      LOG(FATAL) << "auto was resolved above";
  }
  if (!result.depth.empty()) {
    BlendWithDepth(target, refs, result.depth, options, &result.bgr, &result.coverage);
  }
  if (cv::countNonZero(result.coverage) == 0) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "render: no reference sees any part of the target view (%d references tried)",
        refs.size()));
  }
  return result;
}

}  // namespace ibr
