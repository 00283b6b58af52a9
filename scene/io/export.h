#ifndef IBR_SCENE_IO_EXPORT_H_
#define IBR_SCENE_IO_EXPORT_H_

#include <filesystem>

#include "absl/status/statusor.h"

namespace ibr {

// The formats a scene is exported to, so that other tools (COLMAP, NeRF and
// 3DGS trainers) can work on the same scene.
enum class ExportFormat { kColmapText, kColmapBinary, kNerf, kLlff };

struct ExportOptions {
  std::filesystem::path scene;  // the scene directory to export
  std::filesystem::path out;    // the dataset folder to write
  ExportFormat format = ExportFormat::kColmapBinary;
  bool force = false;  // replace an existing `out`
};

struct ExportSummary {
  int references = 0;
  int targets = 0;  // the scene's targets/ exported (NeRF's test split, else the sidecar's)
};

// Writes the scene in the layout `ibr scene import` reads back with the same
// poses and intrinsics (the images are copied byte for byte):
//   colmap-text/-bin  OUT/sparse/0/ (cameras, images, an empty points3D), OUT/images/
//   llff              OUT/poses_bounds.npy (rows in image name order, bounds = the
//                     depth ranges), OUT/images/; refused for a camera with fx != fy or
//                     its principal point off the centre, or a name with a folder
//   nerf              OUT/transforms_train.json (the references), transforms_test.json
//                     (SCENE/targets/, if any), per-frame fl_x fl_y cx cy w h, images
//                     beside them in train/ and test/; the scene's depth range as
//                     near, far
// and, in every format, OUT/ibr/ (export_sidecar.h): what the format cannot hold
// (per-image depth ranges, the depth maps and masks, ids, the targets where the
// format has no test split), from which an import of the export gives back the
// scene, scene id and all. Written to a temporary folder and renamed into place.
absl::StatusOr<ExportSummary> ExportScene(const ExportOptions& options);

}  // namespace ibr

#endif  // IBR_SCENE_IO_EXPORT_H_
