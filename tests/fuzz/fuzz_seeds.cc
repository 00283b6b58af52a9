// Writes the seed corpus of every fuzz target under the directory given:
// <dir>/<target>/<seed>, each a few hundred bytes made from the tiny scene
// (tests/fuzz/fuzz_support.h), in the input format its target reads.
#include <glog/logging.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "common/fs.h"
#include "ibr/v1/peer.pb.h"
#include "ibr/v1/tracker.pb.h"
#include "scene/io/colmap.h"
#include "scene/manifest.h"
#include "scene/manifest_proto.h"
#include "tests/fuzz/fuzz_support.h"

namespace ibr::fuzz {
namespace {
namespace fs = std::filesystem;

void Seed(const fs::path& dir, const std::string& target, const std::string& name,
          const std::string& bytes) {
  fs::create_directories(dir / target);
  CHECK(WriteFileAtomic(dir / target / name, bytes).ok()) << target << "/" << name;
}

// The rpc's selector byte, then the request.
std::string Rpc(int selector, const google::protobuf::Message& request) {
  return std::string(1, static_cast<char>(selector)) + request.SerializeAsString();
}

void WriteColmapSeeds(const fs::path& out, const SceneManifest& manifest) {
  for (const auto& [format, target, ext] :
       {std::tuple{ColmapFormat::kText, "colmap_text", ".txt"},
        std::tuple{ColmapFormat::kBinary, "colmap_binary", ".bin"}}) {
    const fs::path model = ScratchDir() / target;
    CHECK(WriteColmapModel(model, ColmapModelFromManifest(manifest), format).ok());
    std::vector<std::string> parts;
    for (const char* stem : {"cameras", "images", "points3D"}) {
      auto bytes = ReadFile(model / (std::string(stem) + ext));
      parts.push_back(bytes.ok() ? *bytes : "");
    }
    Seed(out, target, "tiny", JoinParts(parts));
  }
}

void WriteTrackerSeeds(const fs::path& out, const SceneManifest& manifest) {
  const std::string t = "tracker_service";
  v1::PublishSceneRequest publish;
  SceneManifest other = manifest;
  other.name = "other";
  *publish.mutable_manifest() = ManifestToProto(other);
  Seed(out, t, "publish", Rpc(0, publish));
  v1::GetSceneRequest get;
  get.set_scene_id(std::string(kServedScene));
  Seed(out, t, "get-by-id", Rpc(1, get));
  get.set_name(manifest.name);
  Seed(out, t, "get-by-name", Rpc(1, get));
  v1::AnnounceRequest announce;
  announce.set_scene_id(std::string(kServedScene));
  announce.set_peer_id("p1");
  announce.set_address("127.0.0.1:7001");
  announce.set_role(v1::ROLE_PEER);
  announce.add_held_image_ids(1);
  announce.add_held_image_ids(2);
  announce.set_load(1);
  Seed(out, t, "announce", Rpc(2, announce));
  v1::LeaveRequest leave;
  leave.set_scene_id(std::string(kServedScene));
  leave.set_peer_id("p1");
  Seed(out, t, "leave", Rpc(3, leave));
  Seed(out, t, "list", Rpc(4, v1::ListScenesRequest()));
  v1::LocateRequest locate;
  locate.set_scene_id(std::string(kServedScene));
  for (uint32_t id : {1, 2, 3}) locate.add_image_ids(id);
  Seed(out, t, "locate", Rpc(5, locate));
}

void WritePeerSeeds(const fs::path& out) {
  const std::string t = "peer_service";
  v1::FetchRequest fetch;
  fetch.set_scene_id(std::string(kServedScene));
  fetch.set_image_id(1);
  Seed(out, t, "fetch", Rpc(0, fetch));
  fetch.set_image_id(2);
  fetch.set_offset(100);
  Seed(out, t, "fetch-resume", Rpc(0, fetch));
  fetch.set_asset(v1::ASSET_DEPTH);
  Seed(out, t, "fetch-depth", Rpc(0, fetch));
  v1::HoldingsRequest holdings;
  holdings.set_scene_id(std::string(kServedScene));
  Seed(out, t, "holdings", Rpc(1, holdings));
  Seed(out, t, "ping", Rpc(2, v1::PingRequest()));
  v1::ReplicateRequest replicate;
  replicate.set_scene_id(std::string(kServedScene));
  replicate.add_image_ids(3);
  Seed(out, t, "replicate", Rpc(3, replicate));
}

}  // namespace
}  // namespace ibr::fuzz

int main(int argc, char** argv) {
  using namespace ibr;
  using namespace ibr::fuzz;
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path out = argv[1];
  const std::filesystem::path scene = ScratchDir() / "scene";
  const SceneManifest manifest = WriteTinyScene(scene, 2);
  Seed(out, "manifest", "tiny", ManifestToJson(manifest));
  for (const ReferenceImage& image : manifest.images) {
    Seed(out, "image_header", image.name, *ReadFile(scene / kImagesDirName / image.name));
  }
  WriteColmapSeeds(out, manifest);
  WriteTrackerSeeds(out, manifest);
  WritePeerSeeds(out);
  std::filesystem::remove_all(ScratchDir());
  std::printf("fuzz_seeds: wrote the seed corpora under %s\n", out.c_str());
  return 0;
}
