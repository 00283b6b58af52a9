#ifndef IBR_SCENE_CAMERA_H_
#define IBR_SCENE_CAMERA_H_

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ibr {

// A rigid transform named by its frames: `b_from_a * x_a = x_b`.
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3d Inverse() const;
  // (this * other) * x == this * (other * x).
  Rigid3d operator*(const Rigid3d& other) const;
  Eigen::Matrix<double, 3, 4> ToMatrix() const;
};

// Pinhole intrinsics in pixels. The centre of pixel (col, row) is at the
// continuous coordinate (col + 0.5, row + 0.5), as in COLMAP (DESIGN.md).
struct Intrinsics {
  double fx = 0;   // focal length along x, pixels
  double fy = 0;   // focal length along y, pixels
  double cx = 0;   // principal point x, pixels (continuous convention)
  double cy = 0;   // principal point y, pixels (continuous convention)
  int width = 0;   // pixels
  int height = 0;  // pixels

  Eigen::Matrix3d K() const;
  bool operator==(const Intrinsics&) const = default;
};

// A ray in world coordinates; `direction` has unit length.
struct Ray {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
};

// A calibrated pinhole camera: intrinsics plus cam_from_world. The camera looks
// down +z of its frame; image x points right, y down.
class Camera {
 public:
  Camera() = default;
  Camera(const Intrinsics& intrinsics, const Rigid3d& cam_from_world)
      : intrinsics_(intrinsics), cam_from_world_(cam_from_world) {}

  const Intrinsics& intrinsics() const { return intrinsics_; }
  const Rigid3d& cam_from_world() const { return cam_from_world_; }
  int width() const { return intrinsics_.width; }
  int height() const { return intrinsics_.height; }

  // The same camera for the image resampled to `width` x `height` (> 0):
  // continuous image coordinates scale by the size ratio along each axis, and
  // so do the intrinsics.
  Camera Resized(int width, int height) const;

  // Camera centre in world coordinates: -R^T t.
  Eigen::Vector3d Center() const;
  // The 3x4 projection matrix P = K [R | t].
  Eigen::Matrix<double, 3, 4> ProjectionMatrix() const;

  // Projects a point in camera coordinates. nullopt when it is not in front of
  // the camera (z <= 0), where the pinhole model has no image.
  std::optional<Eigen::Vector2d> ImgFromCam(const Eigen::Vector3d& point_in_cam) const;
  // Projects a world point; nullopt when it is behind the camera.
  std::optional<Eigen::Vector2d> ImgFromWorld(const Eigen::Vector3d& point_in_world) const;
  // The camera-frame point at depth z = 1 that projects to pixel `img`.
  Eigen::Vector3d CamFromImg(const Eigen::Vector2d& img) const;
  // The world point seen at pixel `img` at depth `depth` (along the optical
  // axis, not along the ray). Unprojection is always defined.
  Eigen::Vector3d WorldFromImg(const Eigen::Vector2d& img, double depth) const;
  // The viewing ray through pixel `img`, from the centre, unit direction.
  Ray RayThrough(const Eigen::Vector2d& img) const;
  // Whether a continuous image coordinate lies inside the image rectangle.
  bool InImage(const Eigen::Vector2d& img) const;

 private:
  Intrinsics intrinsics_;
  Rigid3d cam_from_world_;
};

}  // namespace ibr

#endif  // IBR_SCENE_CAMERA_H_
