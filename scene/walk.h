#ifndef IBR_SCENE_WALK_H_
#define IBR_SCENE_WALK_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

// Camera paths generated over a scene's references:
// - "seed": the thesis's walk, along the reference cameras in id order, each
//   pose interpolated between neighbours (position linearly, rotation slerp);
// - "orbit": a circle through the references' mean distance around the point
//   they look at, looking at it;
// - "random": a random walk in the references' plane, heading jittered, kept
//   within their bounding box grown by one baseline (seeded).
absl::StatusOr<std::vector<Rigid3d>> MakeWalk(const SceneManifest& manifest,
                                              const std::string& kind, int frames, uint64_t seed);

}  // namespace ibr

#endif  // IBR_SCENE_WALK_H_
