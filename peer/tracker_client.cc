#include "peer/tracker_client.h"

#include <algorithm>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/status.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/tracker_set.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"

namespace ibr {

namespace {

// A scene id is the SHA-256 of its manifest, 64 hex digits.
constexpr size_t kSceneIdLength = 64;
constexpr absl::Duration kCallDeadline = absl::Seconds(5);

// The one scene id at the tracker that starts with `prefix`.
absl::StatusOr<std::string> ResolveScenePrefix(TrackerSet& trackers, const std::string& prefix) {
  const std::string& tracker = trackers.list();
  v1::ListScenesResponse response;
  if (grpc::Status status = trackers.Call(&v1::Tracker::Stub::ListScenes, kCallDeadline,
                                          v1::ListScenesRequest(), &response);
      !status.ok()) {
    return Annotate(FromGrpc(status), absl::StrCat("tracker ", tracker));
  }
  std::vector<const v1::SceneListing*> matches;
  for (const v1::SceneListing& scene : response.scenes()) {
    if (absl::StartsWith(scene.scene_id(), prefix)) matches.push_back(&scene);
  }
  if (matches.empty()) {
    return absl::NotFoundError(absl::StrCat("tracker ", tracker,
                                            " has no scene whose id starts with '", prefix,
                                            "' (`ibr scenes --tracker ", tracker, "` lists them)"));
  }
  if (matches.size() > 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "scene id prefix '", prefix, "' is ambiguous at tracker ", tracker, ": ",
        absl::StrJoin(matches, ", ", [](std::string* out, const v1::SceneListing* scene) {
          absl::StrAppend(out, scene->scene_id().substr(0, 16), "... ('", scene->name(), "')");
        })));
  }
  return matches.front()->scene_id();
}

}  // namespace

absl::StatusOr<std::pair<std::string, SceneManifest>> GetSceneFromTracker(
    const std::string& tracker, const std::string& scene_id, const std::string& scene_name) {
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<TrackerSet> trackers, TrackerSet::Create(tracker));
  v1::GetSceneRequest request;
  if (!scene_id.empty()) {
    const std::string id = absl::AsciiStrToLower(scene_id);
    if (id.size() > kSceneIdLength || !std::all_of(id.begin(), id.end(), absl::ascii_isxdigit)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "scene id '", scene_id, "': expected up to 64 hex digits (a prefix is enough)"));
    }
    if (id.size() == kSceneIdLength) {
      request.set_scene_id(id);
    } else {
      IBR_ASSIGN_OR_RETURN(std::string full, ResolveScenePrefix(*trackers, id));
      request.set_scene_id(full);
    }
  } else {
    request.set_name(scene_name);
  }
  v1::GetSceneResponse response;
  if (grpc::Status status =
          trackers->Call(&v1::Tracker::Stub::GetScene, kCallDeadline, request, &response);
      !status.ok()) {
    return Annotate(FromGrpc(status), absl::StrCat("tracker ", tracker));
  }
  IBR_ASSIGN_OR_RETURN(SceneManifest manifest, ManifestFromProto(response.manifest()));
  const std::string id = SceneIdOf(manifest);
  if (!request.scene_id().empty() && id != request.scene_id()) {
    return absl::DataLossError(absl::StrCat("tracker ", tracker, " sent a manifest hashing to ", id,
                                            " when asked for scene ", request.scene_id()));
  }
  if (id != response.scene_id()) {
    return absl::DataLossError(absl::StrCat("tracker ", tracker, " sent a manifest hashing to ", id,
                                            " for scene ", response.scene_id()));
  }
  return std::make_pair(id, std::move(manifest));
}

}  // namespace ibr
