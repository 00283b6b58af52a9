#ifndef IBR_RENDER_INTERNAL_PATCH_MATCH_COST_H_
#define IBR_RENDER_INTERNAL_PATCH_MATCH_COST_H_

// The matching cost of the PatchMatch estimator (render/patch_match.h),
// internal to render/: a slanted plane of the reference, its homography into
// a neighbour, the bilaterally weighted NCC of the reference's sparse window
// against the neighbour sampled through it, and the forward-backward
// reprojection error of a depth through a neighbour's map.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core/mat.hpp>

#include "scene/camera.h"

namespace ibr::patch_match {

// The worst cost: a neighbour that does not see the plane, or a window with
// no texture on either side.
constexpr float kWorstCost = 2.0f;
// Window samples per axis, at most.
constexpr int kMaxSide = 16;

// A plane hypothesis of one pixel in the reference's camera frame: its unit
// normal (facing the camera: n . ray < 0) and the depth along the optical
// axis at which the pixel's ray meets it.
struct Plane {
  Eigen::Vector3f normal{0, 0, -1};
  float depth = 0;
};

// The ray of pixel centre (x, y) at depth 1: K^-1 (x, y, 1).
inline Eigen::Vector3f RayAt(const Eigen::Matrix3f& k_inv, float x, float y) {
  return k_inv * Eigen::Vector3f(x, y, 1);
}

// The depth at which the ray `ray` (at depth 1) meets `plane`, itself the
// plane of the pixel whose ray is `from`; 0 where the ray meets it behind the
// camera, grazing, or from behind.
inline float DepthOn(const Plane& plane, const Eigen::Vector3f& from, const Eigen::Vector3f& ray) {
  const float offset = plane.normal.dot(from) * plane.depth;  // n . X, X on the plane
  const float facing = plane.normal.dot(ray);
  if (!(facing < -1e-3f * ray.norm())) return 0;
  const float depth = offset / facing;
  return depth > 0 ? depth : 0;
}

// One neighbour as the cost sees it: the parts of the homography
// H = K_n (R + t n^T / (n . X)) K_r^-1 that do not depend on the plane
// (a = K_n R K_r^-1, b = K_n t), its grey image, and, for the geometric term,
// its depth map (empty: none) and the relative pose.
struct Neighbour {
  Eigen::Matrix3f a;
  Eigen::Vector3f b;
  cv::Mat grey;              // CV_32FC1
  cv::Mat depth;             // CV_32FC1 of the neighbour's size, or empty
  Eigen::Matrix3f rotation;  // neighbour_from_reference
  Eigen::Vector3f translation;
  Eigen::Matrix3f k, k_inv;  // the neighbour's intrinsics
};

// The homography of `plane` at the pixel whose ray is `ray` into `n`.
inline Eigen::Matrix3f HomographyOf(const Neighbour& n, const Eigen::Matrix3f& k_r_inv,
                                    const Plane& plane, const Eigen::Vector3f& ray) {
  const float offset = plane.normal.dot(ray) * plane.depth;
  const Eigen::RowVector3f c = (plane.normal.transpose() * k_r_inv) / offset;
  return n.a + n.b * c;
}

// The reference's window at one pixel: the sample offsets' bilateral weights
// (spatial and by grey difference from the centre) and the weighted, centred
// grey levels, which do not depend on the hypothesis.
struct Window {
  int side = 0;               // samples per axis
  float first = 0, step = 0;  // offset of the first sample and between samples, pixels
  float x = 0, y = 0;         // the pixel's centre
  float weight_sum = 0;
  float variance = 0;  // weighted variance of the reference's samples
  float grey_std = 0;  // their unweighted standard deviation
  std::array<float, kMaxSide * kMaxSide> weight{}, centred{};  // weight; weight x (r - mean)
};

// The window of pixel (col, row) of `grey`, sampled at integer offsets
// -radius, -radius + step, ..., radius (clamped to the image), with spatial
// weights `spatial` (side x side) and grey sigma `sigma_grey`.
inline void MakeWindow(const cv::Mat& grey, int col, int row, int radius, int step,
                       const float* spatial, float sigma_grey, Window& w) {
  w.side = 2 * radius / step + 1;
  w.first = static_cast<float>(-radius);
  w.step = static_cast<float>(step);
  w.x = col + 0.5f;
  w.y = row + 0.5f;
  const float centre = grey.ptr<float>(row)[col];
  const float inverse_two_sigma2 = 1.0f / (2 * sigma_grey * sigma_grey);
  float sum = 0, mean = 0, plain = 0, plain_square = 0;
  int i = 0;
  for (int dy = -radius; dy <= radius; dy += step) {
    const float* r = grey.ptr<float>(std::clamp(row + dy, 0, grey.rows - 1));
    for (int dx = -radius; dx <= radius; dx += step, ++i) {
      const float g = r[std::clamp(col + dx, 0, grey.cols - 1)];
      const float d = g - centre;
      const float wt = spatial[i] * std::exp(-d * d * inverse_two_sigma2);
      w.weight[i] = wt;
      w.centred[i] = g;
      sum += wt;
      mean += wt * g;
      plain += g;
      plain_square += g * g;
    }
  }
  mean /= sum;
  float variance = 0;
  for (int k = 0; k < i; ++k) {
    const float d = w.centred[k] - mean;
    variance += w.weight[k] * d * d;
    w.centred[k] = w.weight[k] * d;
  }
  w.weight_sum = sum;
  w.variance = variance / sum;
  const float plain_mean = plain / i;
  w.grey_std = std::sqrt(std::max(plain_square / i - plain_mean * plain_mean, 0.0f));
}

// 1 - the weighted NCC of the window against `grey` through the homography
// `h`, in [0, 2]; kWorstCost where the window's centre lands outside the
// image or behind the camera, or either side is flat. Each window row's
// homogeneous point is stepped along it (linear in the column); samples are
// bilinear, their coordinates clamped to the image.
inline float PhotometricCost(const Window& w, const Eigen::Matrix3f& h, const cv::Mat& grey) {
  if (!(w.variance > 1e-4f)) return kWorstCost;
  {
    const Eigen::Vector3f centre = h * Eigen::Vector3f(w.x, w.y, 1);
    if (!(centre.z() > 0)) return kWorstCost;
    const float cu = centre.x() / centre.z(), cv = centre.y() / centre.z();
    if (!(cu >= 0 && cv >= 0 && cu <= grey.cols && cv <= grey.rows)) return kWorstCost;
  }
  const float* data = grey.ptr<float>(0);
  const size_t stride = grey.step1();
  const float max_x = static_cast<float>(grey.cols) - 1.001f;
  const float max_y = static_cast<float>(grey.rows) - 1.001f;
  const float sx = w.step * h(0, 0), sy = w.step * h(1, 0), sz = w.step * h(2, 0);
  const float x0 = w.x + w.first;
  float s = 0, ss = 0, rs = 0;
  int i = 0;
  for (int row = 0; row < w.side; ++row) {
    const float y0 = w.y + w.first + static_cast<float>(row) * w.step;
    float px = h(0, 0) * x0 + h(0, 1) * y0 + h(0, 2);
    float py = h(1, 0) * x0 + h(1, 1) * y0 + h(1, 2);
    float pz = h(2, 0) * x0 + h(2, 1) * y0 + h(2, 2);
    for (int col = 0; col < w.side; ++col, ++i) {
      const float inverse = 1.0f / std::max(pz, 1e-6f);
      const float x = std::min(std::max(px * inverse - 0.5f, 0.0f), max_x);
      const float y = std::min(std::max(py * inverse - 0.5f, 0.0f), max_y);
      const int xi = static_cast<int>(x), yi = static_cast<int>(y);
      const float fx = x - static_cast<float>(xi), fy = y - static_cast<float>(yi);
      const float* r0 = data + static_cast<size_t>(yi) * stride + xi;
      const float* r1 = r0 + stride;
      const float top = r0[0] + fx * (r0[1] - r0[0]);
      const float bottom = r1[0] + fx * (r1[1] - r1[0]);
      const float g = top + fy * (bottom - top);
      const float wg = w.weight[i] * g;
      s += wg;
      ss += wg * g;
      rs += w.centred[i] * g;
      px += sx;
      py += sy;
      pz += sz;
    }
  }
  const float mean = s / w.weight_sum;
  const float variance = ss / w.weight_sum - mean * mean;
  if (!(variance > 1e-4f)) return kWorstCost;
  const float ncc = rs / w.weight_sum / std::sqrt(w.variance * variance);
  return std::clamp(1.0f - ncc, 0.0f, kWorstCost);
}

// The forward-backward reprojection error, pixels, of the reference's point
// at `depth` on the ray `ray` of the pixel centred at (x, y), through `n`'s
// depth map: the point projected into the neighbour, lifted at the map's
// depth there, and projected back. `worst` where the neighbour does not see
// it or has no depth there.
inline float ReprojectionError(const Neighbour& n, const Eigen::Matrix3f& k_r, float x, float y,
                               const Eigen::Vector3f& ray, float depth, float worst) {
  const Eigen::Vector3f in_n = n.rotation * (depth * ray) + n.translation;
  if (!(in_n.z() > 0)) return worst;
  const Eigen::Vector3f q = n.k * in_n;
  const float u = q.x() / q.z(), v = q.y() / q.z();
  if (!(u >= 0 && v >= 0 && u < n.depth.cols && v < n.depth.rows)) return worst;
  const float d = n.depth.ptr<float>(static_cast<int>(v))[static_cast<int>(u)];
  if (!(d > 0)) return worst;
  const Eigen::Vector3f back_n = d * (n.k_inv * Eigen::Vector3f(u, v, 1));
  const Eigen::Vector3f back = n.rotation.transpose() * (back_n - n.translation);
  if (!(back.z() > 0)) return worst;
  const Eigen::Vector3f p = k_r * back;
  const float du = p.x() / p.z() - x, dv = p.y() / p.z() - y;
  return std::min(std::sqrt(du * du + dv * dv), worst);
}

}  // namespace ibr::patch_match

#endif  // IBR_RENDER_INTERNAL_PATCH_MATCH_COST_H_
