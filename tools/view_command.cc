// `ibr view` (join a scene as a viewer) and `ibr demo` (a whole swarm on
// loopback, and a viewer on the thesis's walk).
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/process.h"
#include "common/status.h"
#include "scene/io/image_io.h"
#include "scene/io/camera_path.h"
#include "scene/io/shard.h"
#include "viewer/viewer.h"
#include "scene/io/synth.h"
#include "scene/walk.h"
#include "tools/commands.h"
#include "tools/progress.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

struct ViewFlags {
  std::string tracker = "127.0.0.1:7700";
  std::string scene_id;
  std::string scene_name;
  std::string path;
  std::string walk;
  int frames = 120;
  uint64_t seed = 1;
  std::string out;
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
};

// Keyboard flight for --window: the four directions of the thesis's Fig. 4.3
// (w/s forward and back, a/d left and right), q/e turn, +/- speed, Esc ends.
class Flight {
 public:
  explicit Flight(const Rigid3d& start) : pose_(start) {}
  // Applies a key (cv::waitKey's code); false when the user quits.
  bool Key(int key) {
    const Eigen::Matrix3d world_from_cam = pose_.rotation.conjugate().toRotationMatrix();
    Eigen::Vector3d centre = -(pose_.rotation.conjugate() * pose_.translation);
    const Eigen::Vector3d right = world_from_cam.col(0), down = world_from_cam.col(1),
                          forward = world_from_cam.col(2);
    Eigen::Quaterniond rotation = pose_.rotation;
    switch (key) {
      case 27:
        return false;
      case 'w': centre += step_ * forward; break;
      case 's': centre -= step_ * forward; break;
      case 'a': centre -= step_ * right; break;
      case 'd': centre += step_ * right; break;
      case 'q':
      case 'e': {
        const double angle = key == 'q' ? -0.05 : 0.05;
        rotation = pose_.rotation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, down));
        break;
      }
      case '+': step_ *= 1.5; break;
      case '-': step_ /= 1.5; break;
      default: break;
    }
    pose_.rotation = rotation.normalized();
    pose_.translation = -(pose_.rotation * centre);
    return true;
  }
  const Rigid3d& pose() const { return pose_; }

 private:
  Rigid3d pose_;
  double step_ = 0.05;
};

// Runs a viewer and records what it renders into `out`: frames/*.png, the
// video, frames.csv and summary.json; a live window with --window.
absl::Status ViewAndRecord(const ViewFlags& flags, const std::string& peer_label) {
  if (flags.scene_id.empty() == flags.scene_name.empty()) {
    return absl::InvalidArgumentError("give exactly one of --scene-id and --scene-name");
  }
  if (flags.path.empty() == flags.walk.empty() && !flags.window) {
    return absl::InvalidArgumentError("give exactly one of --path and --walk");
  }
  if (flags.window && std::getenv("DISPLAY") == nullptr) {
    return absl::FailedPreconditionError("--window needs a display, and DISPLAY is not set");
  }
  std::vector<Rigid3d> path;
  if (!flags.path.empty()) {
    IBR_ASSIGN_OR_RETURN(path, ReadCameraPath(flags.path));
  }
  const fs::path out(flags.out);
  std::error_code error;
  fs::create_directories(out / "frames", error);
  if (error) return absl::InternalError(absl::StrCat(out.string(), ": ", error.message()));

  ViewerOptions options;
  options.tracker = flags.tracker;
  options.scene_id = flags.scene_id;
  options.scene_name = flags.scene_name;
  options.width = flags.width;
  IBR_ASSIGN_OR_RETURN(options.render.method, ParseRenderMethod(flags.method));
  options.render.refs = flags.refs;
  options.policy = flags.policy;
  options.fps = flags.fps;
  options.listen = flags.listen;
  options.advertise = flags.advertise;
  if (!peer_label.empty()) options.peer_id = peer_label;

  std::optional<Flight> flight;
  std::vector<Rigid3d> flown;
  int total = 0;
  options.next_pose = [&](int frame, const SceneManifest& manifest) -> std::optional<Rigid3d> {
    if (path.empty()) {
      absl::StatusOr<std::vector<Rigid3d>> walk =
          MakeWalk(manifest, flags.walk.empty() ? "seed" : flags.walk, flags.frames, flags.seed);
      if (!walk.ok()) {
        std::cerr << "ibr view: " << walk.status().message() << "\n";
        return std::nullopt;
      }
      path = *std::move(walk);
    }
    total = static_cast<int>(path.size());
    if (flags.window) {
      if (!flight) flight.emplace(path.front());
      if (frame > 0) {
        const int key = cv::waitKey(1);
        // Esc, or the window closed by the window manager, ends the flight.
        if (cv::getWindowProperty("ibr view", cv::WND_PROP_VISIBLE) < 1) return std::nullopt;
        if (key >= 0 && !flight->Key(key & 0xFF)) return std::nullopt;
      }
      flown.push_back(flight->pose());
      return flight->pose();
    }
    if (frame >= total) return std::nullopt;
    return path[frame];
  };

  const fs::path video_tmp = out / ("." + flags.video + ".tmp.mp4");
  cv::VideoWriter video;
  std::string csv = "frame,ms,ideal,mean_rank,method,texture\n";
  Progress progress("view");
  auto on_frame = [&](const ViewerFrame& frame) -> absl::Status {
    IBR_ASSIGN_OR_RETURN(std::string png, EncodeImage(frame.bgr, ImageEncoding::kPng));
    IBR_RETURN_IF_ERROR(
        WriteFileAtomic(out / "frames" / absl::StrFormat("frame-%05d.png", frame.index), png));
    if (!video.isOpened()) {
      video.open(video_tmp.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), flags.fps,
                 frame.bgr.size());
      if (!video.isOpened()) {
        return absl::InternalError("OpenCV cannot write an mp4v video to " + video_tmp.string());
      }
    }
    video.write(frame.bgr);
    std::vector<std::string> ids;
    for (ImageId id : frame.texture) ids.push_back(absl::StrCat(id.value()));
    absl::StrAppendFormat(&csv, "%d,%.3f,%d,%.3f,%s,%s\n", frame.index, frame.ms, frame.ideal,
                          frame.mean_rank, frame.method.substr(0, frame.method.find(':')),
                          absl::StrJoin(ids, " "));
    if (flags.window) {
      cv::Mat shown = frame.bgr.clone();
      const std::string lines[] = {
          absl::StrFormat("%.1f ms (%.0f fps)  %s", frame.ms, 1000 / std::max(frame.ms, 1e-3),
                          frame.method.substr(0, 40)),
          absl::StrFormat("texture [%s] %s, mean rank %.2f", absl::StrJoin(ids, " "),
                          frame.ideal ? "ideal" : "NOT ideal", frame.mean_rank),
          absl::StrFormat("requests in flight: %d   wasd move, q/e turn, +/- speed, Esc quit",
                          frame.requests_in_flight)};
      for (int i = 0; i < 3; ++i) {
        cv::putText(shown, lines[i], {6, 16 + 16 * i}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
      }
      cv::imshow("ibr view", shown);
    } else {
      progress.Update(frame.index + 1, total);
    }
    return absl::OkStatus();
  };
  IBR_ASSIGN_OR_RETURN(ViewerSummary summary, RunViewer(options, on_frame));
  if (video.isOpened()) {
    video.release();
    fs::rename(video_tmp, out / flags.video, error);
    if (error) return absl::InternalError(absl::StrCat(flags.video, ": ", error.message()));
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "frames.csv", csv));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "summary.json", summary.ToJson()));
  if (!flags.record.empty()) IBR_RETURN_IF_ERROR(WriteCameraPath(flags.record, flown));
  std::printf("%d frames, render %.1f ms (p50; p99 %.1f), shown every %.1f ms (p50; p99 %.1f), "
              "%.0f%% with the ideal texture set, %lld requests, %lld retries, %lld cancels\n",
              summary.frames, summary.frame_ms_p50, summary.frame_ms_p99,
              summary.interval_ms_p50, summary.interval_ms_p99,
              100 * summary.ideal_share, static_cast<long long>(summary.requests),
              static_cast<long long>(summary.retries), static_cast<long long>(summary.cancels));
  std::printf("wrote %s, %s/frames/, frames.csv, summary.json\n",
              (out / flags.video).string().c_str(), out.string().c_str());
  return absl::OkStatus();
}

void AddViewOptions(CLI::App* cmd, ViewFlags* flags) {
  cmd->add_option("--frames", flags->frames, "Frames of a generated walk")->capture_default_str();
  cmd->add_option("--seed", flags->seed, "Seed of the random walk")->capture_default_str();
  cmd->add_option("--width", flags->width, "Width of the rendered view (height follows)")
      ->capture_default_str();
  cmd->add_option("--method", flags->method,
                  "auto, epipolar, planesweep, nearest or homography")->capture_default_str();
  cmd->add_option("--refs", flags->refs, "References per frame (texture slots)")
      ->capture_default_str();
  cmd->add_option("--policy", flags->policy, "Buffer replacement policy")->capture_default_str();
  cmd->add_option("--fps", flags->fps,
                  "Frames shown per second (the display's pace, and the video's); 0: as fast as "
                  "rendering allows")
      ->capture_default_str();
}

void AddViewCommand(CLI::App& app) {
  auto flags = std::make_shared<ViewFlags>();
  CLI::App* cmd = app.add_subcommand(
      "view",
      "Join a scene as a viewer and fly a camera path: the buffer manager keeps the best\n"
      "references, the fetcher streams the missing ones from the swarm, and each frame is\n"
      "rendered from what is present (the render thread never waits on the network). The\n"
      "viewer serves what it fetched to others. Writes OUT/frames/*.png, OUT/<video>\n"
      "(mp4v), OUT/frames.csv and OUT/summary.json. With --window, a live window driven by\n"
      "the keyboard: w/s/a/d move (thesis Fig. 4.3), q/e turn, +/- speed, Esc ends.\n"
      "Camera path file: one `qw qx qy qz tx ty tz` (cam_from_world) per line, '#' comments;\n"
      "or a COLMAP text model directory / images.txt.");
  cmd->add_option("--tracker", flags->tracker, "Tracker address, host:port")
      ->capture_default_str();
  cmd->add_option("--scene-id", flags->scene_id, "Scene id");
  cmd->add_option("--scene-name", flags->scene_name, "Scene name, if unique at the tracker");
  cmd->add_option("--path", flags->path, "Camera path file (format above)");
  cmd->add_option("--walk", flags->walk, "Generated path: seed (the thesis's walk), orbit, random");
  cmd->add_option("--out", flags->out, "Output directory")->required();
  cmd->add_flag("--window", flags->window, "Show a live window (needs a display)");
  cmd->add_option("--record", flags->record, "Save the path flown in the window to this file");
  cmd->add_option("--video", flags->video, "Video file name in OUT")->capture_default_str();
  cmd->add_option("--listen", flags->listen,
                  "Where the viewer serves its cache to other peers, host:port")
      ->capture_default_str();
  cmd->add_option("--advertise", flags->advertise,
                  "Host others reach the viewer at (default: the listen host, or 127.0.0.1 "
                  "for a wildcard)");
  AddViewOptions(cmd, flags.get());
  cmd->callback([flags] { Finish(ViewAndRecord(*flags, "")); });
}

// ---- ibr demo -------------------------------------------------------------------

struct DemoFlags {
  std::string out = "out/demo";
  int peers = 3;
  ViewFlags view;
};

absl::Status RunDemo(DemoFlags flags) {
  const fs::path out(flags.out);
  const fs::path logs = out / "logs";
  std::error_code error;
  fs::create_directories(logs, error);
  if (error) return absl::InternalError(absl::StrCat(out.string(), ": ", error.message()));
  if (flags.peers < 1) return absl::InvalidArgumentError("--peers must be >= 1");

  // The scene and its shards (kept between runs: the synthesis is deterministic).
  const fs::path scene = out / "scene";
  if (!fs::exists(scene / kManifestFileName)) {
    SynthOptions synth;
    synth.preset = "corridor";
    synth.width = 640;
    synth.height = 480;
    synth.supersample = 2;
    synth.out = scene;
    synth.force = true;
    Progress progress("demo: synthesizing the corridor");
    IBR_RETURN_IF_ERROR(WriteSynthScene(synth, [&](int done, int total) {
                          progress.Update(done, total);
                        }).status());
  }
  ShardOptions shard;
  shard.scene = scene;
  shard.peers = flags.peers;
  shard.replication = std::min(2, flags.peers);
  shard.out = out / "shards";
  shard.force = true;
  IBR_RETURN_IF_ERROR(WriteShards(shard).status());

  // The swarm, as child processes of this one on loopback.
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  std::vector<std::unique_ptr<ChildProcess>> children;
  auto start = [&](const std::string& name, std::vector<std::string> args) -> absl::StatusOr<int> {
    args.insert(args.begin(), self);
    IBR_ASSIGN_OR_RETURN(ServerProcess server, StartServerProcess(args, logs, name));
    children.push_back(std::move(server.process));
    return server.port;
  };
  IBR_ASSIGN_OR_RETURN(int tracker_port, start("tracker", {"tracker", "--listen", "127.0.0.1:0"}));
  const std::string tracker = absl::StrCat("127.0.0.1:", tracker_port);
  IBR_RETURN_IF_ERROR(start("origin", {"peer", "--tracker", tracker, "--scene", scene.string(),
                                       "--origin", "--peer-id", "origin"})
                          .status());
  for (int k = 0; k < flags.peers; ++k) {
    IBR_RETURN_IF_ERROR(
        start(absl::StrCat("peer-", k),
              {"peer", "--tracker", tracker, "--scene",
               (shard.out / absl::StrCat("shard-", k)).string(), "--peer-id",
               absl::StrCat("peer-", k)})
            .status());
  }
  std::cerr << absl::StrFormat("demo: tracker on %s, an origin and %d peers with shards\n",
                               tracker, flags.peers);

  flags.view.tracker = tracker;
  flags.view.scene_name = "corridor";
  flags.view.walk = "seed";
  flags.view.out = out.string();
  flags.view.video = "demo.mp4";
  const absl::Status viewed = ViewAndRecord(flags.view, "viewer");

  for (auto& child : children) child->Signal(SIGTERM);
  int unclean = 0;
  for (auto& child : children) unclean += child->Wait(10) != 0;
  IBR_RETURN_IF_ERROR(viewed);
  if (unclean > 0) {
    return absl::InternalError(absl::StrCat(unclean, " servers did not stop cleanly; see ",
                                            logs.string()));
  }
  std::printf("demo: results in %s (demo.mp4, frames/, summary.json; server logs in logs/)\n",
              out.string().c_str());
  return absl::OkStatus();
}

void AddDemoCommand(CLI::App& app) {
  auto flags = std::make_shared<DemoFlags>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The whole system on this machine: synthesize the corridor, shard it, start a tracker,\n"
      "an origin and --peers peers as child processes on loopback, fly a viewer along the\n"
      "thesis's walk, write OUT/demo.mp4, OUT/frames/, OUT/frames.csv and OUT/summary.json,\n"
      "and shut everything down.");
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
