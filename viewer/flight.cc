#include "viewer/flight.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "common/stats.h"

namespace ibr {
namespace {

Eigen::Vector3d CentreOf(const Rigid3d& cam_from_world) {
  return -(cam_from_world.rotation.conjugate() * cam_from_world.translation);
}

}  // namespace

Flight::Flight(const Rigid3d& start_cam_from_world, const FlightOptions& options)
    : start_(start_cam_from_world), options_(options) {
  Reset();
}

void Flight::Reset() {
  centre_ = CentreOf(start_);
  yaw_ = 0;
  pitch_ = 0;
  speed_ = options_.speed;
}

Rigid3d Flight::pose() const {
  // world_from_cam = world_from_start * turn, turn = yaw about y (down), then
  // pitch about the turned x (right): +yaw takes +z towards +x (right), +pitch
  // takes it towards -y (up).
  const Eigen::Quaterniond turn = Eigen::AngleAxisd(yaw_, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(pitch_, Eigen::Vector3d::UnitX());
  Rigid3d cam_from_world;
  cam_from_world.rotation = (turn.conjugate() * start_.rotation).normalized();
  cam_from_world.translation = -(cam_from_world.rotation * centre_);
  return cam_from_world;
}

void Flight::Advance(const FlightInput& input, double dt_s) {
  yaw_ += options_.look_radians_per_pixel * input.drag_pixels.x();
  pitch_ = std::clamp(pitch_ - options_.look_radians_per_pixel * input.drag_pixels.y(),
                      -options_.max_pitch_radians, options_.max_pitch_radians);
  speed_ *= std::pow(options_.wheel_factor, input.wheel_notches);

  const Eigen::Matrix3d world_from_cam = pose().rotation.conjugate().toRotationMatrix();
  const Eigen::Vector3d vertical_down = start_.rotation.conjugate() * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d direction = (input.forward - input.back) * world_from_cam.col(2) +
                                    (input.right - input.left) * world_from_cam.col(0) +
                                    (input.down - input.up) * vertical_down;
  // No key (or opposite keys): the centre stays exactly where it was.
  if (direction.squaredNorm() == 0 || dt_s <= 0) return;
  centre_ += speed_ * dt_s * direction.normalized();
}

Eigen::Matrix3d ReprojectionHomography(const Intrinsics& intrinsics,
                                       const Rigid3d& frame_cam_from_world,
                                       const Rigid3d& cam_from_world, double depth) {
  const Rigid3d view_from_frame = cam_from_world * frame_cam_from_world.Inverse();
  const Eigen::Matrix3d k = intrinsics.K();
  return k *
         (view_from_frame.rotation.toRotationMatrix() +
          view_from_frame.translation * Eigen::RowVector3d(0, 0, 1) / depth) *
         k.inverse();
}

double CameraSpacing(const SceneManifest& manifest) {
  std::vector<Eigen::Vector3d> centres;
  for (const ReferenceImage& image : manifest.images) {
    centres.push_back(CentreOf(image.cam_from_world));
  }
  std::vector<double> nearest;
  for (size_t i = 0; i < centres.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < centres.size(); ++j) {
      if (j != i) best = std::min(best, (centres[i] - centres[j]).norm());
    }
    if (best > 0 && std::isfinite(best)) nearest.push_back(best);
  }
  return nearest.empty() ? 1 : Median(std::move(nearest));
}

}  // namespace ibr
