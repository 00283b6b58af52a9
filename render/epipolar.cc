#include "render/epipolar.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ibr {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d InverseK(const Intrinsics& k) {
  Eigen::Matrix3d inv;
  inv << 1 / k.fx, 0, -k.cx / k.fx, 0, 1 / k.fy, -k.cy / k.fy, 0, 0, 1;
  return inv;
}

}  // namespace

EpipolarGeometry::EpipolarGeometry(const Camera& virtual_camera, const Camera& reference)
    : virtual_camera_(virtual_camera), reference_(reference) {
  const Rigid3d ref_from_virtual =
      reference.cam_from_world() * virtual_camera.cam_from_world().Inverse();
  rotation_ = ref_from_virtual.rotation.toRotationMatrix();
  translation_ = ref_from_virtual.translation;
  const double scale = std::max(virtual_camera.Center().norm(), reference.Center().norm());
  coincide_ = !(translation_.norm() > std::max(1e-12 * scale, 1e-300));
  const Eigen::Matrix3d k_ref = reference.intrinsics().K();
  k_ref_r_k_virt_inv_ = k_ref * rotation_ * InverseK(virtual_camera.intrinsics());
  k_ref_t_ = k_ref * translation_;
}

std::optional<Eigen::Matrix3d> EpipolarGeometry::Fundamental() const {
  if (coincide_) return std::nullopt;
  const Eigen::Matrix3d essential = Skew(translation_.normalized()) * rotation_;
  return InverseK(reference_.intrinsics()).transpose() * essential *
         InverseK(virtual_camera_.intrinsics());
}

Eigen::Matrix3d EpipolarGeometry::InfiniteHomography() const { return k_ref_r_k_virt_inv_; }

std::optional<Eigen::Vector2d> EpipolarGeometry::EpipoleInReference() const {
  if (coincide_) return std::nullopt;
  // The virtual centre in reference coordinates is t; its image K t.
  const Eigen::Vector3d e = k_ref_t_;
  const double w = translation_.normalized().z();
  if (std::abs(w) < 1e-12) return std::nullopt;  // at infinity
  return Eigen::Vector2d(e.x() / e.z(), e.y() / e.z());
}

bool EpipolarGeometry::EpipoleInsideReference() const {
  const auto e = EpipoleInReference();
  return e.has_value() && reference_.InImage(*e);
}

std::optional<EpipolarGeometry::Segment> EpipolarGeometry::SegmentOf(
    const Eigen::Vector2d& virtual_pixel, double near, double far) const {
  Segment segment;
  segment.a = k_ref_r_k_virt_inv_ * virtual_pixel.homogeneous();
  segment.b = k_ref_t_;
  segment.s_min = std::isinf(far) ? 0.0 : 1.0 / far;
  segment.s_max = 1.0 / near;
  // In front of the reference: a.z + s b.z > 0, an interval in s.
  const double az = segment.a.z(), bz = segment.b.z();
  constexpr double kMargin = 1e-12;
  if (bz > 0) {
    segment.s_min = std::max(segment.s_min, (kMargin - az) / bz);
  } else if (bz < 0) {
    segment.s_max = std::min(segment.s_max, (kMargin - az) / bz);
  } else if (az <= kMargin) {
    return std::nullopt;
  }
  if (!(segment.s_min <= segment.s_max)) return std::nullopt;
  return segment;
}

std::optional<Eigen::Vector2d> EpipolarGeometry::Transfer(const Eigen::Vector2d& virtual_pixel,
                                                          double depth) const {
  const Eigen::Vector3d h = depth * (k_ref_r_k_virt_inv_ * virtual_pixel.homogeneous()) + k_ref_t_;
  if (!(h.z() > 0)) return std::nullopt;
  return Eigen::Vector2d(h.x() / h.z(), h.y() / h.z());
}

}  // namespace ibr
