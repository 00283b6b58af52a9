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
  int width = 1280;  // of the window at the start, screen pixels (at most 90% of the screen)
  // The scene camera's, which the frames have scaled to their width; the
  // window has its aspect.
  Intrinsics camera{400, 400, 320, 240, 640, 480};
  // Where the frame shown is reprojected to the camera's pose now, until the
  // next one is rendered: the plane at this depth, scene units (the scene's mid depth).
  double focus_depth = 1;
  // Rendered width / the window's width at the start; the overlay's slider and
  // -/= change it. The image is scaled to the window.
  double render_scale = 0.25;
  bool vsync = true;            // swaps wait for the display's refresh
  double max_fps = 60;          // display frames per second at most (a display without vsync,
                                // such as Xvfb, would otherwise spin); 0: vsync's pace alone
  std::string method = "auto";  // asked for, shown beside what ran
  std::filesystem::path out;    // where snapshots and recorded paths go
  // `out` as the user named it, for messages, where `out` is its staging
  // directory until the session ends; empty: `out`.
  std::filesystem::path shown_out;
};

// The viewer's interactive window (GLFW, OpenGL, Dear ImGui): shows the newest
// rendered frame as a texture scaled to the window with an overlay on a
// background (the display's frame rate, the renderer's rate and time, the age
// of the frame shown, method, texture set, requests in flight, bytes fetched;
// the frame reprojected to where the camera is now, ReprojectionHomography)
// and flies the camera (Flight) with held keys and the mouse: w/a/s/d move,
// q/e down and up, drag to look, wheel for speed; r resets, p starts and stops
// recording the path (OUT/path-NN.txt, the format ReadCameraPath reads), F12
// writes OUT/snapshot-NN.png, -/= the resolution, Esc or closing the window
// ends. Rendering runs on another thread (RunViewer's, fed through a
// FrameExchange), so the window moves the camera and redraws at the display's
// pace whatever a frame costs to render; a camera at rest is rendered once
// more at the window's resolution, and then neither renders nor redraws
// until input comes. Used from the thread that opened it.
class FlightWindow {
 public:
  // Opens the window; FAILED_PRECONDITION when there is no display or OpenGL.
  static absl::StatusOr<std::unique_ptr<FlightWindow>> Open(const FlightWindowOptions& options,
                                                            const Rigid3d& start,
                                                            const FlightOptions& flight);
  ~FlightWindow();
  FlightWindow(const FlightWindow&) = delete;
  FlightWindow& operator=(const FlightWindow&) = delete;

  // Flies until the user ends it or the render thread closes `exchange`
  // (its session ended). Every display frame handles the input, moves the
  // camera by the time since the previous display frame (it stands still
  // until the first rendered frame arrives), posts the view, and shows the
  // newest rendered frame with the overlay, paced by vsync and max_fps.
  // Closes `exchange` on the way out; writes the path being recorded, if any.
  absl::Status Fly(FrameExchange& exchange);

  const std::vector<Rigid3d>& flown() const { return flown_; }  // the pose of every display frame
  // The display's part of the session's summary (ViewerSummary::display_*).
  void AddDisplayTo(ViewerSummary& summary) const;

 private:
  using Clock = std::chrono::steady_clock;

  FlightWindow(const FlightWindowOptions& options, GLFWwindow* window, const Rigid3d& start,
               const FlightOptions& flight);
  static void OnKey(GLFWwindow* window, int key, int scancode, int action, int mods);
  static void OnMouseButton(GLFWwindow* window, int button, int action, int mods);
  static void OnCursor(GLFWwindow* window, double x, double y);
  static void OnScroll(GLFWwindow* window, double dx, double dy);
  // Applies the input gathered since the last call and moves the camera by `dt_s`.
  void Move(double dt_s);
  // The view to render for the camera's pose now, at the resolution scale.
  // The view at the flight's pose, rendered at `scale` x the window's width.
  ViewRequest Request(double scale) const;
  // What to render next: the view at render_scale_ while the camera moves (and
  // until a frame of it has its ideal texture set), then, once it has rested
  // kRefineAfter, at the window's own resolution; nothing once that is shown.
  std::optional<ViewRequest> NextRequest(Clock::time_point now) const;
  // Whether a flight key or the mouse button is held.
  bool InputHeld() const;
  // A file in options_.out as messages name it (options_.shown_out).
  std::filesystem::path Shown(const std::filesystem::path& path) const;
  // A newly rendered frame: uploaded once to the texture, shown from then on.
  void Receive(FrameExchange::Published published, Clock::time_point now);
  absl::Status ToggleRecording();
  absl::Status WriteSnapshot();
  // Logs the message (INFO, or WARNING when something failed) and shows it in
  // the overlay for a few seconds.
  void Tell(const std::string& message, bool failed = false);
  void DrawImage();
  void DrawOverlay(Clock::time_point now);

  const FlightWindowOptions options_;
  GLFWwindow* const window_;
  unsigned int texture_ = 0;
  Flight flight_;
  double render_scale_;
  // Input gathered by the callbacks until the next Move.
  bool dragging_ = false;
  double cursor_x_ = 0, cursor_y_ = 0;
  Eigen::Vector2d drag_ = Eigen::Vector2d::Zero();
  double wheel_ = 0;
  bool reset_ = false, toggle_recording_ = false, snapshot_ = false;
  // The frame shown (none before the first arrives) and when its view was posted.
  std::optional<FrameExchange::Published> shown_;
  // The view posted last, and whether its frame has come back.
  std::optional<ViewRequest> posted_;
  bool answered_ = false;
  // Since when the camera has not moved; none before the first display frame.
  std::optional<Clock::time_point> still_since_;
  static constexpr Clock::duration kRefineAfter = std::chrono::milliseconds(200);
  // Rates over the last half second: display frames shown, and frames rendered.
  Clock::time_point rates_since_;
  int rates_display_frames_ = 0;
  int rates_first_index_ = 0;  // the index of the first frame rendered since rates_since_
  double display_fps_ = 0, render_fps_ = 0;
  // Per display frame after the first rendered one: the interval since the
  // previous display frame and the age of the frame shown, ms.
  std::vector<double> display_interval_ms_, display_age_ms_;
  std::vector<Rigid3d> flown_;
  bool recording_ = false;
  std::vector<Rigid3d> recorded_;
  int recordings_ = 0, snapshots_ = 0;
  std::string told_;  // the last message, shown until told_until_
  Clock::time_point told_until_;
};

}  // namespace ibr

#endif  // IBR_VIEWER_FLIGHT_WINDOW_H_
