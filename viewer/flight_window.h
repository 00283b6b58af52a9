#ifndef IBR_VIEWER_FLIGHT_WINDOW_H_
#define IBR_VIEWER_FLIGHT_WINDOW_H_

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "viewer/flight.h"
#include "viewer/viewer.h"

struct GLFWwindow;

namespace ibr {

struct FlightWindowOptions {
  std::string title = "ibr view";
  int width = 1280;      // of the window at the start, screen pixels (at most 90% of the screen)
  double aspect = 0.75;  // its height / width: the scene camera's
  // Rendered width / the window's width at the start; the overlay's slider and
  // -/= change it. The image is scaled to the window.
  double render_scale = 0.25;
  bool vsync = true;            // swaps wait for the display's refresh
  std::string method = "auto";  // asked for, shown beside what ran
  std::filesystem::path out;    // where snapshots and recorded paths go
};

// The viewer's interactive window (GLFW, OpenGL, Dear ImGui): shows each frame
// as a texture scaled to the window with an overlay on a background (the frame
// rate the user sees, render time, method, texture set, requests in flight,
// bytes fetched) and flies the camera (Flight) with held keys and the mouse:
// w/a/s/d move, q/e down and up, drag to look, wheel for speed; r resets, p
// starts and stops recording the path (OUT/path-NN.txt, the format
// ReadCameraPath reads), F12 writes OUT/snapshot-NN.png, -/= the resolution,
// Esc or closing the window ends. Used from one thread, the render thread:
// RunViewer's next_pose calls Next and its on_frame calls Show.
class FlightWindow {
 public:
  // Opens the window; FAILED_PRECONDITION when there is no display or OpenGL.
  static absl::StatusOr<std::unique_ptr<FlightWindow>> Open(const FlightWindowOptions& options,
                                                            const Rigid3d& start,
                                                            const FlightOptions& flight);
  ~FlightWindow();
  FlightWindow(const FlightWindow&) = delete;
  FlightWindow& operator=(const FlightWindow&) = delete;

  // Handles the input since the last call and moves the camera by the time
  // since then (a frame's time); the view to render next, or nullopt when the
  // user ended the flight.
  std::optional<ViewRequest> Next();
  // Shows the frame with the overlay; writes a snapshot if one was asked for.
  absl::Status Show(const ViewerFrame& frame);
  // Writes the path being recorded, if any.
  absl::Status Finish();

  const std::vector<Rigid3d>& flown() const { return flown_; }  // every pose Next returned

 private:
  FlightWindow(const FlightWindowOptions& options, GLFWwindow* window, const Rigid3d& start,
               const FlightOptions& flight);
  static void OnKey(GLFWwindow* window, int key, int scancode, int action, int mods);
  static void OnMouseButton(GLFWwindow* window, int button, int action, int mods);
  static void OnCursor(GLFWwindow* window, double x, double y);
  static void OnScroll(GLFWwindow* window, double dx, double dy);
  absl::Status ToggleRecording();
  // Logs the message (INFO) and shows it in the overlay for a few seconds.
  void Tell(const std::string& message);
  void DrawImage(const cv::Mat& bgr);
  void DrawOverlay(const ViewerFrame& frame);

  using Clock = std::chrono::steady_clock;
  const FlightWindowOptions options_;
  GLFWwindow* const window_;
  unsigned int texture_ = 0;
  Flight flight_;
  double render_scale_;
  // Input gathered by the callbacks until the next Next.
  bool dragging_ = false;
  double cursor_x_ = 0, cursor_y_ = 0;
  Eigen::Vector2d drag_ = Eigen::Vector2d::Zero();
  double wheel_ = 0;
  bool reset_ = false, toggle_recording_ = false, snapshot_ = false;
  std::optional<Clock::time_point> last_shown_;  // none before the first frame
  std::optional<Clock::time_point> last_moved_;  // the last Next's; none before the first frame
  // The frame rate the user sees: frames shown over the last half second.
  Clock::time_point fps_since_;
  int fps_frames_ = 0;
  double shown_fps_ = 0;
  std::vector<Rigid3d> flown_;
  bool recording_ = false;
  std::vector<Rigid3d> recorded_;
  int recordings_ = 0, snapshots_ = 0;
  std::string told_;  // the last message, shown until told_until_
  Clock::time_point told_until_;
};

}  // namespace ibr

#endif  // IBR_VIEWER_FLIGHT_WINDOW_H_
