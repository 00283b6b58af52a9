#include "peer/tracker_client.h"

#include "absl/strings/str_cat.h"
#include "proto/rpc.h"
#include "common/status.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "scene/manifest_proto.h"

namespace ibr {

absl::StatusOr<std::pair<std::string, SceneManifest>> GetSceneFromTracker(
    const std::string& tracker, const std::string& scene_id, const std::string& scene_name) {
  auto stub = v1::Tracker::NewStub(MakeChannel(tracker));
  v1::GetSceneRequest request;
  if (!scene_id.empty()) {
    request.set_scene_id(scene_id);
  } else {
    request.set_name(scene_name);
  }
  v1::GetSceneResponse response;
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
  if (grpc::Status status = stub->GetScene(&context, request, &response); !status.ok()) {
    return Annotate(FromGrpc(status), absl::StrCat("tracker ", tracker));
  }
  IBR_ASSIGN_OR_RETURN(SceneManifest manifest, ManifestFromProto(response.manifest()));
  const std::string id = SceneIdOf(manifest);
  if (id != response.scene_id()) {
    return absl::DataLossError(absl::StrCat("tracker ", tracker, " sent a manifest hashing to ",
                                            id, " for scene ", response.scene_id()));
  }
  return std::make_pair(id, std::move(manifest));
}

}  // namespace ibr
