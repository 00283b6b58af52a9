#ifndef IBR_VIEWER_FLIGHT_H_
#define IBR_VIEWER_FLIGHT_H_

#include <string>

#include <opencv2/core/mat.hpp>

#include "scene/camera.h"
#include "viewer/viewer.h"

namespace ibr {

// Keyboard flight of the virtual camera: w/s forward and back and a/d left and
// right (the four directions of the thesis's Fig. 4.3) by the step, q/e turn by
// kTurnRadians about the camera's down axis, +/- make the step 1.5 times longer
// or shorter; Esc ends. Moves keep the orientation and turns the centre.
class Flight {
 public:
  static constexpr int kEscape = 27;
  static constexpr double kTurnRadians = 0.05;

  explicit Flight(const Rigid3d& cam_from_world) : pose_(cam_from_world) {}

  // Applies a key (its character, or kEscape; other keys do nothing); false
  // for Esc, which ends the flight.
  bool Key(int key);

  const Rigid3d& pose() const { return pose_; }  // cam_from_world
  double step() const { return step_; }          // scene units per move

 private:
  Rigid3d pose_;
  double step_ = 0.05;
};

// `frame` with its overlay in the top-left corner: render time and method, the
// texture set and whether it is the ideal one, requests in flight, the keys.
cv::Mat WithOverlay(const ViewerFrame& frame);

// The live window of a viewer (OpenCV highgui; needs a display): shows each
// frame with its overlay and flies the camera with the keyboard (Flight).
// Used from the render thread: both RunViewer's next_pose and on_frame run there.
class FlightWindow {
 public:
  // The flight starts at `cam_from_world`; the window opens at the first Show.
  explicit FlightWindow(const Rigid3d& cam_from_world) : flight_(cam_from_world) {}

  // Handles the key pressed since the last call, if any; false when the
  // flight ends: Esc, or the window closed (by its window manager).
  bool Poll();

  const Rigid3d& pose() const { return flight_.pose(); }

  // Shows the frame with its overlay.
  void Show(const ViewerFrame& frame);

 private:
  static constexpr const char* kTitle = "ibr view";
  Flight flight_;
};

}  // namespace ibr

#endif  // IBR_VIEWER_FLIGHT_H_
