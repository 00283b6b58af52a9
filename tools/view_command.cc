// `ibr view` (join a scene as a viewer) and `ibr demo` (a whole swarm on
// loopback, and a viewer on the thesis's walk).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/notification.h"
#include "buffer/replacement_policy.h"
#include "common/fs.h"
#include "common/output_dir.h"
#include "common/progress.h"
#include "common/status.h"
#include "proto/rpc.h"
#include "render/metrics.h"
#include "scene/io/camera_path.h"
#include "scene/walk.h"
#include "tools/commands.h"
#include "viewer/demo_swarm.h"
#include "viewer/flight.h"
#include "viewer/flight_window.h"
#include "viewer/recorder.h"
#include "viewer/viewer.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// The methods `ibr view` accepts: all of the renderer's but oracle.
constexpr char kViewMethods[] = "auto, depth, epipolar, planesweep, nearest or homography";

struct ViewFlags {
  std::string tracker = "127.0.0.1:7700";
  std::string scene_id;
  std::string scene_name;
  std::string path;
  std::string walk;
  int frames = 120;
  uint64_t seed = 1;
  std::string out;
  bool force = false;        // replace an --out that is not a previous ibr output
  bool save_frames = false;  // OUT/frames/frame-NNNNN.png
  std::string frames_dir;    // the PNGs elsewhere, a directory of their own
  bool window = false;
  std::string record;
  int width = 320;
  std::string method = "auto";
  int refs = 3;
  std::string policy = "lookahead";
  std::string video = "view.mp4";
  std::string listen = "127.0.0.1:0";
  std::string advertise;
  double fps = 10;  // display pace and video rate
  // The window's (--window):
  double max_fps = 60;         // display frames per second at most; 0: the display's refresh
  double speed = 1.5;          // camera spacings per second at the start
  double render_scale = 0.25;  // rendered width / window width at the start
};

// The viewer's options from the flags; `peer_label` names the viewer (default: viewer-<pid>).
absl::StatusOr<ViewerOptions> ViewerOptionsOf(const ViewFlags& flags,
                                              const std::string& peer_label) {
  ViewerOptions options;
  options.tracker = flags.tracker;
  options.scene_id = flags.scene_id;
  options.scene_name = flags.scene_name;
  options.width = flags.width;
  absl::StatusOr<RenderMethod> method = ParseRenderMethod(flags.method);
  // The viewer has no ground-truth depth, which oracle needs.
  const bool oracle = method.ok() && *method == RenderMethod::kOracle;
  if (!method.ok() || oracle) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--method ", flags.method,
        oracle ? ": not available in the viewer (it needs the ground-truth depth of every frame)"
               : ": unknown method",
        "; use ", kViewMethods));
  }
  options.render.method = *method;
  options.render.refs = flags.refs;
  options.policy = flags.policy;
  options.fps = flags.fps;
  options.listen = flags.listen;
  options.advertise = flags.advertise;
  if (!peer_label.empty()) options.peer_id = peer_label;
  return options;
}

// The session's line on stdout; a window's says what its display showed apart
// from what was rendered.
void PrintSummary(const ViewerSummary& summary) {
  const std::string fetches = absl::StrFormat(
      "%.0f%% with the ideal texture set, %d requests, %d retries, %d cancels",
      100 * summary.ideal_share, summary.requests, summary.retries, summary.cancels);
  if (summary.display_frames > 0) {
    std::printf(
        "%d frames rendered, %.1f ms each (p50; p99 %.1f), one every %.1f ms (p50; p99 %.1f); "
        "the window showed %d frames, every %.1f ms (p50; p99 %.1f), the image shown %.0f ms "
        "old (p50; p99 %.0f); %s\n",
        summary.frames, summary.frame_ms_p50, summary.frame_ms_p99, summary.interval_ms_p50,
        summary.interval_ms_p99, summary.display_frames, summary.display_interval_ms_p50,
        summary.display_interval_ms_p99, summary.display_age_ms_p50, summary.display_age_ms_p99,
        fetches.c_str());
    return;
  }
  std::printf(
      "%d frames, render %.1f ms (p50; p99 %.1f), shown every %.1f ms (p50; p99 %.1f), %s\n",
      summary.frames, summary.frame_ms_p50, summary.frame_ms_p99, summary.interval_ms_p50,
      summary.interval_ms_p99, fetches.c_str());
}

// The window of a flight over `manifest`, from `start` or the first pose of
// the --walk (default: the seed walk's).
absl::StatusOr<std::unique_ptr<FlightWindow>> OpenFlightWindow(const ViewFlags& flags,
                                                               const SceneManifest& manifest,
                                                               std::optional<Rigid3d> start,
                                                               const fs::path& out) {
  if (!start) {
    IBR_ASSIGN_OR_RETURN(
        std::vector<Rigid3d> walk,
        MakeWalk(manifest, flags.walk.empty() ? "seed" : flags.walk, flags.frames, flags.seed));
    start = walk.front();
  }
  FlightWindowOptions window;
  window.camera = manifest.cameras.front().intrinsics;
  // The viewer's focus for ranking too (ViewOf): the scene's mid depth.
  window.focus_depth = std::sqrt(manifest.depth_range.near * manifest.depth_range.far);
  window.render_scale = flags.render_scale;
  window.max_fps = flags.max_fps;
  window.method = flags.method;
  window.out = out;
  FlightOptions flight;
  // The speed is in the scene's camera spacings.
  flight.speed = flags.speed * CameraSpacing(manifest);
  return FlightWindow::Open(window, *start, flight);
}

// Flies a viewer in a window (FlightWindow) from the start of the --path or
// --walk (default: the seed walk's); writes `out`/summary.json, the path flown
// to --record, and what the window's keys ask for (recorded paths, snapshots).
// The viewer renders on a thread of its own, fed through a FrameExchange;
// this thread, which opened the window, flies and shows.
absl::StatusOr<ViewerSummary> FlyInWindow(const ViewFlags& flags, const std::string& peer_label,
                                          const fs::path& out) {
  std::optional<Rigid3d> start;
  if (!flags.path.empty()) {
    IBR_ASSIGN_OR_RETURN(std::vector<Rigid3d> path, ReadCameraPath(flags.path));
    if (path.empty()) return absl::InvalidArgumentError(flags.path + ": the camera path is empty");
    start = path.front();
  }
  IBR_ASSIGN_OR_RETURN(ViewerOptions options, ViewerOptionsOf(flags, peer_label));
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
        OpenFlightWindow(flags, *manifest, start, out);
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
  if (!flags.record.empty()) IBR_RETURN_IF_ERROR(WriteCameraPath(flags.record, window->flown()));
  return summary;
}

// The view's checks that need no network, before anything is written.
absl::Status CheckViewFlags(const ViewFlags& flags) {
  IBR_RETURN_IF_ERROR(ViewerOptionsOf(flags, "").status());
  if (flags.scene_id.empty() == flags.scene_name.empty()) {
    return absl::InvalidArgumentError("give exactly one of --scene-id and --scene-name");
  }
  if (flags.window) {
    if (!flags.path.empty() && !flags.walk.empty()) {
      return absl::InvalidArgumentError("give at most one of --path and --walk");
    }
    if (flags.max_fps < 0 || flags.speed <= 0 || flags.render_scale <= 0) {
      return absl::InvalidArgumentError("--max-fps must be >= 0, --speed and --render-scale > 0");
    }
    if (std::getenv("DISPLAY") == nullptr) {
      return absl::FailedPreconditionError("--window needs a display, and DISPLAY is not set");
    }
    return absl::OkStatus();
  }
  if (flags.path.empty() == flags.walk.empty()) {
    return absl::InvalidArgumentError("give exactly one of --path and --walk");
  }
  if (flags.save_frames && !flags.frames_dir.empty()) {
    return absl::InvalidArgumentError("give at most one of --save-frames and --frames-dir");
  }
  if (!flags.frames_dir.empty()) {
    const fs::path inside = fs::absolute(flags.frames_dir)
                                .lexically_normal()
                                .lexically_relative(fs::absolute(flags.out).lexically_normal());
    if (inside.empty() || *inside.begin() != "..") {
      return absl::InvalidArgumentError(
          "--frames-dir: inside --out, which each run replaces whole; use --save-frames for "
          "OUT/frames");
    }
  }
  return absl::OkStatus();
}

// Runs a viewer along the --path or --walk, or flown in a --window, and
// records what it renders into `out` (the staged --out) and the frame PNGs, if
// asked for, into `frames_dir`. With a `truth`, scores every frame against it.
// The summary, for the caller to report once the output is in place.
absl::StatusOr<ViewerSummary> ViewAndRecord(const ViewFlags& flags, const std::string& peer_label,
                                            const fs::path& out, const fs::path& frames_dir,
                                            const GroundTruth& truth, std::string* codec) {
  IBR_RETURN_IF_ERROR(CheckViewFlags(flags));
  if (flags.window) return FlyInWindow(flags, peer_label, out);
  std::vector<Rigid3d> path;
  if (!flags.path.empty()) {
    IBR_ASSIGN_OR_RETURN(path, ReadCameraPath(flags.path));
  }
  RecorderOptions recording;
  recording.out = out;
  recording.frames_dir = frames_dir;
  recording.video = flags.video;
  // Unpaced frames still make a video, at the default rate.
  recording.fps = flags.fps > 0 ? flags.fps : RecorderOptions().fps;
  recording.camera_path = flags.record;
  IBR_ASSIGN_OR_RETURN(Recorder recorder, Recorder::Create(recording));
  IBR_ASSIGN_OR_RETURN(ViewerOptions options, ViewerOptionsOf(flags, peer_label));

  // A walk needs the scene, which the viewer gets from the tracker: it is made
  // at the first pose.
  options.next_pose = [&](int frame, const SceneManifest& manifest) -> std::optional<ViewRequest> {
    if (path.empty()) {
      absl::StatusOr<std::vector<Rigid3d>> walk =
          MakeWalk(manifest, flags.walk.empty() ? "seed" : flags.walk, flags.frames, flags.seed);
      if (!walk.ok()) {
        std::cerr << "ibr view: " << walk.status().message() << "\n";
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
  *codec = recorder.codec();
  return summary;
}

// `ibr view`: the session into --out (replaced whole), the PNGs into
// OUT/frames or --frames-dir if asked for.
absl::Status RunView(const ViewFlags& flags) {
  IBR_RETURN_IF_ERROR(CheckViewFlags(flags));
  IBR_ASSIGN_OR_RETURN(OutputDir out, OutputDir::Create(flags.out, "view", flags.force));
  std::optional<OutputDir> frames;
  if (!flags.frames_dir.empty()) {
    absl::StatusOr<OutputDir> made = OutputDir::Create(flags.frames_dir, "view", flags.force);
    if (!made.ok()) return made.status();
    frames.emplace(*std::move(made));
  }
  const fs::path frames_dir = frames              ? frames->path()
                              : flags.save_frames ? out.path() / "frames"
                                                  : fs::path();
  std::string codec;
  IBR_ASSIGN_OR_RETURN(ViewerSummary summary,
                       ViewAndRecord(flags, "", out.path(), frames_dir, {}, &codec));
  IBR_RETURN_IF_ERROR(out.Commit());
  if (frames) IBR_RETURN_IF_ERROR(frames->Commit());
  PrintSummary(summary);
  if (flags.window) {
    std::printf("wrote %s/summary.json\n", flags.out.c_str());
    return absl::OkStatus();
  }
  std::printf("wrote %s (%s), frames.csv, summary.json%s\n",
              (fs::path(flags.out) / flags.video).string().c_str(), CodecName(codec).c_str(),
              frames              ? absl::StrCat("; frames in ", flags.frames_dir).c_str()
              : flags.save_frames ? ", frames/"
                                  : "");
  return absl::OkStatus();
}

void AddViewOptions(CLI::App* cmd, ViewFlags* flags) {
  cmd->add_flag("--window", flags->window,
                "Fly interactively in a window (needs a display and OpenGL) instead of a path");
  cmd->add_option("--max-fps", flags->max_fps,
                  "Window: display frames per second at most (the display's refresh, vsync, "
                  "also paces them; rendering runs apart, as fast as it can); 0: vsync alone")
      ->capture_default_str();
  cmd->add_option("--speed", flags->speed,
                  "Window: flight speed at the start, camera spacings (the median distance "
                  "between neighbouring references) per second")
      ->capture_default_str();
  cmd->add_option("--render-scale", flags->render_scale,
                  "Window: rendered width / window width at the start (the image is scaled to "
                  "the window)")
      ->capture_default_str();
  cmd->add_option("--frames", flags->frames, "Frames of a generated walk")->capture_default_str();
  cmd->add_option("--seed", flags->seed, "Seed of the random walk")->capture_default_str();
  cmd->add_option("--width", flags->width,
                  "Width of the rendered view (height follows); the window's is --render-scale's")
      ->capture_default_str();
  cmd->add_option("--method", flags->method,
                  absl::StrCat("Render method: ", kViewMethods,
                               " (auto: depth where every reference in use has its depth map, "
                               "else epipolar; oracle needs ground-truth depth, not here)"))
      ->capture_default_str();
  cmd->add_option("--refs", flags->refs, "References per frame (texture slots)")
      ->capture_default_str();
  // Every policy but the offline MIN, which needs the whole path in advance.
  std::vector<std::string> policies = ReplacementPolicyNames();
  std::erase(policies, "min");
  cmd->add_option("--policy", flags->policy,
                  "Buffer replacement policy (docs/p2p.md, \"The buffer manager\")")
      ->check(CLI::IsMember(policies))
      ->capture_default_str();
  cmd->add_option("--fps", flags->fps,
                  "Frames shown per second (the display's pace, and the video's); 0: as fast as "
                  "rendering allows (the video then plays at 10)")
      ->capture_default_str();
  cmd->add_flag("--force", flags->force,
                "Replace --out even if it exists and is not a previous ibr output");
  cmd->add_flag("--save-frames", flags->save_frames, "Also write each frame as OUT/frames/*.png");
}

void AddViewCommand(CLI::App& app) {
  auto flags = std::make_shared<ViewFlags>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Join a scene as a viewer and fly a camera path: the buffer manager keeps the best\n"
      "references, the fetcher streams the missing ones from the swarm, and each frame is\n"
      "rendered from what is present (the render thread never waits on the network). The\n"
      "viewer serves what it fetched to others. Writes OUT/<video> (H.264 in MP4 where\n"
      "FFmpeg has the encoder, else MPEG-4 Part 2 with a warning), OUT/frames.csv and\n"
      "OUT/summary.json; the frames as PNGs only with --save-frames or --frames-dir. OUT is\n"
      "replaced whole by each run. With --window, an interactive window instead, from the\n"
      "start of the --path or --walk (default: seed), rendering on a thread of its own while\n"
      "the window redraws and flies at the display's pace (--max-fps): held\n"
      "w/a/s/d move, q/e down/up, mouse drag looks, the wheel sets the speed, r resets,\n"
      "p records the path (OUT/path-NN.txt), F12 writes OUT/snapshot-NN.png, -/= or the\n"
      "overlay's slider set the resolution, Esc ends; it writes OUT/summary.json.\n"
      "Camera path file: one `qw qx qy qz tx ty tz` (cam_from_world) per line, '#' comments;\n"
      "or a COLMAP text model directory / images.txt.");
  cmd->add_option("--tracker", flags->tracker, kTrackerFlagHelp)->capture_default_str();
  cmd->add_option("--scene-id", flags->scene_id, "Scene id, or a unique prefix of it");
  cmd->add_option("--scene-name", flags->scene_name, "Scene name, if unique at the tracker");
  cmd->add_option("--path", flags->path, "Camera path file (format above)");
  cmd->add_option("--walk", flags->walk, "Generated path: seed (the thesis's walk), orbit, random");
  cmd->add_option("--out", flags->out, "Output directory")->required();
  cmd->add_option("--record", flags->record,
                  "Save the path flown (the poses of the frames, format above) to this file");
  cmd->add_option("--video", flags->video, "Video file name in OUT")->capture_default_str();
  cmd->add_option("--frames-dir", flags->frames_dir,
                  "Write each frame as DIR/frame-NNNNN.png (a directory of its own, outside "
                  "OUT, replaced whole)");
  cmd->add_option("--listen", flags->listen,
                  "Where the viewer serves its cache to other peers, host:port")
      ->capture_default_str();
  cmd->add_option("--advertise", flags->advertise,
                  "Host others reach the viewer at (default: the listen host, or 127.0.0.1 "
                  "for a wildcard)");
  AddViewOptions(cmd, flags.get());
  cmd->callback([flags] { Finish(RunView(*flags)); });
}

// ---- ibr demo -------------------------------------------------------------------

struct DemoFlags {
  std::string out = "out/demo";
  int peers = 3;
  ViewFlags view;
};

// The demo's summary.md: what was measured, in words.
std::string DemoMarkdown(const DemoFlags& flags, const ViewerSummary& summary,
                         const std::string& codec) {
  std::string md = "# ibr demo\n\n";
  absl::StrAppendFormat(
      &md,
      "A viewer flew %d frames of the thesis's walk (seed %d) through the synthetic corridor at "
      "%d pixels wide, fetching its references over mutual TLS from an origin and %d peers "
      "(child processes on loopback), and rendered each frame with `--method %s` from the "
      "references present at that moment.\n\n",
      summary.frames, static_cast<int>(flags.view.seed), flags.view.width, flags.peers,
      flags.view.method);
  absl::StrAppendFormat(
      &md,
      "- Render time per frame (the renderer alone, on this machine's CPU): %.1f ms median, "
      "%.1f ms at the 99th percentile.\n"
      "- Frames were shown every %.1f ms (median; %s), %.1f ms at the 99th percentile.\n"
      "- From joining to the first texture set: %.0f ms.\n"
      "- %.0f%% of the frames had the ideal texture set (the %d references the buffer ranks "
      "best for the pose); the mean rank of the set in use was %.2f (the ideal set's: %.2f).\n"
      "- Requests: %lld, of which %lld retried elsewhere and %lld cancelled; %lld failed.\n",
      summary.frame_ms_p50, summary.frame_ms_p99, summary.interval_ms_p50,
      flags.view.fps > 0 ? absl::StrFormat("paced at %g frames per second", flags.view.fps)
                         : std::string("unpaced, as fast as rendering allows"),
      summary.interval_ms_p99, summary.startup_ms, 100 * summary.ideal_share, flags.view.refs,
      summary.mean_rank, (flags.view.refs + 1) / 2.0, static_cast<long long>(summary.requests),
      static_cast<long long>(summary.retries), static_cast<long long>(summary.cancels),
      static_cast<long long>(summary.failed));
  if (!summary.psnr.empty()) {
    absl::StrAppendFormat(
        &md,
        "- Quality against the ground truth (each pose ray-cast from the corridor's geometry, "
        "the same as the references were): PSNR %.2f dB mean (lowest frame %.2f), SSIM %.4f "
        "mean (lowest %.4f), over all %d frames, the first ones rendered before every "
        "reference had arrived included. Per frame: summary.json (`psnr`, `ssim`).\n",
        summary.PsnrMean(), summary.PsnrMin(), summary.SsimMean(), summary.SsimMin(),
        static_cast<int>(summary.psnr.size()));
  }
  absl::StrAppendFormat(&md,
                        "\nFiles: demo.mp4 (%s), frames.csv (per frame: render ms, ideal set, "
                        "mean rank, method, texture set), summary.json, logs/ (the servers').\n",
                        CodecName(codec));
  return md;
}

absl::Status RunDemo(DemoFlags flags) {
  if (flags.peers < 1) return absl::InvalidArgumentError("--peers must be >= 1");
  const fs::path final_out(flags.out);
  IBR_ASSIGN_OR_RETURN(OutputDir output, OutputDir::Create(final_out, "demo", flags.view.force));
  // The scene with its depth maps and the CA are deterministic or meant to
  // last: carried over from the previous run; everything else is new.
  IBR_RETURN_IF_ERROR(output.Keep("scene"));
  IBR_RETURN_IF_ERROR(output.Keep(fs::path("tls") / "ca"));
  const fs::path out = output.path();
  IBR_RETURN_IF_ERROR(CreateDirectories(out / "logs"));

  IBR_ASSIGN_OR_RETURN(const DemoScene scene, WriteDemoScene(out, flags.peers));
  // The whole demo runs over mutual TLS; this process is its viewer.
  IBR_RETURN_IF_ERROR(WriteDemoIdentities(out / "tls", flags.peers));
  IBR_RETURN_IF_ERROR(UseTls(out / "tls" / "viewer", /*require_client_cert=*/false));
  // The ground truth of the walk: the corridor ray-cast at each frame's pose.
  IBR_ASSIGN_OR_RETURN(const GroundTruth truth, DemoGroundTruth());

  DemoSwarm swarm(out / "logs", out / "tls");
  const absl::Status started = swarm.Start(scene, flags.peers);
  absl::StatusOr<ViewerSummary> summary = absl::UnknownError("the viewer did not run");
  std::string codec;
  if (!started.ok()) {
    summary = started;
  } else {
    std::cerr << absl::StrFormat("demo: tracker on %s, an origin and %d peers with shards\n",
                                 swarm.tracker(), flags.peers);
    flags.view.tracker = swarm.tracker();
    flags.view.scene_name = "corridor";
    flags.view.walk = "seed";
    flags.view.out = out.string();
    flags.view.video = "demo.mp4";
    summary = ViewAndRecord(flags.view, "viewer", out,
                            flags.view.save_frames ? out / "frames" : fs::path(), truth, &codec);
  }
  const absl::Status stopped = swarm.Stop();
  if (summary.ok() && !flags.view.window) {
    IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "summary.md", DemoMarkdown(flags, *summary, codec)));
  }
  // A failed run is kept too, for its servers' logs: it replaces the previous
  // run whole all the same.
  IBR_RETURN_IF_ERROR(output.Commit());
  const std::string logs = (final_out / "logs").string();
  if (!summary.ok()) return Annotate(summary.status(), "demo (server logs in " + logs + ")");
  if (!stopped.ok()) return Annotate(stopped, "demo (server logs in " + logs + ")");
  PrintSummary(*summary);
  if (flags.view.window) {
    std::printf("demo: results in %s (summary.json; server logs in logs/)\n",
                final_out.string().c_str());
    return absl::OkStatus();
  }
  std::printf("quality against the ground truth: PSNR %.2f dB, SSIM %.4f (means over %d frames)\n",
              summary->PsnrMean(), summary->SsimMean(), summary->frames);
  std::printf(
      "demo: results in %s (demo.mp4 %s, summary.md, summary.json, frames.csv%s; server "
      "logs in logs/)\n",
      final_out.string().c_str(), CodecName(codec).c_str(),
      flags.view.save_frames ? ", frames/" : "");
  return absl::OkStatus();
}

void AddDemoCommand(CLI::App& app) {
  auto flags = std::make_shared<DemoFlags>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The whole system on this machine: synthesize the corridor, compute its depth maps\n"
      "(both kept in OUT/scene for later runs), shard it, start a tracker, an origin and\n"
      "--peers peers as child processes on loopback, fly a viewer along the thesis's walk,\n"
      "score each frame against its ground truth (the corridor ray-cast at the frame's pose:\n"
      "PSNR, SSIM), write OUT/demo.mp4, OUT/frames.csv, OUT/summary.json (timing and\n"
      "quality) and OUT/summary.md (the same in words), and shut everything down. OUT is\n"
      "replaced whole by each run (the scene and the CA carried over). With --window, fly\n"
      "the corridor yourself instead (`ibr view --help`).");
  cmd->add_option("--out", flags->out, "Output directory")->capture_default_str();
  cmd->add_option("--peers", flags->peers, "Peers holding shards")->capture_default_str();
  AddViewOptions(cmd, &flags->view);
  cmd->callback([flags] { Finish(RunDemo(*flags)); });
}

}  // namespace

void AddViewCommands(CLI::App& app) {
  AddViewCommand(app);
  AddDemoCommand(app);
}

}  // namespace ibr
