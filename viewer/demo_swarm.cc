#include "viewer/demo_swarm.h"

#include <signal.h>

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/identity.h"
#include "common/progress.h"
#include "common/status.h"
#include "render/scene_depth.h"
#include "scene/io/shard.h"
#include "scene/io/synth.h"
#include "scene/scene.h"
#include "viewer/viewer.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

// The demo's corridor: its size and rays per pixel.
constexpr int kDemoWidth = 640, kDemoHeight = 480, kDemoSupersample = 2;

}  // namespace

absl::StatusOr<DemoScene> WriteDemoScene(const fs::path& out, int peers, const fs::path& source) {
  DemoScene demo{source.empty() ? out / "scene" : source, out / "shards"};
  if (source.empty() && !fs::exists(demo.scene / kManifestFileName)) {
    SynthOptions synth;
    synth.preset = "corridor";
    synth.width = kDemoWidth;
    synth.height = kDemoHeight;
    synth.supersample = kDemoSupersample;
    synth.out = demo.scene;
    synth.force = true;
    Progress progress("demo: synthesizing the corridor");
    IBR_RETURN_IF_ERROR(WriteSynthScene(synth, [&](int done, int total) {
                          progress.Update(done, total);
                        }).status());
  }
  // Depth maps, so that the viewer warps them instead of searching depth;
  // computed once, kept while current; a user's scene is not written to.
  if (source.empty()) {
    SceneDepthOptions depth;
    Progress progress("demo: depth maps of the references");
    depth.progress = [&](int done, int total) { progress.Update(done, total); };
    IBR_RETURN_IF_ERROR(ComputeSceneDepth(demo.scene, depth).status());
  }
  ShardOptions shard;
  shard.scene = demo.scene;
  shard.peers = peers;
  shard.replication = std::min(2, peers);
  shard.out = demo.shards;
  shard.force = true;
  IBR_RETURN_IF_ERROR(WriteShards(shard).status());
  return demo;
}

absl::Status WriteDemoIdentities(const fs::path& tls, int peers) {
  std::vector<std::pair<std::string, SwarmRole>> names = {{"tracker", SwarmRole::kTracker},
                                                          {"origin", SwarmRole::kOrigin},
                                                          {"viewer", SwarmRole::kViewer}};
  for (int k = 0; k < peers; ++k) names.push_back({absl::StrCat("peer-", k), SwarmRole::kPeer});
  return IssueSwarmIdentities(tls, names);
}

absl::StatusOr<GroundTruth> DemoGroundTruth() {
  IBR_ASSIGN_OR_RETURN(SynthPreset corridor, MakeSynthPreset("corridor", kDemoWidth, kDemoHeight));
  return [corridor = std::move(corridor)](const Rigid3d& cam_from_world, cv::Size size) {
    const Camera camera(
        ScaledIntrinsics(corridor.references.front().camera.intrinsics(), size.width),
        cam_from_world);
    cv::Mat bgr;
    RenderSynthView(*corridor.world, camera, kDemoSupersample, &bgr, nullptr);
    return bgr;
  };
}

absl::Status DemoSwarm::Start(const DemoScene& scene, int peers) {
  IBR_ASSIGN_OR_RETURN(int tracker_port, Spawn("tracker", {"tracker", "--listen", "127.0.0.1:0"}));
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

absl::Status DemoSwarm::Stop() {
  for (auto& child : children_) child->Signal(SIGTERM);
  int unclean = 0;
  for (auto& child : children_) unclean += child->Wait(10) != 0;
  if (unclean > 0) {
    return absl::InternalError(absl::StrCat(unclean, " servers did not stop cleanly"));
  }
  return absl::OkStatus();
}

absl::StatusOr<int> DemoSwarm::Spawn(const std::string& name, std::vector<std::string> args) {
  args.insert(args.begin(),
              {fs::read_symlink("/proc/self/exe").string(), "--tls", (tls_ / name).string()});
  IBR_ASSIGN_OR_RETURN(ServerProcess server, StartServerProcess(args, logs_, name));
  children_.push_back(std::move(server.process));
  return server.port;
}

}  // namespace ibr
