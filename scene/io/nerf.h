#ifndef IBR_SCENE_IO_NERF_H_
#define IBR_SCENE_IO_NERF_H_

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "scene/io/dataset.h"
#include "scene/manifest.h"

namespace ibr {

// NeRF's transforms.json (Mildenhall et al. 2020; the Blender synthetic scenes,
// instant-ngp and nerfstudio captures): intrinsics from `camera_angle_x` (the
// horizontal field of view, radians; fy = fx) or `fl_x`, `fl_y`, `cx`, `cy`,
// `w`, `h`, at the top level or per frame (a frame's keys win); `frames[]` with
// `file_path` (relative to the file, with or without extension) and
// `transform_matrix`, camera-to-world in OpenGL camera axes (x right, y up,
// looking down -z). Ours: x right, y down, z forward, so world_from_cam =
// M[:3,:3] * diag(1, -1, -1), centre M[:3,3]. cx, cy are in our continuous
// pixel convention (nerfstudio's); without them the principal point is the
// image centre, where Blender renders it. `k1 k2 p1 p2` (OpenCV's radial and
// tangential terms, global or per frame) are undistorted as the COLMAP import
// does with an OPENCV camera, onto the pinhole camera with the same fx fy cx cy.

// The transform_matrix of a camera (tests and export).
Eigen::Matrix4d NerfTransformFromCamera(const Camera& camera);

struct ImportNerfOptions {
  // The folder holding transforms.json, or transforms_train.json with
  // transforms_val.json and transforms_test.json beside it.
  std::filesystem::path source;
  std::filesystem::path out;  // the scene directory to write
  std::string scene_name;     // default: the name of `out`
  // kStandard: the frames of transforms_test.json are the targets (a lone
  // transforms.json has no test split and is refused).
  DatasetSplit split = DatasetSplit::kNone;
  // The range of every view, scene units along the optical axis. Unset: the
  // transforms file's `near` and `far` keys; else, with `aabb_scale`, to the
  // farthest corner of instant-ngp's box; else, where the cameras converge on
  // one point (an object capture), half the nearest view's depth of it to 1.5
  // times the farthest's (the Blender scenes: 2,6, NeRF's own); else an error.
  std::optional<DepthRange> depth_range;
  // RGBA images are composited onto this colour (R, G, B) and written as PNG,
  // and their alpha kept as the reference's foreground mask (masks/, below
  // half opaque is background: MaskFromAlpha, scene/io/mask_io.h).
  std::array<uint8_t, 3> background = {255, 255, 255};
  bool force = false;  // replace an existing `out`
};

struct ImportNerfSummary {
  bool restored = false;                     // from an ibr export's sidecar (export_sidecar.h)
  std::vector<std::filesystem::path> files;  // the transforms files read
  int references = 0;
  int targets = 0;
  int composited = 0;            // RGBA images composited onto the background, masks kept
  int undistorted = 0;           // images remapped from k1 k2 p1 p2 distortion
  DepthRange depth_range;        // of every view (ImportNerfOptions.depth_range)
  std::string depth_range_from;  // where it came from, in words
};

// Imports a NeRF scene folder. Errors name the file, the frame index and the
// key ("transforms_train.json: frames[3]: no transform_matrix"); images that
// are missing or not of the size the file gives are named too. Writes nothing
// on failure.
absl::StatusOr<ImportNerfSummary> ImportNerf(const ImportNerfOptions& options);

}  // namespace ibr

#endif  // IBR_SCENE_IO_NERF_H_
