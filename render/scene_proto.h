#ifndef IBR_RENDER_SCENE_PROTO_H_
#define IBR_RENDER_SCENE_PROTO_H_

#include "absl/status/statusor.h"
#include "ibr/v1/scene.pb.h"
#include "render/scene.h"

namespace ibr {

// The manifest as the ibr.v1 message, for the gRPC services (the rest of the
// code uses the plain types of render/scene.h).
v1::SceneManifest ManifestToProto(const SceneManifest& manifest);
// Converts and validates (ValidateManifest); errors name the field.
absl::StatusOr<SceneManifest> ManifestFromProto(const v1::SceneManifest& proto);

}  // namespace ibr

#endif  // IBR_RENDER_SCENE_PROTO_H_
