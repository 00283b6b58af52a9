#ifndef IBR_RENDER_EPIPOLAR_H_
#define IBR_RENDER_EPIPOLAR_H_

#include <optional>

#include <Eigen/Core>

#include "scene/camera.h"

namespace ibr {

// Epipolar geometry between a virtual camera, whose pixels are rendered, and
// one reference camera (thesis §5.2.3).
//
// F is computed from the relative pose, F = K_ref^-T [t]x R K_virt^-1 with
// (R, t) = ref_from_virtual and t scaled to unit length, rather than as
// F = [P'C]x P' P+ from the projection matrices: the relative-pose form is rank
// 2 by construction (no pseudo-inverse of a 3x4 matrix, whose conditioning
// degrades with the focal length), and it is exactly zero, not a rounding-noise
// matrix, when the centres coincide. The unit t makes F's scale independent of
// the baseline (1e-9 and 1e3 give the same F for the same direction).
//
// The epipolar segment of a virtual pixel is linear in homogeneous reference
// coordinates in both depth and inverse depth: the point at depth d along the
// virtual ray through pixel p is seen in the reference at
//   h(d) ~ d * a + b  =  a + (1/d) * b,   a = K_ref R K_virt^-1 p,  b = K_ref t,
// so stepping along the segment is one multiply-add per coordinate (adds only,
// with the step vector precomputed) and one division for the pixel, instead of
// a 3x4 reprojection per hypothesis.
class EpipolarGeometry {
 public:
  EpipolarGeometry(const Camera& virtual_camera, const Camera& reference);

  // ref_from_virtual.
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  double baseline() const { return translation_.norm(); }

  // The centres coincide (baseline under 1e-12 of the larger centre's distance
  // from the world origin, or under 1e-300): a pure rotation, where every
  // depth maps through the infinite homography and F does not exist.
  bool centres_coincide() const { return coincide_; }
  // x_ref^T F x_virt = 0 for corresponding homogeneous pixels; nullopt when the
  // centres coincide.
  std::optional<Eigen::Matrix3d> Fundamental() const;
  // K_ref R K_virt^-1: where points at infinity (or any point, when the centres
  // coincide) land.
  Eigen::Matrix3d InfiniteHomography() const;
  // The reference image of the virtual centre; nullopt when it is at infinity
  // (the baseline parallel to the reference's image plane) or the centres coincide.
  std::optional<Eigen::Vector2d> EpipoleInReference() const;
  // Whether that epipole lies inside the reference image.
  bool EpipoleInsideReference() const;

  // The segment of the virtual pixel's epipolar line seen between depths
  // `near` and `far` (virtual camera's optical axis, 0 < near < far <= inf),
  // parametrized by inverse depth s = 1/d in [1/far, 1/near], clipped to the
  // part in front of the reference. nullopt when no part of it is in front.
  struct Segment {
    Eigen::Vector3d a;  // homogeneous point at s = 0 (infinite depth)
    Eigen::Vector3d b;  // its derivative in s
    double s_min = 0;   // 1/far, or larger after clipping
    double s_max = 0;   // 1/near, or smaller after clipping
    // The homogeneous reference point at inverse depth s.
    Eigen::Vector3d At(double s) const { return a + s * b; }
  };
  std::optional<Segment> SegmentOf(const Eigen::Vector2d& virtual_pixel, double near,
                                   double far) const;

  // The reference pixel of the point at depth `depth` along the virtual pixel's
  // ray; nullopt when that point is not in front of the reference.
  std::optional<Eigen::Vector2d> Transfer(const Eigen::Vector2d& virtual_pixel, double depth) const;

 private:
  Camera virtual_camera_;
  Camera reference_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
  Eigen::Matrix3d k_ref_r_k_virt_inv_;  // the infinite homography
  Eigen::Vector3d k_ref_t_;             // b for every pixel
  bool coincide_ = false;
};

}  // namespace ibr

#endif  // IBR_RENDER_EPIPOLAR_H_
