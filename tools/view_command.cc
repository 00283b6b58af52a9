// `ibr view` (join a scene as a viewer) and `ibr demo` (a whole swarm on
// loopback, and a viewer on the thesis's walk).
#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "buffer/replacement_policy.h"
#include "common/identity.h"
#include "common/process.h"
#include "common/status.h"
#include "scene/io/camera_path.h"
#include "render/scene_depth.h"
#include "scene/io/shard.h"
#include "scene/io/synth.h"
#include "scene/walk.h"
#include "tools/commands.h"
#include "tools/progress.h"
#include "viewer/flight.h"
#include "viewer/recorder.h"
#include "viewer/viewer.h"
#include "proto/rpc.h"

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

// The viewer's options from the flags; `peer_label` names the viewer (default: viewer-<pid>).
absl::StatusOr<ViewerOptions> ViewerOptionsOf(const ViewFlags& flags,
                                              const std::string& peer_label) {
  ViewerOptions options;
  options.tracker = flags.tracker;
  options.scene_id = flags.scene_id;
  options.scene_name = flags.scene_name;
  options.width = flags.width;
  IBR_ASSIGN_OR_RETURN(options.render.method, ParseRenderMethod(flags.method));
  // The viewer has no ground truth.
  if (options.render.method == RenderMethod::kOracle) {
    return absl::InvalidArgumentError(
        "--method oracle: not available in the viewer (it needs the ground-truth depth of "
        "every frame); use auto, depth, epipolar, planesweep, nearest or homography");
  }
  options.render.refs = flags.refs;
  options.policy = flags.policy;
  options.fps = flags.fps;
  options.listen = flags.listen;
  options.advertise = flags.advertise;
  if (!peer_label.empty()) options.peer_id = peer_label;
  return options;
}

// Runs a viewer along the --path or --walk, or flown in a --window, and
// records what it renders into --out.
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
  RecorderOptions recording;
  recording.out = flags.out;
  recording.video = flags.video;
  // Unpaced frames still make a video, at the default rate.
  recording.fps = flags.fps > 0 ? flags.fps : RecorderOptions().fps;
  recording.camera_path = flags.record;
  IBR_ASSIGN_OR_RETURN(Recorder recorder, Recorder::Create(recording));
  IBR_ASSIGN_OR_RETURN(ViewerOptions options, ViewerOptionsOf(flags, peer_label));

  // A walk needs the scene, which the viewer gets from the tracker: it is made
  // at the first pose. The window's flight starts where the path does.
  std::optional<FlightWindow> window;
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
    if (flags.window) {
      if (!window) window.emplace(path.front());
      if (frame > 0 && !window->Poll()) return std::nullopt;
      return window->pose();
    }
    if (frame >= static_cast<int>(path.size())) return std::nullopt;
    return path[frame];
  };
  Progress progress("view");
  auto on_frame = [&](const ViewerFrame& frame) -> absl::Status {
    IBR_RETURN_IF_ERROR(recorder.Add(frame));
    if (window) {
      window->Show(frame);
    } else {
      progress.Update(frame.index + 1, static_cast<int>(path.size()));
    }
    return absl::OkStatus();
  };
  IBR_ASSIGN_OR_RETURN(ViewerSummary summary, RunViewer(options, on_frame));
  IBR_RETURN_IF_ERROR(recorder.Finish(summary));
  std::printf(
      "%d frames, render %.1f ms (p50; p99 %.1f), shown every %.1f ms (p50; p99 %.1f), "
      "%.0f%% with the ideal texture set, %lld requests, %lld retries, %lld cancels\n",
      summary.frames, summary.frame_ms_p50, summary.frame_ms_p99, summary.interval_ms_p50,
      summary.interval_ms_p99, 100 * summary.ideal_share, static_cast<long long>(summary.requests),
      static_cast<long long>(summary.retries), static_cast<long long>(summary.cancels));
  std::printf("wrote %s, %s/frames/, frames.csv, summary.json\n",
              (fs::path(flags.out) / flags.video).string().c_str(), flags.out.c_str());
  return absl::OkStatus();
}

void AddViewOptions(CLI::App* cmd, ViewFlags* flags) {
  cmd->add_option("--frames", flags->frames, "Frames of a generated walk")->capture_default_str();
  cmd->add_option("--seed", flags->seed, "Seed of the random walk")->capture_default_str();
  cmd->add_option("--width", flags->width, "Width of the rendered view (height follows)")
      ->capture_default_str();
  cmd->add_option("--method", flags->method, "auto (depth where every reference in use has its depth map, else epipolar), depth, "
                  "epipolar, planesweep, nearest or homography")
      ->capture_default_str();
  cmd->add_option("--refs", flags->refs, "References per frame (texture slots)")
      ->capture_default_str();
  // Every policy but the offline MIN, which needs the whole path in advance.
  std::vector<std::string> policies = ReplacementPolicyNames();
  std::erase(policies, "min");
  cmd->add_option("--policy", flags->policy,
                  "Buffer replacement policy (README, \"The buffer manager\")")
      ->check(CLI::IsMember(policies))
      ->capture_default_str();
  cmd->add_option("--fps", flags->fps,
                  "Frames shown per second (the display's pace, and the video's); 0: as fast as "
                  "rendering allows (the video then plays at 10)")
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
  cmd->add_option("--tracker", flags->tracker, "Tracker address, host:port")->capture_default_str();
  cmd->add_option("--scene-id", flags->scene_id, "Scene id, or a unique prefix of it");
  cmd->add_option("--scene-name", flags->scene_name, "Scene name, if unique at the tracker");
  cmd->add_option("--path", flags->path, "Camera path file (format above)");
  cmd->add_option("--walk", flags->walk, "Generated path: seed (the thesis's walk), orbit, random");
  cmd->add_option("--out", flags->out, "Output directory")->required();
  cmd->add_flag("--window", flags->window, "Show a live window (needs a display)");
  cmd->add_option("--record", flags->record,
                  "Save the path flown (the poses of the frames, format above) to this file");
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

// The demo's scene and its shards.
struct DemoScene {
  fs::path scene;   // the corridor, whole: the origin's
  fs::path shards;  // shard-0 ... shard-<peers - 1>
};

// The corridor in `out/scene` with its depth maps (kept between runs: both
// are deterministic), split over `peers` shards in `out/shards`.
absl::StatusOr<DemoScene> WriteDemoScene(const fs::path& out, int peers) {
  DemoScene demo{out / "scene", out / "shards"};
  if (!fs::exists(demo.scene / kManifestFileName)) {
    SynthOptions synth;
    synth.preset = "corridor";
    synth.width = 640;
    synth.height = 480;
    synth.supersample = 2;
    synth.out = demo.scene;
    synth.force = true;
    Progress progress("demo: synthesizing the corridor");
    IBR_RETURN_IF_ERROR(WriteSynthScene(synth, [&](int done, int total) {
                          progress.Update(done, total);
                        }).status());
  }
  // Depth maps, so that the viewer warps them instead of searching depth;
  // computed once, kept while current.
  SceneDepthOptions depth;
  Progress progress("demo: depth maps of the references");
  depth.progress = [&](int done, int total) { progress.Update(done, total); };
  IBR_RETURN_IF_ERROR(ComputeSceneDepth(demo.scene, depth).status());
  ShardOptions shard;
  shard.scene = demo.scene;
  shard.peers = peers;
  shard.replication = std::min(2, peers);
  shard.out = demo.shards;
  shard.force = true;
  IBR_RETURN_IF_ERROR(WriteShards(shard).status());
  return demo;
}

// The demo's identities (README, "Trust model"): a CA in OUT/tls/ca (kept
// between runs) and a key and certificate per participant in OUT/tls/NAME.
absl::Status WriteDemoIdentities(const fs::path& tls, int peers) {
  if (!fs::exists(tls / "ca" / kCaKeyFile)) IBR_RETURN_IF_ERROR(CreateSwarmCa(tls / "ca"));
  std::vector<std::pair<std::string, SwarmRole>> names = {{"tracker", SwarmRole::kTracker},
                                                          {"origin", SwarmRole::kOrigin},
                                                          {"viewer", SwarmRole::kViewer}};
  for (int k = 0; k < peers; ++k) names.push_back({absl::StrCat("peer-", k), SwarmRole::kPeer});
  for (const auto& [name, role] : names) {
    IssueOptions issue;
    issue.ca = tls / "ca";
    issue.role = role;
    issue.name = name;
    issue.out = tls / name;
    IBR_RETURN_IF_ERROR(IssueIdentity(issue));
  }
  return absl::OkStatus();
}

// The demo's servers, as child processes of this one on loopback: a tracker,
// an origin with the whole scene and a peer per shard, their logs in `logs`.
// Whatever is still running when this goes is killed (ChildProcess).
class DemoSwarm {
 public:
  DemoSwarm(fs::path logs, fs::path tls) : logs_(std::move(logs)), tls_(std::move(tls)) {}

  absl::Status Start(const DemoScene& scene, int peers) {
    IBR_ASSIGN_OR_RETURN(int tracker_port,
                         Spawn("tracker", {"tracker", "--listen", "127.0.0.1:0"}));
    tracker_ = absl::StrCat("127.0.0.1:", tracker_port);
    IBR_RETURN_IF_ERROR(Spawn("origin", {"peer", "--tracker", tracker_, "--scene",
                                         scene.scene.string(), "--origin", "--peer-id", "origin"})
                            .status());
    for (int k = 0; k < peers; ++k) {
      const std::string id = absl::StrCat("peer-", k);
      IBR_RETURN_IF_ERROR(
          Spawn(id, {"peer", "--tracker", tracker_, "--scene",
                     (scene.shards / absl::StrCat("shard-", k)).string(), "--peer-id", id})
              .status());
    }
    return absl::OkStatus();
  }

  const std::string& tracker() const { return tracker_; }

  // SIGTERM to every server, then up to 10 s each to end; an error naming the
  // logs when one did not exit cleanly.
  absl::Status Stop() {
    for (auto& child : children_) child->Signal(SIGTERM);
    int unclean = 0;
    for (auto& child : children_) unclean += child->Wait(10) != 0;
    if (unclean > 0) {
      return absl::InternalError(
          absl::StrCat(unclean, " servers did not stop cleanly; see ", logs_.string()));
    }
    return absl::OkStatus();
  }

 private:
  // Starts `ibr <args>`; the port it bound.
  absl::StatusOr<int> Spawn(const std::string& name, std::vector<std::string> args) {
    // Each server is the identity of its name: tracker, origin, peer-K.
    args.insert(args.begin(),
                {fs::read_symlink("/proc/self/exe").string(), "--tls", (tls_ / name).string()});
    IBR_ASSIGN_OR_RETURN(ServerProcess server, StartServerProcess(args, logs_, name));
    children_.push_back(std::move(server.process));
    return server.port;
  }

  fs::path logs_;
  fs::path tls_;
  std::string tracker_;
  std::vector<std::unique_ptr<ChildProcess>> children_;
};

absl::Status RunDemo(DemoFlags flags) {
  const fs::path out(flags.out);
  const fs::path logs = out / "logs";
  std::error_code error;
  fs::create_directories(logs, error);
  if (error) return absl::InternalError(absl::StrCat(out.string(), ": ", error.message()));
  if (flags.peers < 1) return absl::InvalidArgumentError("--peers must be >= 1");

  IBR_ASSIGN_OR_RETURN(const DemoScene scene, WriteDemoScene(out, flags.peers));
  // The whole demo runs over mutual TLS; this process is its viewer.
  IBR_RETURN_IF_ERROR(WriteDemoIdentities(out / "tls", flags.peers));
  IBR_RETURN_IF_ERROR(UseTls(out / "tls" / "viewer", /*require_client_cert=*/false));
  DemoSwarm swarm(logs, out / "tls");
  IBR_RETURN_IF_ERROR(swarm.Start(scene, flags.peers));
  std::cerr << absl::StrFormat("demo: tracker on %s, an origin and %d peers with shards\n",
                               swarm.tracker(), flags.peers);

  flags.view.tracker = swarm.tracker();
  flags.view.scene_name = "corridor";
  flags.view.walk = "seed";
  flags.view.out = out.string();
  flags.view.video = "demo.mp4";
  const absl::Status viewed = ViewAndRecord(flags.view, "viewer");
  const absl::Status stopped = swarm.Stop();
  IBR_RETURN_IF_ERROR(viewed);
  IBR_RETURN_IF_ERROR(stopped);
  std::printf("demo: results in %s (demo.mp4, frames/, summary.json; server logs in logs/)\n",
              out.string().c_str());
  return absl::OkStatus();
}

void AddDemoCommand(CLI::App& app) {
  auto flags = std::make_shared<DemoFlags>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The whole system on this machine: synthesize the corridor, compute its depth maps\n"
      "(both kept in OUT/scene for later runs), shard it, start a tracker, an origin and\n"
      "--peers peers as child processes on loopback, fly a viewer along the thesis's walk,\n"
      "write OUT/demo.mp4, OUT/frames/, OUT/frames.csv and OUT/summary.json, and shut\n"
      "everything down.");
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
