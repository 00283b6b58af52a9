// `ibr view` (join a scene as a viewer) and `ibr demo` (a whole swarm on
// loopback, and a viewer on the thesis's walk).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "buffer/replacement_policy.h"
#include "common/status.h"
#include "scene/walk.h"
#include "tools/commands.h"
#include "viewer/demo.h"
#include "viewer/recorder.h"
#include "viewer/view_session.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// The session's settings that come from the environment rather than flags:
// the display, and where its notes go (stderr).
void SetSessionEnvironment(ViewSessionOptions* options) {
  options->display = std::getenv("DISPLAY") != nullptr;
  options->note = [](const std::string& line) { std::cerr << line << "\n"; };
}

// A share as a percentage that says 100% and 0% only when it is exactly so
// (99.5% is "99.5%", not "100%").
std::string Percent(double share) {
  if (share >= 1 || share <= 0) return absl::StrFormat("%.0f%%", 100 * share);
  return absl::StrFormat("%.1f%%", std::clamp(100 * share, 0.1, 99.9));
}

// The session's line on stdout; a window's says what its display showed apart
// from what was rendered.
void PrintSummary(const ViewerSummary& summary) {
  const std::string fetches = absl::StrFormat(
      "%s with the ideal texture set, %s ideal (that set, at most %.0f%% of the pixels "
      "filled; %.1f%% filled on average), %d requests, %d retries, %d cancels",
      Percent(summary.ideal_set_share), Percent(summary.ideal_share), 100 * kMostFilledOfIdeal,
      100 * summary.filled_mean, summary.requests, summary.retries, summary.cancels);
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

// `ibr view`: the session, then its lines on stdout.
absl::Status RunView(ViewSessionOptions options) {
  SetSessionEnvironment(&options);
  IBR_ASSIGN_OR_RETURN(const ViewSessionResult result, RunViewSession(options));
  PrintSummary(result.summary);
  if (options.window) {
    std::printf("wrote %s/summary.json\n", options.out.c_str());
    return absl::OkStatus();
  }
  std::printf("wrote %s (%s), frames.csv, summary.json%s\n",
              (fs::path(options.out) / options.video).string().c_str(),
              CodecName(result.codec).c_str(),
              !options.frames_dir.empty() ? absl::StrCat("; frames in ", options.frames_dir).c_str()
              : options.save_frames       ? ", frames/"
                                          : "");
  return absl::OkStatus();
}

void AddViewOptions(CLI::App* cmd, ViewSessionOptions* flags) {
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
  auto flags = std::make_shared<ViewSessionOptions>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Join a scene as a viewer and fly a camera path: the buffer manager keeps the best\n"
      "references, the fetcher streams the missing ones from the swarm, and each frame is\n"
      "rendered from what is present (the render thread never waits on the network). The\n"
      "viewer serves what it fetched to others. With --scene DIR it flies a scene from disk\n"
      "instead, no tracker or peer: the same buffer and renderer, the references read from\n"
      "the directory. Writes OUT/<video> (H.264 in MP4 where\n"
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
  cmd->add_option("--scene", flags->scene_dir,
                  "A scene directory, flown locally: no tracker or peer, the references read "
                  "from it into the same buffer")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--scene-id", flags->scene_id, "Scene id, or a unique prefix of it");
  cmd->add_option("--scene-name", flags->scene_name, "Scene name, if unique at the tracker");
  cmd->add_option("--path", flags->path, "Camera path file (format above)");
  cmd->add_option("--walk", flags->walk,
                  absl::StrCat("Generated path (as `ibr path --kind` makes it): ", kWalkKinds));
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

// `ibr demo`: the demo, then its lines on stdout.
absl::Status RunDemoCommand(DemoOptions options) {
  SetSessionEnvironment(&options.view);
  IBR_ASSIGN_OR_RETURN(const ViewSessionResult result, RunDemo(options));
  const ViewerSummary& summary = result.summary;
  PrintSummary(summary);
  if (options.view.window) {
    std::printf("demo: results in %s (summary.json; server logs in logs/)\n", options.out.c_str());
    return absl::OkStatus();
  }
  if (!summary.psnr.empty()) {
    std::printf(
        "quality against the ground truth: PSNR %.2f dB, SSIM %.4f (means over %d frames)\n",
        summary.PsnrMean(), summary.SsimMean(), summary.frames);
  }
  std::printf(
      "demo: results in %s (demo.mp4 %s, summary.md, summary.json, frames.csv%s; server "
      "logs in logs/)\n",
      options.out.c_str(), CodecName(result.codec).c_str(),
      options.view.save_frames ? ", frames/" : "");
  return absl::OkStatus();
}

void AddDemoCommand(CLI::App& app) {
  auto flags = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The whole system on this machine: synthesize the corridor, compute its depth maps\n"
      "(both kept in OUT/scene for later runs), shard it, start a tracker, an origin and\n"
      "--peers peers as child processes on loopback, fly a viewer along the thesis's walk,\n"
      "score each frame against its ground truth (the corridor ray-cast at the frame's pose:\n"
      "PSNR, SSIM), write OUT/demo.mp4, OUT/frames.csv, OUT/summary.json (timing and\n"
      "quality) and OUT/summary.md (the same in words), and shut everything down. OUT is\n"
      "replaced whole by each run (the scene and the CA carried over). With --window, fly\n"
      "the corridor yourself instead (`ibr view --help`). With --scene DIR, any scene\n"
      "instead of the corridor, along the spline through its references (not scored: it has\n"
      "no ground truth; its depth maps only where it ships them).");
  cmd->add_option("--out", flags->out, "Output directory")->capture_default_str();
  cmd->add_option("--scene", flags->scene, "A scene directory to fly instead of the corridor")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--peers", flags->peers, "Peers holding shards")->capture_default_str();
  AddViewOptions(cmd, &flags->view);
  cmd->callback([flags] { Finish(RunDemoCommand(*flags)); });
}

}  // namespace

void AddViewCommands(CLI::App& app) {
  AddViewCommand(app);
  AddDemoCommand(app);
}

}  // namespace ibr
