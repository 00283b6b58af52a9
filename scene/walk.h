#ifndef IBR_SCENE_WALK_H_
#define IBR_SCENE_WALK_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

// The kinds of camera path MakeWalk generates, for help texts.
inline constexpr char kWalkKinds[] = "seed, interpolate, orbit, spiral, walk";

// Camera paths generated over a scene's references (cam_from_world poses):
// - "seed": the thesis's walk, along the reference cameras in id order, each
//   pose interpolated linearly between neighbours (rotation slerp);
// - "interpolate": a smooth path through the references in id order (capture
//   order for imported scenes): a Catmull-Rom spline through the centres and
//   the rotations, frames evenly spaced along it;
// - "orbit": a circle around the point the references look at (the point
//   nearest their optical axes; where the axes are near parallel, as in a
//   forward-facing capture, the point at the scene's focus depth ahead of
//   their mean centre), at the references' mean height above it and mean
//   horizontal distance, starting at the first reference, looking at it;
// - "spiral": LLFF's forward-facing spiral: two turns around the mean pose,
//   the radii the 90th percentile of the centres' offsets from it on each
//   axis, every frame looking at the focus depth LLFF derives from the near
//   and far bounds;
// - "walk": a random walk in the references' plane, heading jittered, kept
//   within their bounding box grown by one baseline (seeded).
// "up" is the mean of the references' -y axes throughout.
absl::StatusOr<std::vector<Rigid3d>> MakeWalk(const SceneManifest& manifest,
                                              const std::string& kind, int frames, uint64_t seed);

}  // namespace ibr

#endif  // IBR_SCENE_WALK_H_
