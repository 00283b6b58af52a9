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
  // Where positive, each map is estimated, checked, fused and completed on
  // the images scaled so that their longer side is at most this many pixels,
  // then brought to the image's size (nearest pixel): about the square of the
  // scale faster, with a coarser map.
  int max_size = 0;
  // After each map computed: how many of `total` are done.
  std::function<void(int done, int total)> progress;
};

// How one computed map came out.
struct ReferenceDepthSummary {
  ImageId id;
  std::string name;
  int neighbours = 0;  // views it was matched against
  // Shares of its pixels, known background (no surface) apart: with a depth
  // (dense: estimated, fused or completed), and each of those; `textured`:
  // of all its pixels, those whose window has texture enough to match
  // (ReferenceDepthOptions::min_texture).
  double dense = 0, estimated = 0, fused = 0, completed = 0, textured = 0;
  // The median over its neighbours of the median forward-backward
  // reprojection error through their maps (MedianReprojectionError,
  // render/patch_match.h), pixels; negative where none could be measured.
  double reprojection_px = -1;
  // Where it is under kMinDenseShare dense: its likely cause (SparseDepthCause).
  std::string warning;
};

// A map less dense than this is reported with its likely cause.
inline constexpr double kMinDenseShare = 0.5;

struct SceneDepthReport {
  int computed = 0;               // maps written
  int kept = 0;                   // up to date, left alone
  std::vector<ImageId> no_depth;  // no neighbour with parallax: no map
  double seconds_per_map = 0;     // of the computed ones, wall time
  double confident = 0;           // share of the computed maps' pixels with confidence > 0
  uint64_t bytes = 0;             // of all the scene's maps
  std::vector<ReferenceDepthSummary> maps;  // the computed ones, in manifest order
};

// The likely cause of a sparse map, in words for its user, from what was
// measured of it: too few neighbours, a calibration error (reprojection over
// 1.5 px), too little texture, or else neighbours that disagree.
std::string SparseDepthCause(const ReferenceDepthSummary& summary);

// What a scene ships of a map (and so what viewers render from): only its
// confident depth, with its provenance, quantised as the depth file
// quantises it (scene/io/depth_io.h).
DepthMap ShippedDepthMap(const ReferenceDepth& map, const DepthRange& range);

// The staleness key of view `index`'s map: a SHA-256 over the method version,
// `options` (the estimate's and the fusion's), and the image bytes' SHA-256,
// camera, pose and depth range of the view and of each of `neighbours`
// (manifest indices), and the SHA-256 of the foreground mask of each that
// `manifest` lists one for (ComputeSceneDepth passes a manifest without the
// masks it could not use, and gives a mask's background no depth,
// render/foreground_mask.h). The views that have `index` as a neighbour,
// which fusion also draws from, are not in it.
std::string SceneDepthInputs(const SceneManifest& manifest, int index,
                             const std::vector<int>& neighbours,
                             const SceneDepthOptions& options);

// Computes the missing and stale maps of the scene in `dir` and rewrites its
// manifest (atomically, last). Errors name the file or the option.
absl::StatusOr<SceneDepthReport> ComputeSceneDepth(const std::filesystem::path& dir,
                                                   const SceneDepthOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_SCENE_DEPTH_H_
