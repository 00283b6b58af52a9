// scene.json: the manifest's protobuf JSON through ManifestFromJson (which
// validates), then what a valid one is used for: its canonical bytes, its id,
// and the proto a tracker receives, parsed back.
#include <glog/logging.h>

#include <cstddef>
#include <cstdint>

#include "ibr/v1/scene.pb.h"
#include "scene/manifest.h"
#include "scene/manifest_proto.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::string_view json(reinterpret_cast<const char*>(data), size);
  absl::StatusOr<ibr::SceneManifest> manifest = ibr::ManifestFromJson(json, "fuzz/scene.json");
  if (!manifest.ok()) return 0;
  CHECK(ibr::ValidateManifest(*manifest).ok());
  (void)ibr::SceneIdOf(*manifest);
  absl::StatusOr<ibr::SceneManifest> again =
      ibr::ManifestFromProto(ibr::ManifestToProto(*manifest));
  CHECK(again.ok()) << again.status();
  CHECK_EQ(ibr::SerializeManifest(*again), ibr::SerializeManifest(*manifest));
  absl::StatusOr<ibr::SceneManifest> reread =
      ibr::ManifestFromJson(ibr::ManifestToJson(*manifest), "fuzz/scene.json (rewritten)");
  CHECK(reread.ok()) << reread.status();
  return 0;
}
