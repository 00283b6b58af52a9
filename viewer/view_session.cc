// The session's parts: the viewer's options, the window's flight and the
// recorded flight along a path.
#include "viewer/view_session.h"

#include <cmath>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/notification.h"
#include "common/fs.h"
#include "common/output_dir.h"
#include "common/progress.h"
#include "common/status.h"
#include "render/metrics.h"
#include "scene/io/camera_path.h"
#include "scene/walk.h"
#include "viewer/flight.h"
#include "viewer/flight_window.h"
#include "viewer/recorder.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// The viewer's options of a session; `peer_label` names the viewer (empty: viewer-<pid>).
absl::StatusOr<ViewerOptions> ViewerOptionsOf(const ViewSessionOptions& session,
                                              const std::string& peer_label) {
  ViewerOptions options;
  options.tracker = session.tracker;
  options.scene_id = session.scene_id;
  options.scene_name = session.scene_name;
  options.scene_dir = session.scene_dir;
  options.width = session.width;
  absl::StatusOr<RenderMethod> method = ParseRenderMethod(session.method);
  // The viewer has no ground-truth depth, which oracle needs.
  const bool oracle = method.ok() && *method == RenderMethod::kOracle;
  if (!method.ok() || oracle) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--method ", session.method,
        oracle ? ": not available in the viewer (it needs the ground-truth depth of every frame)"
               : ": unknown method",
        "; use ", kViewMethods));
  }
  options.render.method = *method;
  options.render.refs = session.refs;
  options.policy = session.policy;
  options.fps = session.fps;
  options.listen = session.listen;
  options.advertise = session.advertise;
  if (!peer_label.empty()) options.peer_id = peer_label;
  return options;
}

// The window of a flight over `manifest`, from `start` or the first pose of
// the --walk (default: the seed walk's).
absl::StatusOr<std::unique_ptr<FlightWindow>> OpenFlightWindow(const ViewSessionOptions& session,
                                                               const SceneManifest& manifest,
                                                               std::optional<Rigid3d> start,
                                                               const fs::path& out) {
  if (!start) {
    IBR_ASSIGN_OR_RETURN(std::vector<Rigid3d> walk,
                         MakeWalk(manifest, session.walk.empty() ? "seed" : session.walk,
                                  session.frames, session.seed));
    start = walk.front();
  }
  FlightWindowOptions window;
  window.camera = manifest.cameras.front().intrinsics;
  // The viewer's focus for ranking too (ViewOf): the scene's mid depth.
  window.focus_depth = std::sqrt(manifest.depth_range.near * manifest.depth_range.far);
  window.render_scale = session.render_scale;
  window.max_fps = session.max_fps;
  window.method = session.method;
  window.out = out;
  window.shown_out = session.out;
  FlightOptions flight;
  // The speed is in the scene's camera spacings.
  flight.speed = session.speed * CameraSpacing(manifest);
  return FlightWindow::Open(window, *start, flight);
}

// Flies a viewer in a window (FlightWindow) from the start of the --path or
// --walk (default: the seed walk's); writes `out`/summary.json, the path flown
// to --record, and what the window's keys ask for (recorded paths, snapshots).
// The viewer renders on a thread of its own, fed through a FrameExchange;
// this thread, which opened the window, flies and shows.
absl::StatusOr<ViewerSummary> FlyInWindow(const ViewSessionOptions& session,
                                          const std::string& peer_label, const fs::path& out) {
  std::optional<Rigid3d> start;
  if (!session.path.empty()) {
    IBR_ASSIGN_OR_RETURN(std::vector<Rigid3d> path, ReadCameraPath(session.path));
    if (path.empty()) {
      return absl::InvalidArgumentError(session.path + ": the camera path is empty");
    }
    start = path.front();
  }
  IBR_ASSIGN_OR_RETURN(ViewerOptions options, ViewerOptionsOf(session, peer_label));
  // Rendering is paced by the views the window posts, one per display frame.
  options.fps = 0;

  // The window opens once the scene is known (its camera, its spacing): the
  // render thread hands it over at its first pose, or ends without one.
  FrameExchange exchange;
  std::optional<SceneManifest> manifest;
  absl::Notification scene_known;
  options.next_pose = [&](int index, const SceneManifest& scene) -> std::optional<ViewRequest> {
    if (index == 0) {
      manifest = scene;
      scene_known.Notify();
    }
    return exchange.Take();
  };
  absl::StatusOr<ViewerSummary> summary;
  std::thread render_thread([&] {
    summary = RunViewer(options, [&](const ViewerFrame& frame) {
      exchange.Publish(frame);
      return absl::OkStatus();
    });
    exchange.Close();
    if (!scene_known.HasBeenNotified()) scene_known.Notify();
  });
  scene_known.WaitForNotification();
  absl::Status flown;
  std::unique_ptr<FlightWindow> window;
  if (manifest) {
    absl::StatusOr<std::unique_ptr<FlightWindow>> opened =
        OpenFlightWindow(session, *manifest, start, out);
    flown = opened.status();
    if (opened.ok()) {
      window = *std::move(opened);
      flown = window->Fly(exchange);
    }
  }
  exchange.Close();  // ends the render thread's session, if the window ended first
  render_thread.join();
  IBR_RETURN_IF_ERROR(flown);
  IBR_RETURN_IF_ERROR(summary.status());
  window->AddDisplayTo(*summary);
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "summary.json", summary->ToJson()));
  if (!session.record.empty()) {
    IBR_RETURN_IF_ERROR(WriteCameraPath(session.record, window->flown()));
  }
  return summary;
}

}  // namespace

absl::Status CheckViewSession(const ViewSessionOptions& session) {
  IBR_RETURN_IF_ERROR(ViewerOptionsOf(session, "").status());
  if (!session.scene_id.empty() + !session.scene_name.empty() + !session.scene_dir.empty() != 1) {
    return absl::InvalidArgumentError(
        "give exactly one of --scene DIR (a scene on disk), --scene-id and --scene-name (at "
        "--tracker)");
  }
  if (session.window) {
    if (!session.path.empty() && !session.walk.empty()) {
      return absl::InvalidArgumentError("give at most one of --path and --walk");
    }
    if (session.max_fps < 0 || session.speed <= 0 || session.render_scale <= 0) {
      return absl::InvalidArgumentError("--max-fps must be >= 0, --speed and --render-scale > 0");
    }
    if (!session.display) {
      return absl::FailedPreconditionError("--window needs a display, and DISPLAY is not set");
    }
    return absl::OkStatus();
  }
  if (session.path.empty() == session.walk.empty()) {
    return absl::InvalidArgumentError("give exactly one of --path and --walk");
  }
  if (session.save_frames && !session.frames_dir.empty()) {
    return absl::InvalidArgumentError("give at most one of --save-frames and --frames-dir");
  }
  if (!session.frames_dir.empty()) {
    const fs::path inside = fs::absolute(session.frames_dir)
                                .lexically_normal()
                                .lexically_relative(fs::absolute(session.out).lexically_normal());
    if (inside.empty() || *inside.begin() != "..") {
      return absl::InvalidArgumentError(
          "--frames-dir: inside --out, which each run replaces whole; use --save-frames for "
          "OUT/frames");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<ViewSessionResult> RecordViewSession(const ViewSessionOptions& session,
                                                    const std::string& peer_label,
                                                    const fs::path& out, const fs::path& frames_dir,
                                                    const GroundTruth& truth) {
  IBR_RETURN_IF_ERROR(CheckViewSession(session));
  if (session.window) {
    IBR_ASSIGN_OR_RETURN(ViewerSummary summary, FlyInWindow(session, peer_label, out));
    return ViewSessionResult{std::move(summary), ""};
  }
  std::vector<Rigid3d> path;
  if (!session.path.empty()) {
    IBR_ASSIGN_OR_RETURN(path, ReadCameraPath(session.path));
  }
  RecorderOptions recording;
  recording.out = out;
  recording.frames_dir = frames_dir;
  recording.video = session.video;
  // Unpaced frames still make a video, at the default rate.
  recording.fps = session.fps > 0 ? session.fps : RecorderOptions().fps;
  recording.camera_path = session.record;
  IBR_ASSIGN_OR_RETURN(Recorder recorder, Recorder::Create(recording));
  IBR_ASSIGN_OR_RETURN(ViewerOptions options, ViewerOptionsOf(session, peer_label));

  // A walk needs the scene, which the viewer gets from the tracker: it is made
  // at the first pose.
  options.next_pose = [&](int frame, const SceneManifest& manifest) -> std::optional<ViewRequest> {
    if (path.empty()) {
      absl::StatusOr<std::vector<Rigid3d>> walk = MakeWalk(
          manifest, session.walk.empty() ? "seed" : session.walk, session.frames, session.seed);
      if (!walk.ok()) {
        session.note(absl::StrCat("ibr view: ", walk.status().message()));
        return std::nullopt;
      }
      path = *std::move(walk);
    }
    if (frame >= static_cast<int>(path.size())) return std::nullopt;
    return path[frame];
  };
  Progress progress("view");
  // The frames to score, scored once the flight is over: the ground truth is
  // not the render loop's work.
  std::vector<std::pair<Rigid3d, cv::Mat>> shown;
  auto on_frame = [&](const ViewerFrame& frame) -> absl::Status {
    IBR_RETURN_IF_ERROR(recorder.Add(frame));
    if (truth) shown.emplace_back(frame.cam_from_world, frame.bgr.clone());
    progress.Update(frame.index + 1, static_cast<int>(path.size()));
    return absl::OkStatus();
  };
  IBR_ASSIGN_OR_RETURN(ViewerSummary summary, RunViewer(options, on_frame));
  if (truth) {
    Progress scoring("ground truth of each frame");
    for (const auto& [cam_from_world, bgr] : shown) {
      const cv::Mat expected = truth(cam_from_world, bgr.size());
      summary.psnr.push_back(Psnr(bgr, expected));
      summary.ssim.push_back(Ssim(bgr, expected));
      scoring.Update(static_cast<int>(summary.psnr.size()), static_cast<int>(shown.size()));
    }
  }
  IBR_RETURN_IF_ERROR(recorder.Finish(summary));
  return ViewSessionResult{std::move(summary), recorder.codec()};
}

absl::StatusOr<ViewSessionResult> RunViewSession(const ViewSessionOptions& session) {
  IBR_RETURN_IF_ERROR(CheckViewSession(session));
  IBR_ASSIGN_OR_RETURN(OutputDir out, OutputDir::Create(session.out, "view", session.force));
  std::optional<OutputDir> frames;
  if (!session.frames_dir.empty()) {
    absl::StatusOr<OutputDir> made = OutputDir::Create(session.frames_dir, "view", session.force);
    if (!made.ok()) return made.status();
    frames.emplace(*std::move(made));
  }
  const fs::path frames_dir = frames                ? frames->path()
                              : session.save_frames ? out.path() / "frames"
                                                    : fs::path();
  IBR_ASSIGN_OR_RETURN(ViewSessionResult result,
                       RecordViewSession(session, "", out.path(), frames_dir, {}));
  IBR_RETURN_IF_ERROR(out.Commit());
  if (frames) IBR_RETURN_IF_ERROR(frames->Commit());
  return result;
}

}  // namespace ibr
