// Each rpc of the tracker: the input's first byte picks the rpc, the rest is
// parsed as its request message and handed to the TrackerService method on
// an in-process object. The directory lives across inputs (as a tracker's
// does), seeded with the tiny scene, so that announces, lookups and leaves
// act on state; its limits bound what the inputs can grow it to.
#include <google/protobuf/stubs/logging.h>
#include <grpcpp/grpcpp.h>

#include <cstddef>
#include <cstdint>
#include <memory>

#include "ibr/v1/tracker.pb.h"
#include "scene/manifest.h"
#include "scene/manifest_proto.h"
#include "tests/fuzz/fuzz_support.h"
#include "tracker/memory_directory.h"
#include "tracker/tracker_service.h"

namespace ibr::fuzz {
namespace {

struct Tracker {
  Tracker() {
    // Invalid UTF-8 in a string field is an error protobuf logs on each
    // parse: the fuzzer meets it all the time.
    google::protobuf::SetLogHandler(nullptr);
    const SceneManifest manifest = WriteTinyScene(ScratchDir() / "scene", 3);
    std::vector<ImageId> ids;
    for (const ReferenceImage& image : manifest.images) ids.push_back(image.id);
    scene_id = *directory.Publish(manifest.name, SerializeManifest(manifest), ids);
    proto = ManifestToProto(manifest);
  }
  MemoryDirectory directory;
  TrackerService service{&directory};
  std::string scene_id;
  v1::SceneManifest proto;
};

template <typename Request, typename Response>
void Call(Tracker& tracker, absl::string_view bytes,
          grpc::Status (TrackerService::*method)(grpc::ServerContextBase*, const Request*,
                                                 Response*)) {
  Request request;
  if (!request.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) return;
  if constexpr (requires { request.scene_id(); }) {
    // Set only when it is the placeholder: GetScene's oneof keeps its name.
    if (request.scene_id() == kServedScene) request.set_scene_id(tracker.scene_id);
  }
  Response response;
  grpc::ServerContext context;
  (void)(tracker.service.*method)(&context, &request, &response);
}

}  // namespace
}  // namespace ibr::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ibr;
  using namespace ibr::fuzz;
  static Tracker* tracker = new Tracker;
  if (size == 0) return 0;
  const absl::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 6) {
    case 0:
      Call<v1::PublishSceneRequest, v1::PublishSceneResponse>(*tracker, bytes,
                                                              &TrackerService::PublishScene);
      break;
    case 1:
      Call<v1::GetSceneRequest, v1::GetSceneResponse>(*tracker, bytes, &TrackerService::GetScene);
      break;
    case 2:
      Call<v1::AnnounceRequest, v1::AnnounceResponse>(*tracker, bytes, &TrackerService::Announce);
      break;
    case 3:
      Call<v1::LeaveRequest, v1::LeaveResponse>(*tracker, bytes, &TrackerService::Leave);
      break;
    case 4:
      Call<v1::ListScenesRequest, v1::ListScenesResponse>(*tracker, bytes,
                                                          &TrackerService::ListScenes);
      break;
    case 5:
      Call<v1::LocateRequest, v1::LocateResponse>(*tracker, bytes, &TrackerService::Locate);
      break;
  }
  return 0;
}
