#include "viewer/flight_window.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <thread>
#include <utility>

#define GL_SILENCE_DEPRECATION
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl2.h>
#include <glog/logging.h>
#include <imgui.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/stats.h"
#include "common/status.h"
#include "scene/io/camera_path.h"
#include "scene/io/image_io.h"

namespace ibr {
namespace {

constexpr double kMinRenderScale = 0.05, kMaxRenderScale = 1.0;
constexpr double kRenderScaleStep = 1.25;  // per - or = press

// GLFW reports errors through a callback; the last one explains a failed call.
std::string& LastGlfwError() {
  static std::string error;
  return error;
}

void OnGlfwError(int code, const char* description) {
  LastGlfwError() = absl::StrFormat("GLFW error %d: %s", code, description);
}

FlightWindow* Owner(GLFWwindow* window) {
  return static_cast<FlightWindow*>(glfwGetWindowUserPointer(window));
}

std::string Megabytes(uint64_t bytes) { return absl::StrFormat("%.2f MB", bytes / 1e6); }

double Ms(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

}  // namespace

absl::StatusOr<std::unique_ptr<FlightWindow>> FlightWindow::Open(const FlightWindowOptions& options,
                                                                 const Rigid3d& start,
                                                                 const FlightOptions& flight) {
  glfwSetErrorCallback(OnGlfwError);
  if (!glfwInit()) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot open a window (is DISPLAY an X server?): ", LastGlfwError()));
  }
  // The largest window of the asked-for width and aspect within 90% of the screen.
  const double aspect = static_cast<double>(options.camera.height) / options.camera.width;
  int width = options.width;
  if (const GLFWvidmode* mode = glfwGetVideoMode(glfwGetPrimaryMonitor()); mode != nullptr) {
    width = std::min({width, static_cast<int>(0.9 * mode->width),
                      static_cast<int>(0.9 * mode->height / aspect)});
  }
  const int height = std::max(1, static_cast<int>(std::lround(width * aspect)));
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 2);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 1);
  GLFWwindow* window = glfwCreateWindow(width, height, options.title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    const std::string error = LastGlfwError();
    glfwTerminate();
    return absl::FailedPreconditionError(absl::StrCat("cannot open an OpenGL 2.1 window: ", error));
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(options.vsync ? 1 : 0);
  return std::unique_ptr<FlightWindow>(new FlightWindow(options, window, start, flight));
}

FlightWindow::FlightWindow(const FlightWindowOptions& options, GLFWwindow* window,
                           const Rigid3d& start, const FlightOptions& flight)
    : options_(options),
      window_(window),
      flight_(start, flight),
      render_scale_(std::clamp(options.render_scale, kMinRenderScale, kMaxRenderScale)) {
  glfwSetWindowUserPointer(window_, this);
  // Ours first: ImGui's callbacks call the ones installed before them.
  glfwSetKeyCallback(window_, OnKey);
  glfwSetMouseButtonCallback(window_, OnMouseButton);
  glfwSetCursorPosCallback(window_, OnCursor);
  glfwSetScrollCallback(window_, OnScroll);
  glfwGetCursorPos(window_, &cursor_x_, &cursor_y_);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window_, /*install_callbacks=*/true);
  ImGui_ImplOpenGL2_Init();
  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  LOG(INFO) << absl::StrFormat("window: %s, flying at %.4g scene units per second",
                               reinterpret_cast<const char*>(glGetString(GL_RENDERER)),
                               flight_.speed());
}

FlightWindow::~FlightWindow() {
  glDeleteTextures(1, &texture_);
  ImGui_ImplOpenGL2_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window_);
  glfwTerminate();
}

void FlightWindow::OnKey(GLFWwindow* window, int key, int, int action, int) {
  FlightWindow& self = *Owner(window);
  if (action != GLFW_PRESS) return;
  switch (key) {
    case GLFW_KEY_ESCAPE:
      glfwSetWindowShouldClose(window, GLFW_TRUE);
      break;
    case GLFW_KEY_R:
      self.reset_ = true;
      break;
    case GLFW_KEY_P:
      self.toggle_recording_ = true;
      break;
    case GLFW_KEY_F12:
      self.snapshot_ = true;
      break;
    case GLFW_KEY_MINUS:
    case GLFW_KEY_KP_SUBTRACT:
      self.render_scale_ = std::max(kMinRenderScale, self.render_scale_ / kRenderScaleStep);
      break;
    case GLFW_KEY_EQUAL:
    case GLFW_KEY_KP_ADD:
      self.render_scale_ = std::min(kMaxRenderScale, self.render_scale_ * kRenderScaleStep);
      break;
    default:
      break;
  }
}

void FlightWindow::OnMouseButton(GLFWwindow* window, int button, int action, int) {
  FlightWindow& self = *Owner(window);
  if (button != GLFW_MOUSE_BUTTON_LEFT) return;
  // A press on the overlay (its slider) is the overlay's.
  self.dragging_ = action == GLFW_PRESS && !ImGui::GetIO().WantCaptureMouse;
}

void FlightWindow::OnCursor(GLFWwindow* window, double x, double y) {
  FlightWindow& self = *Owner(window);
  if (self.dragging_) self.drag_ += Eigen::Vector2d(x - self.cursor_x_, y - self.cursor_y_);
  self.cursor_x_ = x;
  self.cursor_y_ = y;
}

void FlightWindow::OnScroll(GLFWwindow* window, double, double dy) {
  FlightWindow& self = *Owner(window);
  if (!ImGui::GetIO().WantCaptureMouse) self.wheel_ += dy;
}

namespace {

// The keys that fly: w, s, a, d, q, e (FlightInput's forward, back, left,
// right, down, up).
constexpr int kFlightKeys[] = {GLFW_KEY_W, GLFW_KEY_S, GLFW_KEY_A,
                               GLFW_KEY_D, GLFW_KEY_Q, GLFW_KEY_E};

// The same pose to the bit: a camera that did not move.
bool SamePose(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.coeffs() == b.rotation.coeffs() && a.translation == b.translation;
}

bool SameView(const ViewRequest& a, const ViewRequest& b) {
  return a.width == b.width && SamePose(a.cam_from_world, b.cam_from_world);
}

}  // namespace

absl::Status FlightWindow::Fly(FrameExchange& exchange) {
  FramePacer pacer(options_.max_fps, Clock::now());
  std::optional<Clock::time_point> last_moved, last_swapped;
  bool idle = false;
  while (true) {
    // Idle (a still camera whose view is rendered, ideal and refined): no
    // render and no redraw, only a wait for input (or a quarter second, for
    // the overlay's clock).
    if (idle) {
      glfwWaitEventsTimeout(0.25);
    } else {
      glfwPollEvents();
    }
    if (glfwWindowShouldClose(window_) || exchange.closed()) break;
    // Moves by the time since the previous display frame, once the first
    // rendered frame is up (the start-up waits for the first texture set); a
    // stall of the whole program (the window dragged, say) counts at most 1 s,
    // and an idle wait not at all (no key was held through it).
    const Clock::time_point now = Clock::now();
    if (idle) last_moved = now;
    const Rigid3d before = flight_.pose();
    Move(shown_ && last_moved ? std::min(1.0, Ms(now - *last_moved) / 1000) : 0);
    last_moved = now;
    const bool moved = !SamePose(before, flight_.pose());
    if (moved || !still_since_) still_since_ = now;
    // A view is posted once, and again only after its frame came back (and
    // was not yet ideal): the render thread is never handed the same view
    // twice while it renders it.
    const std::optional<ViewRequest> request = NextRequest(now);
    if (request && (!posted_ || answered_ || !SameView(*request, *posted_))) {
      exchange.Post(*request, now);
      posted_ = request;
      answered_ = false;
    }
    std::optional<FrameExchange::Published> published = exchange.TakeFrame();
    const bool arrived = published.has_value();
    if (published) {
      if (posted_ && published->frame.bgr.cols == posted_->width &&
          SamePose(published->frame.cam_from_world, posted_->cam_from_world)) {
        answered_ = true;
      }
      Receive(*std::move(published), now);
    }
    idle = !moved && !request && !arrived && !snapshot_ && !InputHeld() && now >= told_until_ &&
           shown_;
    if (idle) continue;
    DrawImage();
    DrawOverlay(now);
    std::this_thread::sleep_until(pacer.Show(Clock::now()));
    glfwSwapBuffers(window_);
    const Clock::time_point swapped = Clock::now();
    if (shown_) {
      if (last_swapped) display_interval_ms_.push_back(Ms(swapped - *last_swapped));
      display_age_ms_.push_back(Ms(swapped - shown_->posted));
      ++rates_display_frames_;
      const double since_s = Ms(swapped - rates_since_) / 1000;
      if (since_s >= 0.5) {
        display_fps_ = rates_display_frames_ / since_s;
        render_fps_ = (shown_->frame.index - rates_first_index_) / since_s;
        rates_since_ = swapped;
        rates_display_frames_ = 0;
        rates_first_index_ = shown_->frame.index;
      }
      last_swapped = swapped;
    }
    if (std::exchange(snapshot_, false)) {
      const absl::Status written = WriteSnapshot();
      if (!written.ok()) Tell(std::string(written.message()), /*failed=*/true);
    }
  }
  exchange.Close();
  if (!recording_) return absl::OkStatus();
  return ToggleRecording();
}

std::filesystem::path FlightWindow::Shown(const std::filesystem::path& path) const {
  return options_.shown_out.empty() ? path : options_.shown_out / path.filename();
}

bool FlightWindow::InputHeld() const {
  for (int key : kFlightKeys) {
    if (glfwGetKey(window_, key) == GLFW_PRESS) return true;
  }
  return dragging_;
}

std::optional<ViewRequest> FlightWindow::NextRequest(Clock::time_point now) const {
  const ViewRequest moving = Request(render_scale_);
  // Until a frame of this very view has come with its ideal texture set, the
  // view is rendered again and again (the references are still arriving).
  const auto shows = [this](const ViewRequest& request) {
    return shown_ && shown_->frame.ideal_set && shown_->frame.bgr.cols == request.width &&
           SamePose(shown_->frame.cam_from_world, request.cam_from_world);
  };
  if (!still_since_ || now - *still_since_ < kRefineAfter || render_scale_ >= 1) {
    if (render_scale_ >= 1 && shows(moving)) return std::nullopt;
    return moving;
  }
  // At rest: once at the window's own resolution, then nothing.
  const ViewRequest refined = Request(1);
  if (shows(refined)) return std::nullopt;
  if (!shows(moving) && !(shown_ && shown_->frame.bgr.cols == refined.width)) return moving;
  return refined;
}

void FlightWindow::Move(double dt_s) {
  if (std::exchange(reset_, false)) flight_.Reset();
  if (std::exchange(toggle_recording_, false)) {
    const absl::Status toggled = ToggleRecording();
    if (!toggled.ok()) Tell(std::string(toggled.message()), /*failed=*/true);
  }
  FlightInput input;
  auto held = [this](int key) { return glfwGetKey(window_, key) == GLFW_PRESS; };
  input.forward = held(kFlightKeys[0]);
  input.back = held(kFlightKeys[1]);
  input.left = held(kFlightKeys[2]);
  input.right = held(kFlightKeys[3]);
  input.down = held(kFlightKeys[4]);
  input.up = held(kFlightKeys[5]);
  input.drag_pixels = std::exchange(drag_, Eigen::Vector2d::Zero());
  input.wheel_notches = std::exchange(wheel_, 0);
  flight_.Advance(input, dt_s);
  const Rigid3d pose = flight_.pose();
  flown_.push_back(pose);
  if (recording_) recorded_.push_back(pose);
}

ViewRequest FlightWindow::Request(double scale) const {
  int framebuffer_width = 0, framebuffer_height = 0;
  glfwGetFramebufferSize(window_, &framebuffer_width, &framebuffer_height);
  return ViewRequest(flight_.pose(),
                     std::max(16, static_cast<int>(std::lround(framebuffer_width * scale))));
}

void FlightWindow::Receive(FrameExchange::Published published, Clock::time_point now) {
  if (!shown_) {
    LOG(INFO) << "window: first frame shown";
    rates_since_ = now;
    rates_first_index_ = published.frame.index;
  }
  shown_ = std::move(published);
  const cv::Mat& bgr = shown_->frame.bgr;
  if (bgr.empty()) return;
  glBindTexture(GL_TEXTURE_2D, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(bgr.step / bgr.elemSize()));
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, bgr.cols, bgr.rows, 0, GL_BGR, GL_UNSIGNED_BYTE,
               bgr.data);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
}

absl::Status FlightWindow::ToggleRecording() {
  recording_ = !recording_;
  if (recording_) {
    recorded_.clear();
    Tell("recording the path (p stops)");
    return absl::OkStatus();
  }
  const std::filesystem::path path = options_.out / absl::StrFormat("path-%02d.txt", recordings_++);
  IBR_RETURN_IF_ERROR(WriteCameraPath(path, recorded_));
  Tell(absl::StrCat("wrote the path recorded (", recorded_.size(), " poses) to ",
                    Shown(path).string()));
  return absl::OkStatus();
}

absl::Status FlightWindow::WriteSnapshot() {
  if (!shown_ || shown_->frame.bgr.empty()) {
    return absl::FailedPreconditionError("no frame to snapshot yet");
  }
  const std::filesystem::path path =
      options_.out / absl::StrFormat("snapshot-%02d.png", snapshots_++);
  IBR_ASSIGN_OR_RETURN(std::string png,
                       EncodeImage(shown_->frame.bgr, ImageEncoding::kPng, PngEffort::kFast));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(path, png));
  Tell("wrote " + Shown(path).string());
  return absl::OkStatus();
}

void FlightWindow::Tell(const std::string& message, bool failed) {
  LOG_IF(INFO, !failed) << "window: " << message;
  LOG_IF(WARNING, failed) << "window: " << message;
  told_ = message;
  told_until_ = Clock::now() + std::chrono::seconds(4);
}

void FlightWindow::AddDisplayTo(ViewerSummary& summary) const {
  summary.display_frames = static_cast<int>(display_age_ms_.size());
  summary.display_interval_ms_p50 = Quantile(display_interval_ms_, 0.5);
  summary.display_interval_ms_p99 = Quantile(display_interval_ms_, 0.99);
  summary.display_age_ms_p50 = Quantile(display_age_ms_, 0.5);
  summary.display_age_ms_p99 = Quantile(display_age_ms_, 0.99);
}

void FlightWindow::DrawImage() {
  int width = 0, height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  glViewport(0, 0, width, height);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  if (!shown_ || shown_->frame.bgr.empty() || width <= 0 || height <= 0) return;
  const cv::Mat& bgr = shown_->frame.bgr;
  // Scaled to fit, centred, the aspect kept: the frame's pixel (u, v) at
  // (sx (2 u / cols - 1), sy (1 - 2 v / rows)) in normalized device coordinates.
  const double scale =
      std::min(static_cast<double>(width) / bgr.cols, static_cast<double>(height) / bgr.rows);
  const double sx = scale * bgr.cols / width, sy = scale * bgr.rows / height;
  // Each corner carried to where the camera is now, in homogeneous
  // coordinates, which OpenGL interpolates the texture across correctly; as
  // rendered where a corner would fall behind the camera (a turn of most of
  // the field of view within one frame).
  const Eigen::Matrix3d reproject =
      ReprojectionHomography(ScaledIntrinsics(options_.camera, bgr.cols),
                             shown_->frame.cam_from_world, flight_.pose(), options_.focus_depth);
  const std::array<Eigen::Vector2d, 4> corners = {
      Eigen::Vector2d(0, bgr.rows), Eigen::Vector2d(bgr.cols, bgr.rows),
      Eigen::Vector2d(bgr.cols, 0), Eigen::Vector2d(0, 0)};
  std::array<Eigen::Vector3d, 4> warped;
  bool in_front = true;
  for (size_t i = 0; i < corners.size(); ++i) {
    warped[i] = reproject * corners[i].homogeneous();
    in_front = in_front && warped[i].z() > 0;
  }
  if (!in_front) {
    for (size_t i = 0; i < corners.size(); ++i) warped[i] = corners[i].homogeneous();
  }
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  glBindTexture(GL_TEXTURE_2D, texture_);
  glEnable(GL_TEXTURE_2D);
  glColor4f(1, 1, 1, 1);
  glBegin(GL_QUADS);  // image row 0 at the top
  for (size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector3d& p = warped[i];
    glTexCoord2d(corners[i].x() / bgr.cols, corners[i].y() / bgr.rows);
    glVertex4d(sx * (2 * p.x() / bgr.cols - p.z()), sy * (p.z() - 2 * p.y() / bgr.rows), 0, p.z());
  }
  glEnd();
  glDisable(GL_TEXTURE_2D);
}

void FlightWindow::DrawOverlay(Clock::time_point now) {
  ImGui_ImplOpenGL2_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  ImGui::SetNextWindowPos(ImVec2(8, 8));
  ImGui::SetNextWindowBgAlpha(0.65f);
  ImGui::Begin("ibr", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing |
                   ImGuiWindowFlags_NoNav);
  if (!shown_) {
    ImGui::TextUnformatted("waiting for the first references to arrive");
  } else {
    const ViewerFrame& frame = shown_->frame;
    // What the user sees: the window's own rate, and apart from it how often
    // a new image arrives and how old the one shown is (from its view's pose).
    ImGui::Text("display %.0f frames/s; rendered %.1f frames/s, %.0f ms each at %dx%d",
                display_fps_, render_fps_, frame.ms, frame.bgr.cols, frame.bgr.rows);
    ImGui::Text("image shown: %.0f ms old", Ms(now - shown_->posted));
    const std::string ran = frame.method.substr(0, 60);
    if (options_.method == "auto") {
      ImGui::Text("method: auto chose %s", ran.c_str());
    } else {
      ImGui::Text("method: %s", ran.c_str());
    }
    ImGui::Text("texture [%s] %s, mean rank %.2f", absl::StrJoin(frame.texture, " ").c_str(),
                frame.ideal_set ? "ideal" : "NOT ideal", frame.mean_rank);
    ImGui::Text("pixels: %.1f%% filled, not seen%s; %.1f%% no reference covers", 100 * frame.filled,
                frame.ideal_set && !frame.ideal ? " (so the frame is NOT ideal)" : "",
                100 * frame.uncovered);
    std::vector<std::string> sources;
    for (const auto& [peer, bytes] : frame.bytes_by_source) {
      if (bytes > 0) sources.push_back(absl::StrCat(peer, " ", Megabytes(bytes)));
    }
    ImGui::Text("requests in flight %d, fetched %s%s", frame.requests_in_flight,
                Megabytes(frame.bytes_fetched).c_str(),
                sources.empty() ? "" : absl::StrCat(": ", absl::StrJoin(sources, ", ")).c_str());
  }
  ImGui::Text("speed %.3g units/s%s", flight_.speed(), recording_ ? "   RECORDING" : "");
  float scale = static_cast<float>(render_scale_);
  if (ImGui::SliderFloat("resolution", &scale, kMinRenderScale, kMaxRenderScale, "%.2f")) {
    render_scale_ = scale;
  }
  if (now < told_until_) ImGui::TextUnformatted(told_.c_str());
  ImGui::TextUnformatted("w/a/s/d move, q/e down/up, drag look, wheel speed");
  ImGui::TextUnformatted("r reset, p record path, F12 snapshot, -/= resolution, Esc quit");
  ImGui::End();
  ImGui::Render();
  ImGui_ImplOpenGL2_RenderDrawData(ImGui::GetDrawData());
}

}  // namespace ibr
