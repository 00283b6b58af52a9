#include "viewer/flight_window.h"

#include <algorithm>
#include <cmath>
#include <utility>

#define GL_SILENCE_DEPRECATION
#include <GLFW/glfw3.h>
#include <glog/logging.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl2.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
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
  int width = options.width;
  if (const GLFWvidmode* mode = glfwGetVideoMode(glfwGetPrimaryMonitor()); mode != nullptr) {
    width = std::min({width, static_cast<int>(0.9 * mode->width),
                      static_cast<int>(0.9 * mode->height / options.aspect)});
  }
  const int height = std::max(1, static_cast<int>(std::lround(width * options.aspect)));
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

std::optional<ViewRequest> FlightWindow::Next() {
  glfwPollEvents();
  if (glfwWindowShouldClose(window_)) return std::nullopt;
  if (reset_) flight_.Reset();
  if (toggle_recording_) {
    const absl::Status toggled = ToggleRecording();
    LOG_IF(WARNING, !toggled.ok()) << toggled;
  }
  reset_ = toggle_recording_ = false;

  FlightInput input;
  auto held = [this](int key) { return glfwGetKey(window_, key) == GLFW_PRESS; };
  input.forward = held(GLFW_KEY_W);
  input.back = held(GLFW_KEY_S);
  input.left = held(GLFW_KEY_A);
  input.right = held(GLFW_KEY_D);
  input.down = held(GLFW_KEY_Q);
  input.up = held(GLFW_KEY_E);
  input.drag_pixels = std::exchange(drag_, Eigen::Vector2d::Zero());
  input.wheel_notches = std::exchange(wheel_, 0);
  // Moves by the time since the last move, a frame's time (none before the
  // first frame was shown: the start-up waits for the first texture set); a
  // stall of the whole program (the window dragged, say) counts at most 1 s.
  const Clock::time_point now = Clock::now();
  const double dt_s =
      last_moved_ ? std::min(1.0, std::chrono::duration<double>(now - *last_moved_).count()) : 0;
  if (last_moved_) last_moved_ = now;
  flight_.Advance(input, dt_s);

  const Rigid3d pose = flight_.pose();
  flown_.push_back(pose);
  if (recording_) recorded_.push_back(pose);
  int framebuffer_width = 0, framebuffer_height = 0;
  glfwGetFramebufferSize(window_, &framebuffer_width, &framebuffer_height);
  return ViewRequest(
      pose, std::max(16, static_cast<int>(std::lround(framebuffer_width * render_scale_))));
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
  Tell(absl::StrCat("wrote the path recorded (", recorded_.size(), " poses) to ", path.string()));
  return absl::OkStatus();
}

void FlightWindow::Tell(const std::string& message) {
  LOG(INFO) << "window: " << message;
  told_ = message;
  told_until_ = Clock::now() + std::chrono::seconds(4);
}

absl::Status FlightWindow::Finish() {
  if (!recording_) return absl::OkStatus();
  return ToggleRecording();
}

void FlightWindow::DrawImage(const cv::Mat& bgr) {
  int width = 0, height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  glViewport(0, 0, width, height);
  glClearColor(0, 0, 0, 1);
  glClear(GL_COLOR_BUFFER_BIT);
  if (bgr.empty() || width <= 0 || height <= 0) return;
  glBindTexture(GL_TEXTURE_2D, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(bgr.step / bgr.elemSize()));
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, bgr.cols, bgr.rows, 0, GL_BGR, GL_UNSIGNED_BYTE,
               bgr.data);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  // Scaled to fit, centred, the aspect kept; in normalized device coordinates.
  const double scale =
      std::min(static_cast<double>(width) / bgr.cols, static_cast<double>(height) / bgr.rows);
  const float x = static_cast<float>(scale * bgr.cols / width);
  const float y = static_cast<float>(scale * bgr.rows / height);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  glEnable(GL_TEXTURE_2D);
  glColor4f(1, 1, 1, 1);
  glBegin(GL_QUADS);  // image row 0 at the top
  glTexCoord2f(0, 1);
  glVertex2f(-x, -y);
  glTexCoord2f(1, 1);
  glVertex2f(x, -y);
  glTexCoord2f(1, 0);
  glVertex2f(x, y);
  glTexCoord2f(0, 0);
  glVertex2f(-x, y);
  glEnd();
  glDisable(GL_TEXTURE_2D);
}

void FlightWindow::DrawOverlay(const ViewerFrame& frame) {
  ImGui_ImplOpenGL2_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  ImGui::SetNextWindowPos(ImVec2(8, 8));
  ImGui::SetNextWindowBgAlpha(0.65f);
  ImGui::Begin("ibr", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                   ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing |
                   ImGuiWindowFlags_NoNav);
  ImGui::Text("%.1f frames/s shown, render %.1f ms at %dx%d", shown_fps_, frame.ms, frame.bgr.cols,
              frame.bgr.rows);
  const std::string ran = frame.method.substr(0, 60);
  if (options_.method == "auto") {
    ImGui::Text("method: auto chose %s", ran.c_str());
  } else {
    ImGui::Text("method: %s", ran.c_str());
  }
  ImGui::Text("texture [%s] %s, mean rank %.2f",
              absl::StrJoin(frame.texture, " ").c_str(),
              frame.ideal ? "ideal" : "NOT ideal", frame.mean_rank);
  ImGui::Text("requests in flight %d, fetched %s", frame.requests_in_flight,
              Megabytes(frame.bytes_fetched).c_str());
  ImGui::Text("speed %.3g units/s%s", flight_.speed(), recording_ ? "   RECORDING" : "");
  float scale = static_cast<float>(render_scale_);
  if (ImGui::SliderFloat("resolution", &scale, kMinRenderScale, kMaxRenderScale, "%.2f")) {
    render_scale_ = scale;
  }
  if (Clock::now() < told_until_) ImGui::TextUnformatted(told_.c_str());
  ImGui::TextUnformatted("w/a/s/d move, q/e down/up, drag look, wheel speed");
  ImGui::TextUnformatted("r reset, p record path, F12 snapshot, -/= resolution, Esc quit");
  ImGui::End();
  ImGui::Render();
  ImGui_ImplOpenGL2_RenderDrawData(ImGui::GetDrawData());
}

absl::Status FlightWindow::Show(const ViewerFrame& frame) {
  DrawImage(frame.bgr);
  DrawOverlay(frame);
  glfwSwapBuffers(window_);
  const Clock::time_point now = Clock::now();
  if (last_shown_) {
    ++fps_frames_;
  } else {
    fps_since_ = now;
    last_moved_ = now;
    LOG(INFO) << "window: first frame shown";
  }
  last_shown_ = now;
  const double since_s = std::chrono::duration<double>(now - fps_since_).count();
  if (since_s >= 0.5) {
    shown_fps_ = fps_frames_ / since_s;
    fps_frames_ = 0;
    fps_since_ = now;
  }
  if (!std::exchange(snapshot_, false)) return absl::OkStatus();
  const std::filesystem::path path =
      options_.out / absl::StrFormat("snapshot-%02d.png", snapshots_++);
  IBR_ASSIGN_OR_RETURN(std::string png, EncodeImage(frame.bgr, ImageEncoding::kPng));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(path, png));
  Tell("wrote " + path.string());
  return absl::OkStatus();
}

}  // namespace ibr
