#include "scene/camera.h"

namespace ibr {

Rigid3d Rigid3d::Inverse() const {
  Rigid3d inverse;
  inverse.rotation = rotation.conjugate();
  inverse.translation = -(inverse.rotation * translation);
  return inverse;
}

Rigid3d Rigid3d::operator*(const Rigid3d& other) const {
  Rigid3d result;
  result.rotation = (rotation * other.rotation).normalized();
  result.translation = rotation * other.translation + translation;
  return result;
}

Eigen::Matrix<double, 3, 4> Rigid3d::ToMatrix() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = rotation.toRotationMatrix();
  m.col(3) = translation;
  return m;
}

Eigen::Matrix3d Intrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

Camera Camera::Resized(int width, int height) const {
  const Intrinsics& k = intrinsics_;
  const double sx = static_cast<double>(width) / k.width;
  const double sy = static_cast<double>(height) / k.height;
  return Camera(Intrinsics{k.fx * sx, k.fy * sy, k.cx * sx, k.cy * sy, width, height},
                cam_from_world_);
}

Eigen::Vector3d Camera::Center() const {
  return -(cam_from_world_.rotation.conjugate() * cam_from_world_.translation);
}

Eigen::Matrix<double, 3, 4> Camera::ProjectionMatrix() const {
  return intrinsics_.K() * cam_from_world_.ToMatrix();
}

std::optional<Eigen::Vector2d> Camera::ImgFromCam(const Eigen::Vector3d& p) const {
  if (!(p.z() > 0)) return std::nullopt;
  return Eigen::Vector2d(intrinsics_.fx * p.x() / p.z() + intrinsics_.cx,
                         intrinsics_.fy * p.y() / p.z() + intrinsics_.cy);
}

std::optional<Eigen::Vector2d> Camera::ImgFromWorld(const Eigen::Vector3d& p) const {
  return ImgFromCam(cam_from_world_ * p);
}

Eigen::Vector3d Camera::CamFromImg(const Eigen::Vector2d& img) const {
  return Eigen::Vector3d((img.x() - intrinsics_.cx) / intrinsics_.fx,
                         (img.y() - intrinsics_.cy) / intrinsics_.fy, 1.0);
}

Eigen::Vector3d Camera::WorldFromImg(const Eigen::Vector2d& img, double depth) const {
  return cam_from_world_.rotation.conjugate() *
         (depth * CamFromImg(img) - cam_from_world_.translation);
}

Ray Camera::RayThrough(const Eigen::Vector2d& img) const {
  return Ray{Center(), (cam_from_world_.rotation.conjugate() * CamFromImg(img)).normalized()};
}

bool Camera::InImage(const Eigen::Vector2d& img) const {
  return img.x() >= 0 && img.y() >= 0 && img.x() <= intrinsics_.width &&
         img.y() <= intrinsics_.height;
}

}  // namespace ibr
