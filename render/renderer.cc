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
#include "render/ranking.h"

namespace ibr {
namespace {

constexpr float kNoDepth = 0.0f;

Viewpoint ViewOf(const Camera& camera, double focus_depth) {
  Viewpoint view;
  view.position = camera.Center();
  view.forward = camera.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
  view.focus_depth = focus_depth;
  return view;
}

// Bilinear sample of a CV_32FC(n) image at a continuous coordinate (pixel
// centres at +0.5); false outside the area where all four taps exist.
template <int kChannels>
bool SampleF(const cv::Mat& image, double x, double y, float* out) {
  const double u = x - 0.5, v = y - 0.5;
  if (!(u >= 0 && v >= 0 && u <= image.cols - 1 && v <= image.rows - 1)) return false;
  const int x0 = std::min(static_cast<int>(u), image.cols - 2);
  const int y0 = std::min(static_cast<int>(v), image.rows - 2);
  const float fx = static_cast<float>(u - x0), fy = static_cast<float>(v - y0);
  const float* r0 = image.ptr<float>(y0) + x0 * kChannels;
  const float* r1 = image.ptr<float>(y0 + 1) + x0 * kChannels;
  for (int c = 0; c < kChannels; ++c) {
    const float top = r0[c] + fx * (r0[c + kChannels] - r0[c]);
    const float bottom = r1[c] + fx * (r1[c + kChannels] - r1[c]);
    out[c] = top + fy * (bottom - top);
  }
  return true;
}

// The (2r+1)^2 patch of a CV_32FC1 image centred at a continuous coordinate,
// by bilinear interpolation: every tap shares the centre's fractional offset,
// so the weights are computed once. False where the patch leaves the image.
bool SamplePatch(const cv::Mat& grey, double x, double y, int r, float* out) {
  const double u = x - 0.5 - r, v = y - 0.5 - r;  // top-left tap, OpenCV indices
  if (!(u >= 0 && v >= 0 && u + 2 * r < grey.cols - 1 && v + 2 * r < grey.rows - 1)) return false;
  const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
  const float fx = static_cast<float>(u - x0), fy = static_cast<float>(v - y0);
  const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
  const int side = 2 * r + 1;
  for (int dy = 0; dy < side; ++dy) {
    const float* top = grey.ptr<float>(y0 + dy) + x0;
    const float* bottom = grey.ptr<float>(y0 + dy + 1) + x0;
    for (int dx = 0; dx < side; ++dx) {
      *out++ = w00 * top[dx] + w10 * top[dx + 1] + w01 * bottom[dx] + w11 * bottom[dx + 1];
    }
  }
  return true;
}

cv::Mat ToFloat(const cv::Mat& bgr) {
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3);
  return f;
}

cv::Mat ToGrey(const cv::Mat& bgr) {
  cv::Mat grey, f;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(f, CV_32F);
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

// --- the epipolar mesh (thesis §5.2.3) ------------------------------------

struct MeshDepth {
  cv::Mat inverse_depth;  // CV_64F per vertex (rows x cols of the grid)
  int textureless = 0;    // vertices that took their depth from neighbours
};

// The grid positions along one axis: every `step` pixels from the first pixel
// centre, and the last pixel centre.
std::vector<double> GridAxis(int size, int step) {
  std::vector<double> axis;
  for (double x = 0.5; x < size - 0.5; x += step) axis.push_back(x);
  axis.push_back(size - 0.5);
  return axis;
}

// One sweep of depth hypotheses for one vertex: `count` values of the search
// parameter (inverse depth, or depth) from `first` by `delta`, each reference's
// epipolar segment stepped incrementally (thesis §5.2.3): the homogeneous
// point is a + s b in inverse depth s, or, up to scale, d a + b in depth d, so
// each hypothesis adds a fixed vector.
struct Sweep {
  std::vector<double> cost;  // per hypothesis; infinity where < 2 references see it
  int best = -1;
  double spread = 0;  // grey std of the best hypothesis's patch (first seeing reference)
};

void SweepVertex(const std::vector<EpipolarGeometry::Segment>& segments,
                 const std::vector<char>& valid, const std::vector<cv::Mat>& grey,
                 const RenderOptions& options, double first, double delta, int count,
                 Sweep& sweep, std::vector<float>& values, std::vector<Eigen::Vector3d>& h) {
  const int k = static_cast<int>(grey.size());
  const int r = options.patch_radius;
  const int patch = (2 * r + 1) * (2 * r + 1);
  std::vector<Eigen::Vector3d> step(k);
  for (int j = 0; j < k; ++j) {
    if (!valid[j]) continue;
    const EpipolarGeometry::Segment& segment = segments[j];
    if (options.inverse_depth) {
      h[j] = segment.At(first);
      step[j] = delta * segment.b;
    } else {
      h[j] = first * segment.a + segment.b;
      step[j] = delta * segment.a;
    }
  }
  sweep.cost.assign(count, std::numeric_limits<double>::infinity());
  sweep.best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<char> seen(k);
  for (int i = 0; i < count; ++i) {
    int n = 0;
    for (int j = 0; j < k; ++j) {
      seen[j] = 0;
      if (!valid[j]) continue;
      const Eigen::Vector3d at = h[j];
      h[j] += step[j];
      if (!(at.z() > 0)) continue;  // this hypothesis is behind the reference
      seen[j] = SamplePatch(grey[j], at.x() / at.z(), at.y() / at.z(), r,
                            &values[static_cast<size_t>(j) * patch]);
      n += seen[j];
    }
    if (n < 2) continue;
    // Truncated pairwise differences; a pair with an unseen view costs T.
    const double truncation = options.truncation;
    double c = 0;
    int pairs = 0;
    for (int a = 0; a < k; ++a) {
      for (int b = a + 1; b < k; ++b, ++pairs) {
        if (!seen[a] || !seen[b]) {
          c += truncation * patch;
          continue;
        }
        const float* va = &values[static_cast<size_t>(a) * patch];
        const float* vb = &values[static_cast<size_t>(b) * patch];
        for (int p = 0; p < patch; ++p) c += std::min<double>(std::abs(va[p] - vb[p]), truncation);
      }
    }
    sweep.cost[i] = c / (pairs * patch);
    if (sweep.cost[i] < best_cost) {
      best_cost = sweep.cost[i];
      sweep.best = i;
      for (int j = 0; j < k; ++j) {
        if (!seen[j]) continue;
        double m = 0, m2 = 0;
        for (int p = 0; p < patch; ++p) {
          const double v = values[static_cast<size_t>(j) * patch + p];
          m += v;
          m2 += v * v;
        }
        m /= patch;
        sweep.spread = std::sqrt(std::max(0.0, m2 / patch - m * m));
        break;
      }
    }
  }
}

// The offset of the parabola's vertex through the costs around `best`, in
// samples (0 at the ends or when the three costs do not make a minimum).
double ParabolaOffset(const std::vector<double>& cost, int best) {
  if (best <= 0 || best + 1 >= static_cast<int>(cost.size())) return 0;
  if (!std::isfinite(cost[best - 1]) || !std::isfinite(cost[best + 1])) return 0;
  const double denom = cost[best - 1] - 2 * cost[best] + cost[best + 1];
  return denom > 0 ? 0.5 * (cost[best - 1] - cost[best + 1]) / denom : 0;
}

MeshDepth SearchMeshDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                          const RenderOptions& options, const std::vector<double>& xs,
                          const std::vector<double>& ys) {
  const int k = static_cast<int>(refs.size());
  std::vector<cv::Mat> grey;
  std::vector<EpipolarGeometry> geometry;
  for (const ReferenceView& ref : refs) {
    grey.push_back(ToGrey(ref.bgr));
    geometry.emplace_back(target, ref.camera);
  }
  const int samples = std::max(options.depth_samples, 2);
  const int patch = (2 * options.patch_radius + 1) * (2 * options.patch_radius + 1);
  const double near = options.depth_range.near, far = options.depth_range.far;
  // The search parameter: inverse depth from 1/far to 1/near, or depth.
  const double first = options.inverse_depth ? 1.0 / far : near;
  const double last = options.inverse_depth ? 1.0 / near : far;
  const double delta = (last - first) / (samples - 1);

  MeshDepth mesh;
  mesh.inverse_depth.create(static_cast<int>(ys.size()), static_cast<int>(xs.size()), CV_64F);
  cv::Mat confident(mesh.inverse_depth.size(), CV_8U);
#pragma omp parallel for schedule(dynamic, 1)
  for (int row = 0; row < static_cast<int>(ys.size()); ++row) {
    std::vector<float> values(static_cast<size_t>(k) * patch);
    std::vector<char> valid(k);
    std::vector<EpipolarGeometry::Segment> segments(k);
    std::vector<Eigen::Vector3d> h(k);
    Sweep coarse, fine;
    for (int col = 0; col < static_cast<int>(xs.size()); ++col) {
      const Eigen::Vector2d pixel(xs[col], ys[row]);
      for (int j = 0; j < k; ++j) {
        const auto segment = geometry[j].SegmentOf(pixel, near, far);
        valid[j] = segment.has_value();
        if (valid[j]) segments[j] = *segment;
      }
      SweepVertex(segments, valid, grey, options, first, delta, samples, coarse, values, h);
      double parameter = 0;
      bool ok = false;
      if (coarse.best >= 0) {
        // A second minimum almost as good, away from the winner, means the
        // match is ambiguous (repetitive texture).
        double runner_up = std::numeric_limits<double>::infinity();
        for (int i = 0; i < samples; ++i) {
          if (std::abs(i - coarse.best) > 2) runner_up = std::min(runner_up, coarse.cost[i]);
        }
        const bool distinct = !(coarse.cost[coarse.best] > options.ambiguity * runner_up);
        ok = coarse.spread >= options.textureless_std && distinct;
        parameter = first + (coarse.best + ParabolaOffset(coarse.cost, coarse.best)) * delta;
        // Refinement: `refine_samples` hypotheses over the two coarse steps
        // around the winner, then the parabola there.
        if (options.refine_samples >= 3) {
          const double from = first + (coarse.best - 1) * delta;
          const double fine_delta = 2 * delta / (options.refine_samples - 1);
          SweepVertex(segments, valid, grey, options, from, fine_delta, options.refine_samples,
                      fine, values, h);
          if (fine.best >= 0) {
            parameter = from + (fine.best + ParabolaOffset(fine.cost, fine.best)) * fine_delta;
          }
        }
      }
      double s = 0;
      if (coarse.best >= 0) s = options.inverse_depth ? parameter : 1.0 / parameter;
      mesh.inverse_depth.at<double>(row, col) = s > 0 ? s : 1.0 / far;
      confident.at<uchar>(row, col) = ok;
    }
  }
  // Textureless or unmatched vertices take the mean inverse depth of their
  // confident neighbours, growing inwards from the confident ones.
  mesh.textureless = static_cast<int>(confident.total()) - cv::countNonZero(confident);
  for (bool changed = true; changed;) {
    changed = false;
    cv::Mat next = confident.clone();
    for (int row = 0; row < confident.rows; ++row) {
      for (int col = 0; col < confident.cols; ++col) {
        if (confident.at<uchar>(row, col)) continue;
        double sum = 0;
        int n = 0;
        for (const auto& [dr, dc] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
          const int rr = row + dr, cc = col + dc;
          if (rr < 0 || cc < 0 || rr >= confident.rows || cc >= confident.cols) continue;
          if (!confident.at<uchar>(rr, cc)) continue;
          sum += mesh.inverse_depth.at<double>(rr, cc);
          ++n;
        }
        if (n == 0) continue;
        mesh.inverse_depth.at<double>(row, col) = sum / n;
        next.at<uchar>(row, col) = 1;
        changed = true;
      }
    }
    confident = next;
  }
  // Nothing confident at all (a blank view): the proxy plane.
  if (cv::countNonZero(confident) == 0) mesh.inverse_depth.setTo(1.0 / PlaneDepth(options));
  return mesh;
}

// Per-pixel depth from the vertex grid: each grid cell is two triangles, and
// inverse depth is interpolated linearly in the image inside each (exact for
// a planar patch).
cv::Mat RasterizeMesh(const MeshDepth& mesh, const std::vector<double>& xs,
                      const std::vector<double>& ys, int width, int height) {
  cv::Mat depth(height, width, CV_32FC1);
#pragma omp parallel for
  for (int r = 0; r < height; ++r) {
    const double y = r + 0.5;
    const int gy = std::clamp(static_cast<int>(std::upper_bound(ys.begin(), ys.end(), y) - ys.begin()) - 1,
                              0, static_cast<int>(ys.size()) - 2);
    const double v = std::clamp((y - ys[gy]) / (ys[gy + 1] - ys[gy]), 0.0, 1.0);
    int gx = 0;
    for (int c = 0; c < width; ++c) {
      const double x = c + 0.5;
      while (gx + 2 < static_cast<int>(xs.size()) && x > xs[gx + 1]) ++gx;
      const double u = std::clamp((x - xs[gx]) / (xs[gx + 1] - xs[gx]), 0.0, 1.0);
      const double s00 = mesh.inverse_depth.at<double>(gy, gx);
      const double s10 = mesh.inverse_depth.at<double>(gy, gx + 1);
      const double s01 = mesh.inverse_depth.at<double>(gy + 1, gx);
      const double s11 = mesh.inverse_depth.at<double>(gy + 1, gx + 1);
      const double s = u + v <= 1 ? s00 + u * (s10 - s00) + v * (s01 - s00)
                                  : s11 + (1 - u) * (s01 - s11) + (1 - v) * (s10 - s11);
      depth.at<float>(r, c) = s > 0 ? static_cast<float>(1.0 / s) : kNoDepth;
    }
  }
  return depth;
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
    // Truncated pairwise differences, the same cost as the epipolar search.
    cost = cv::Mat::zeros(size, CV_32FC1);
    int pairs = 0;
    for (int a = 0; a < k; ++a) {
      for (int b = a + 1; b < k; ++b, ++pairs) {
        cv::absdiff(warped[a], warped[b], diff);
        cv::patchNaNs(diff, truncation);
        cv::min(diff, truncation, diff);
        cost += diff;
      }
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
                    const cv::Mat& depth, RenderOptions::Blending blending, cv::Mat* bgr,
                    cv::Mat* coverage) {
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
        if (!(hj.z() > 0) ||
            !SampleF<3>(colour[j], hj.x() / hj.z(), hj.y() / hj.z(), samples[n])) {
          continue;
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
  if (options.mesh_step < 1 || options.patch_radius < 0 || options.window < 1 ||
      options.window % 2 == 0) {
    return absl::InvalidArgumentError(
        "render: need mesh_step >= 1, patch_radius >= 0 and an odd window >= 1");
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
      result.depth = cv::Mat(height, width, CV_32FC1, cv::Scalar(PlaneDepth(options)));
      break;
    case RenderMethod::kOracle:
      if (options.oracle_depth.type() != CV_32FC1 || options.oracle_depth.cols != width ||
          options.oracle_depth.rows != height) {
        return absl::InvalidArgumentError("render: oracle needs the target's depth (CV_32FC1)");
      }
      result.depth = options.oracle_depth;
      break;
    case RenderMethod::kEpipolar: {
      const std::vector<double> xs = GridAxis(width, options.mesh_step);
      const std::vector<double> ys = GridAxis(height, options.mesh_step);
      const MeshDepth mesh = SearchMeshDepth(target, refs, options, xs, ys);
      result.depth = RasterizeMesh(mesh, xs, ys, width, height);
      break;
    }
    case RenderMethod::kPlaneSweep:
      result.depth = PlaneSweepDepth(target, refs, options);
      break;
    case RenderMethod::kAuto:
      LOG(FATAL) << "auto was resolved above";
  }
  if (!result.depth.empty()) {
    BlendWithDepth(target, refs, result.depth, options.blending, &result.bgr, &result.coverage);
  }
  if (cv::countNonZero(result.coverage) == 0) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "render: no reference sees any part of the target view (%d references tried)",
        refs.size()));
  }
  return result;
}

}  // namespace ibr
