#include "render/known_background.h"

#include <glog/logging.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "render/epipolar.h"
#include "scene/io/depth_io.h"

namespace ibr {
namespace {

constexpr auto kNoSurface = static_cast<uchar>(DepthProvenance::kNoSurface);

// The ray's walk steps by at least this share of its inverse-depth range: a
// ray along a silhouette, proven a pixel at a time, would otherwise cost a
// step per pixel of its projection.
constexpr double kMinStep = 1.0 / 32;

// A reference as the walk sees it: a target pixel p at inverse depth w lands
// at h = H p + w e (homogeneous), H the infinite homography, e the epipole.
struct NoSurfaceReference {
  Eigen::Matrix3d homography;
  Eigen::Vector3d epipole;
  const cv::Mat* distance;  // NoSurfaceDistance
  double width, height;

  // The inverse depth up to which, from `w`, the ray whose point at infinity
  // lands at `a` (= H p) projects onto no-surface pixels only; -1 where its
  // point at `w` is not on one.
  double Reach(const Eigen::Vector3d& a, double w) const {
    const Eigen::Vector3d h = a + w * epipole;
    if (!(h.z() > 1e-12)) return -1;
    const double x = h.x() / h.z(), y = h.y() / h.z();
    if (!(x >= 0 && y >= 0 && x < width && y < height)) return -1;
    const float d = distance->at<float>(static_cast<int>(y), static_cast<int>(x));
    if (!(d > 0)) return -1;
    // The disc of no-surface pixels around the point, inside the image; at
    // least a pixel (the next point is tested again).
    const double border = std::min({x, y, width - x, height - y});
    const double radius = std::max(1.0, std::min(d - 1.5, border));
    // The projection moves by |dw| |g| / (h_z + dw e_z), g = e_xy - (x, y) e_z:
    // solved for dw where it reaches `radius`; never, where the projection
    // converges inside the disc (the rest of the ray lands there).
    const double g = std::hypot(epipole.x() - x * epipole.z(), epipole.y() - y * epipole.z());
    const double denominator = g - radius * epipole.z();
    if (!(denominator > 0)) return std::numeric_limits<double>::infinity();
    return w + radius * h.z() / denominator;
  }
};

// Whether the ray of target pixel `p` (homogeneous) is empty from inverse
// depth `w_far` to `w_near`.
bool RayIsEmpty(const std::vector<NoSurfaceReference>& refs, const Eigen::Vector3d& p,
                double w_far, double w_near, std::vector<Eigen::Vector3d>& at_infinity) {
  for (size_t j = 0; j < refs.size(); ++j) at_infinity[j] = refs[j].homography * p;
  const double min_step = kMinStep * (w_near - w_far);
  for (double w = w_far; w < w_near;) {
    double reach = -1;
    for (size_t j = 0; j < refs.size() && !(reach > w); ++j) {
      reach = refs[j].Reach(at_infinity[j], w);
    }
    if (!(reach > w)) return false;
    w = std::max(reach, w + min_step);
  }
  return true;
}

uchar Median(const std::array<int, 256>& histogram, int count) {
  int seen = 0;
  for (int v = 0; v < 256; ++v) {
    seen += histogram[v];
    if (2 * seen > count) return static_cast<uchar>(v);
  }
  return 255;
}

}  // namespace

cv::Mat NoSurfaceDistance(const cv::Mat& provenance) {
  if (provenance.empty()) return {};
  const cv::Mat background = provenance == kNoSurface;
  if (cv::countNonZero(background) == 0) return {};
  cv::Mat distance;
  cv::distanceTransform(background, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return distance;
}

cv::Vec3b NoSurfaceColour(const cv::Mat& bgr, const cv::Mat& provenance) {
  CHECK_EQ(bgr.type(), CV_8UC3);
  CHECK(bgr.size() == provenance.size());
  std::array<std::array<int, 256>, 3> histograms{};
  int count = 0;
  for (int r = 0; r < bgr.rows; ++r) {
    const cv::Vec3b* colour = bgr.ptr<cv::Vec3b>(r);
    const uchar* from = provenance.ptr<uchar>(r);
    for (int c = 0; c < bgr.cols; ++c) {
      if (from[c] != kNoSurface) continue;
      for (int k = 0; k < 3; ++k) ++histograms[k][colour[c][k]];
      ++count;
    }
  }
  if (count == 0) return {};
  return {Median(histograms[0], count), Median(histograms[1], count),
          Median(histograms[2], count)};
}

std::optional<KnownBackground> FindKnownBackground(const Camera& target,
                                                   const std::vector<ReferenceView>& refs,
                                                   const cv::Mat& depth, const DepthRange& range) {
  CHECK_EQ(depth.type(), CV_32FC1);
  // The references' distances, derived here for those loaded without them.
  std::vector<cv::Mat> distances;
  std::vector<NoSurfaceReference> walk;
  std::array<std::vector<int>, 3> colours;
  for (const ReferenceView& ref : refs) {
    if (ref.provenance.empty() || ref.depth.empty()) continue;
    const bool derived = !ref.mesh_depth.empty();
    cv::Mat distance = derived ? ref.no_surface_distance : NoSurfaceDistance(ref.provenance);
    if (distance.empty()) continue;
    const cv::Vec3b colour = derived ? ref.background_bgr : NoSurfaceColour(ref.bgr, ref.provenance);
    for (int k = 0; k < 3; ++k) colours[k].push_back(colour[k]);
    distances.push_back(distance);
    const EpipolarGeometry geometry(target, ref.camera);
    walk.push_back({geometry.InfiniteHomography(),
                    ref.camera.intrinsics().K() * geometry.translation(), nullptr,
                    static_cast<double>(ref.camera.width()),
                    static_cast<double>(ref.camera.height())});
  }
  if (walk.empty()) return std::nullopt;
  for (size_t j = 0; j < walk.size(); ++j) walk[j].distance = &distances[j];
  KnownBackground background;
  background.mask = cv::Mat::zeros(depth.size(), CV_8UC1);
  const double w_far = 1.0 / range.far, w_near = 1.0 / range.near;
  int pixels = 0;
#pragma omp parallel reduction(+ : pixels)
  {
    std::vector<Eigen::Vector3d> at_infinity(walk.size());
#pragma omp for schedule(dynamic, 8)
    for (int r = 0; r < depth.rows; ++r) {
      const float* row = depth.ptr<float>(r);
      uchar* out = background.mask.ptr<uchar>(r);
      for (int c = 0; c < depth.cols; ++c) {
        if (row[c] > 0) continue;
        if (RayIsEmpty(walk, Eigen::Vector3d(c + 0.5, r + 0.5, 1), w_far, w_near, at_infinity)) {
          out[c] = 255;
          ++pixels;
        }
      }
    }
  }
  if (pixels == 0) return std::nullopt;
  background.pixels = pixels;
  for (int k = 0; k < 3; ++k) {
    std::vector<int>& v = colours[k];
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    background.bgr[k] = static_cast<uchar>(v[v.size() / 2]);
  }
  return background;
}

}  // namespace ibr
