#ifndef IBR_RENDER_SCENE_DEPTH_H_
#define IBR_RENDER_SCENE_DEPTH_H_

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/ids.h"
#include "render/depth_fusion.h"
#include "render/reference_depth.h"
#include "scene/io/depth_io.h"

namespace ibr {

// `ibr scene depth`: every reference's depth map (render/reference_depth.h),
// written into the scene directory's depth/ (scene/io/depth_io.h) and listed
// in its manifest. Each map records the SHA-256 of what it was computed from
// (SceneDepthInputs): a run recomputes only the maps that are missing,
// corrupt, or whose inputs changed, unless forced. Deterministic: the same
// scene and options give the same bytes (the estimate has no random step and
// its parallel loops write disjoint pixels).

struct SceneDepthOptions {
  ReferenceDepthOptions depth;
  DepthFusionOptions fusion;
  bool force = false;  // recompute every map
  int jobs = 0;        // threads; 0: one per core
  // After each map computed: how many of `total` are done.
  std::function<void(int done, int total)> progress;
};

struct SceneDepthReport {
  int computed = 0;               // maps written
  int kept = 0;                   // up to date, left alone
  std::vector<ImageId> no_depth;  // no neighbour with parallax: no map
  double seconds_per_map = 0;     // of the computed ones, wall time
  double confident = 0;           // share of the computed maps' pixels with confidence > 0
  uint64_t bytes = 0;             // of all the scene's maps
};

// What a scene ships of a map (and so what viewers render from): only its
// confident depth, with its provenance, quantised as the depth file
// quantises it (scene/io/depth_io.h).
DepthMap ShippedDepthMap(const ReferenceDepth& map, const DepthRange& range);

// The staleness key of view `index`'s map: a SHA-256 over the method version,
// `options` (the estimate's and the fusion's), and the image bytes' SHA-256, camera, pose and depth range of the
// view and of each of `neighbours` (manifest indices), and the SHA-256 of
// the foreground mask of each that lists one (ComputeSceneDepth gives its
// background no depth, render/foreground_mask.h).
std::string SceneDepthInputs(const SceneManifest& manifest, int index,
                             const std::vector<int>& neighbours,
                             const SceneDepthOptions& options);

// Computes the missing and stale maps of the scene in `dir` and rewrites its
// manifest (atomically, last). Errors name the file or the option.
absl::StatusOr<SceneDepthReport> ComputeSceneDepth(const std::filesystem::path& dir,
                                                   const SceneDepthOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_SCENE_DEPTH_H_
