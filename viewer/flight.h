#ifndef IBR_VIEWER_FLIGHT_H_
#define IBR_VIEWER_FLIGHT_H_

#include <Eigen/Core>

#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

struct FlightOptions {
  double speed = 1;                       // at the start and after a reset, scene units per second
  double look_radians_per_pixel = 0.004;  // turn per pixel of mouse drag
  double wheel_factor = 1.25;             // speed multiplier per wheel notch
  double max_pitch_radians = 1.5;         // up or down from the start's level, about 86°
};

// What the user does between two frames.
struct FlightInput {
  // Held keys: w/s forward and back along the view, a/d left and right, q/e
  // down and up (along the start camera's down axis, the scene's vertical).
  bool forward = false, back = false, left = false, right = false, down = false, up = false;
  // Mouse movement with the button held, pixels: x right, y down. Right turns
  // right (yaw), down looks down (pitch).
  Eigen::Vector2d drag_pixels = Eigen::Vector2d::Zero();
  double wheel_notches = 0;  // positive (wheel up): faster
};

// Continuous flight of the virtual camera, as in SIBR's and 3DGS's viewers:
// held keys move at a speed in scene units per second, the mouse turns it. The
// orientation is the start camera's turned by yaw about its down axis, then
// pitch about the turned right axis, so that the horizon stays level. Pure:
// key state and elapsed time in, pose out; the window (flight_window.h) feeds it.
class Flight {
 public:
  Flight(const Rigid3d& start_cam_from_world, const FlightOptions& options);

  // Turns by the drag and scales the speed by the wheel, then moves for `dt_s`
  // seconds at the speed along the new orientation's axes (diagonal moves are
  // not faster). Pitch stays within ±max_pitch_radians.
  void Advance(const FlightInput& input, double dt_s);
  // Back to the start pose and speed.
  void Reset();

  Rigid3d pose() const;                    // cam_from_world
  double speed() const { return speed_; }  // scene units per second
  double yaw() const { return yaw_; }      // radians, positive: turned right
  double pitch() const { return pitch_; }  // radians, positive: looking up

 private:
  const Rigid3d start_;
  const FlightOptions options_;
  Eigen::Vector3d centre_;  // in the world
  double yaw_ = 0, pitch_ = 0;
  double speed_;
};

// Where the camera is now, the last rendered frame, made at another pose, is
// shown warped until the next one arrives (as a VR compositor reprojects a
// late frame): the homography from the frame's pixels to the view's, both with
// `intrinsics`, H = K (R + t n^T / d) K^-1 with (R, t) the view from the
// frame's camera and n^T X = d the plane at `depth` along the frame's axis.
// Exact for a turn in place and for the points on that plane; elsewhere,
// parallax the next rendered frame corrects.
Eigen::Matrix3d ReprojectionHomography(const Intrinsics& intrinsics,
                                       const Rigid3d& frame_cam_from_world,
                                       const Rigid3d& cam_from_world, double depth);

// The scene's camera spacing, the scale of its motion: the median distance from
// each reference's centre to the nearest other one; 1 for fewer than two
// references or coincident centres.
double CameraSpacing(const SceneManifest& manifest);

}  // namespace ibr

#endif  // IBR_VIEWER_FLIGHT_H_
