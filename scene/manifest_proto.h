#ifndef IBR_SCENE_MANIFEST_PROTO_H_
#define IBR_SCENE_MANIFEST_PROTO_H_

#include "absl/status/statusor.h"
#include "ibr/v1/scene.pb.h"
#include "scene/manifest.h"

namespace ibr {

// The manifest as the ibr.v1 message, for the gRPC services (the rest of the
// code uses the plain types of scene/manifest.h).
v1::SceneManifest ManifestToProto(const SceneManifest& manifest);
// Converts and validates (ValidateManifest); errors name the field.
absl::StatusOr<SceneManifest> ManifestFromProto(const v1::SceneManifest& proto);

}  // namespace ibr

#endif  // IBR_SCENE_MANIFEST_PROTO_H_
