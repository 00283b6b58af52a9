#ifndef IBR_RENDER_INTERNAL_ROW_PROJECTION_H_
#define IBR_RENDER_INTERNAL_ROW_PROJECTION_H_

// The references as the blend sees them and the projection of a target row
// into them, internal to render/: the blend (render/blend.cc) and the
// exposure gains (render/exposure_gains.cc) both project rows.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <opencv2/core/mat.hpp>
#include <vector>

namespace ibr {

// A point is hidden from a reference when it is this much farther than what
// the reference's z-buffer holds there (3%: the z-buffer's own interpolation
// error on slanted surfaces stays under it).
constexpr double kOcclusionMargin = 1.03;

// One reference as the blend sees it. Everything is in the target's camera
// frame: a target pixel p at depth d is the point X = d K^-1 p, seen in the
// reference at h ~ d (H p) + e, with H the infinite homography and e = K_ref t
// the epipole (the target's centre seen by the reference). H p is linear along
// a row: a step right adds H's first column (the epipolar search's incremental
// form).
struct BlendReference {
  cv::Mat colour;               // CV_8UC3, the reference's image (sampled as it is)
  Eigen::Matrix3d homography;   // H, target pixel to reference pixel at infinite depth
  Eigen::Vector3d epipole;      // e = K_ref t, homogeneous
  Eigen::Vector3d centre;       // the reference's centre
  cv::Mat zbuffer;              // CV_32FC1, the nearest depth it sees (occlusion test only)
  cv::Mat own_depth;            // ReferenceView::depth: what it sees, when the scene ships it
  cv::Mat confidence;           // ReferenceView::confidence
  bool has_depth = false;       // own_depth is set
  bool has_confidence = false;  // confidence is set
  float inverse_gain = 1;       // its samples times this: its exposure against the others'
};

// The references' view of one target row, reference-major (reference j's
// sample of column c at j * cols + c): projecting a row into one reference is
// one loop without branches, which the compiler vectorises (4 floats at a
// time). Float, not double: a position of 640 px is held to 4e-5 px, the
// angle to 1e-6 of itself, far below what an 8-bit bilinear sample resolves.
// A thread's scratch.
struct RowSamples {
  RowSamples(size_t k, int cols)
      : cols(cols),
        x(k * cols),
        y(k * cols),
        z(k * cols),
        angle(k * cols),
        confidence(k * cols),
        inv_scale(cols),
        total(cols),
        sum(3 * static_cast<size_t>(cols)) {}
  size_t at(size_t j, int c) const { return j * static_cast<size_t>(cols) + c; }
  int cols;
  std::vector<float> x, y;        // where the reference sees the column's point
  std::vector<float> z;           // the point's depth in the reference
  std::vector<float> angle;       // between the reference's ray and the target's, radians;
                                  // < 0: the reference does not see the point
  std::vector<float> confidence;  // of the reference's own depth there (1 without one)
  // BlendRowByReference's: 1 / the angle the weights are relative to, and the
  // weights' and weighted colours' sums (a row of B, then of G, then of R).
  std::vector<float> inv_scale, total, sum;
};

// asin(x) for 0 <= x <= sqrt(1/2), to float precision (Cephes' asinf, its
// branch as a select so that a loop over it vectorises): above 1/2, from
// asin(x) = pi/2 - 2 asin(sqrt((1 - x) / 2)).
inline float AsinToHalfRightAngle(float x) {
  const bool big = x > 0.5f;
  const float z = big ? 0.5f * (1.0f - x) : x * x;
  const float root = std::sqrt(z);  // unconditional: no branch in the loop
  const float s = big ? root : x;
  float p = 4.2163199048e-2f;  // Horner's scheme in z = s^2
  p = p * z + 2.4181311049e-2f;
  p = p * z + 4.5470025998e-2f;
  p = p * z + 7.4953002686e-2f;
  p = p * z + 1.6666752422e-1f;
  p = p * z * s + s;
  constexpr float kHalfPi = 1.57079632679489662f;
  return big ? kHalfPi - 2.0f * p : p;
}

// Reference `j`'s samples of target row `r` at `row_depth`, columns
// [from, to): where it sees each column's point and at what angle to the
// target's ray; angle -1 where it does not (no depth, behind it, outside its
// image or past a right angle from the target's side). Always inlined, as is
// TestOcclusionInRow: called per row and reference from the blend and
// ExposureGains, and compiled into the blend's AVX2 build.
[[gnu::always_inline]] inline void ProjectRow(const BlendReference& ref, size_t j,
                                              const Eigen::Matrix3d& k_inv, const float* row_depth,
                                              int r, int from, int to, RowSamples& samples) {
  const Eigen::Vector3d first(0.5, r + 0.5, 1.0);
  const Eigen::Vector3d a = ref.homography * first, a_step = ref.homography.col(0);
  const Eigen::Vector3d ray = k_inv * first, ray_step = k_inv.col(0);
  const float ax = static_cast<float>(a.x()), ay = static_cast<float>(a.y()),
              az = static_cast<float>(a.z());
  const float sx = static_cast<float>(a_step.x()), sy = static_cast<float>(a_step.y()),
              sz = static_cast<float>(a_step.z());
  const float ex = static_cast<float>(ref.epipole.x()), ey = static_cast<float>(ref.epipole.y()),
              ez = static_cast<float>(ref.epipole.z());
  const float rx = static_cast<float>(ray.x()), ry = static_cast<float>(ray.y()),
              rz = static_cast<float>(ray.z());
  const float qx = static_cast<float>(ray_step.x()), qy = static_cast<float>(ray_step.y()),
              qz = static_cast<float>(ray_step.z());
  const float cx = static_cast<float>(ref.centre.x()), cy = static_cast<float>(ref.centre.y()),
              cz = static_cast<float>(ref.centre.z());
  // SampleU8's taps all inside: x - 0.5 in [0, cols - 1].
  const float x_hi = static_cast<float>(ref.colour.cols) - 0.5f,
              y_hi = static_cast<float>(ref.colour.rows) - 0.5f;
  const float sine_right = static_cast<float>(std::sqrt(0.5));  // sin(45 deg)
  const size_t base = samples.at(j, 0);
  float* __restrict xs = samples.x.data() + base;
  float* __restrict ys = samples.y.data() + base;
  float* __restrict zs = samples.z.data() + base;
  float* __restrict angles = samples.angle.data() + base;
#pragma omp simd
  for (int c = from; c < to; ++c) {
    const float d = row_depth[c], fc = static_cast<float>(c);
    const float hx = d * (ax + fc * sx) + ex, hy = d * (ay + fc * sy) + ey,
                hz = d * (az + fc * sz) + ez;
    const float x = hx / hz, y = hy / hz;
    // The point, in the target's frame; the half chord between the unit rays
    // from it to the reference's centre and to the target's is sin(angle / 2),
    // exact for small angles where 1 - cos would cancel.
    const float px = d * (rx + fc * qx), py = d * (ry + fc * qy), pz = d * (rz + fc * qz);
    const float ux = cx - px, uy = cy - py, uz = cz - pz;
    const float u_inv = 1.0f / std::sqrt(ux * ux + uy * uy + uz * uz);
    const float p_inv = 1.0f / std::sqrt(px * px + py * py + pz * pz);
    const float dx = ux * u_inv + px * p_inv, dy = uy * u_inv + py * p_inv,
                dz = uz * u_inv + pz * p_inv;
    const float sine = 0.5f * std::sqrt(dx * dx + dy * dy + dz * dz);
    const bool sees = (d > 0) & (d <= std::numeric_limits<float>::max()) & (hz > 0) & (x >= 0.5f) &
                      (y >= 0.5f) & (x <= x_hi) & (y <= y_hi) & (sine < sine_right);
    // Where it does not see the point, at its first pixel's centre: any
    // position read there is one of its pixels.
    xs[c] = sees ? x : 0.5f;
    ys[c] = sees ? y : 0.5f;
    zs[c] = hz;
    angles[c] = sees ? 2.0f * AsinToHalfRightAngle(sine) : -1.0f;
  }
}

// Reference `j`'s occlusion tests and confidences over columns [from, to) of
// the row ProjectRow gave: a point behind its z-buffer (with `occlusion`) or
// well behind what its confident own depth sees is hidden from it.
[[gnu::always_inline]] inline void TestOcclusionInRow(const BlendReference& ref, size_t j,
                                                      bool occlusion, int from, int to,
                                                      RowSamples& samples) {
  constexpr float kMargin = static_cast<float>(kOcclusionMargin);
  const size_t base = samples.at(j, 0);
  float* __restrict angle = samples.angle.data() + base;
  float* __restrict confidence = samples.confidence.data() + base;
  const float* __restrict xs = samples.x.data() + base;
  const float* __restrict ys = samples.y.data() + base;
  const float* __restrict zs = samples.z.data() + base;
  if (occlusion) {
    for (int c = from; c < to; ++c) {
      if (angle[c] >= 0 && zs[c] > kMargin * ref.zbuffer.at<float>(static_cast<int>(ys[c]),
                                                                   static_cast<int>(xs[c]))) {
        angle[c] = -1;  // something nearer is in the way
      }
    }
  }
  if (!ref.has_depth) {
    std::fill(confidence + from, confidence + to, 1.0f);
    return;
  }
  // The reference's own depth, where it is confident, says what it sees
  // there: a point well behind that is hidden from it. Branchless (a column
  // the reference does not see reads pixel 0 and keeps its angle; without a
  // confidence map, a second read of the depth map stands in for its read,
  // then trust is 1), so that the loop vectorises, its reads gathered (a
  // conditional read of the confidence map would keep it from vectorising).
  const float* __restrict own = ref.own_depth.ptr<float>(0);
  const int own_step = static_cast<int>(ref.own_depth.step1());
  const bool confident = ref.has_confidence;
  const float* __restrict trusted = confident ? ref.confidence.ptr<float>(0) : own;
  const int trusted_step = confident ? static_cast<int>(ref.confidence.step1()) : own_step;
#pragma omp simd
  for (int c = from; c < to; ++c) {
    const bool sees = angle[c] >= 0;
    const auto col = static_cast<int>(xs[c]), row = static_cast<int>(ys[c]);
    const float seen = own[row * own_step + col];
    const float read = trusted[row * trusted_step + col];
    const float trust = confident ? read : 1.0f;
    const bool hidden = sees & (trust > 0) & (seen > 0) & (zs[c] > kMargin * seen);
    angle[c] = hidden ? -1.0f : angle[c];
    confidence[c] = sees & !hidden ? trust : 1.0f;
  }
}

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_ROW_PROJECTION_H_
