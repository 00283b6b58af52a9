#ifndef IBR_SCENE_IO_LLFF_H_
#define IBR_SCENE_IO_LLFF_H_

#include <array>
#include <filesystem>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "scene/io/dataset.h"
#include "scene/manifest.h"

namespace ibr {

// LLFF's poses_bounds.npy (Mildenhall et al. 2019, "Local Light Field Fusion";
// the forward-facing benchmark scenes): float64, shape (N, 17), row i for the
// i-th image in name order. A row is a 3x5 matrix, row-major, [R | C | hwf]:
// R's columns are the camera's down, right and backwards axes in world
// coordinates, C its centre, hwf = (image height, width, focal length in
// pixels); then the near and far depth bounds (along the optical axis). The
// principal point is the image centre. Ours: x right, y down, z forward, so
// world_from_cam = [right | down | -backwards] = [R1 | R0 | -R2].

inline constexpr size_t kLlffColumns = 17;

// The row of a camera (its fx is LLFF's f; LLFF keeps one focal length and
// puts the principal point at the centre) and its depth range.
std::array<double, kLlffColumns> LlffRowFromCamera(const Camera& camera, const DepthRange& bounds);

struct LlffView {
  Camera camera;  // at the size of the image it is used with
  DepthRange bounds;
};

// The camera and bounds of a row, its intrinsics scaled from the row's H, W to
// an image of `width` x `height` pixels (a downsampled images_4 / images_8).
// INVALID_ARGUMENT names the field: a value not finite, H, W or f not
// positive, a rotation that is not a rotation (tolerance 1e-4 on R^T R = I),
// bounds not 0 < near < far, an image whose aspect ratio is not the row's.
absl::StatusOr<LlffView> LlffViewFromRow(const double* row, int width, int height);

struct ImportLlffOptions {
  std::filesystem::path source;  // the folder holding poses_bounds.npy
  // Empty: the first of SOURCE/images, images_4, images_8; with the standard
  // split, images_8 first (the protocol scores at an eighth of the size).
  std::filesystem::path images_dir;
  std::filesystem::path out;  // the scene directory to write
  std::string scene_name;     // default: the name of `out`
  // kStandard: every 8th image from the first is a target (NeRF's LLFF
  // protocol, `llffhold = 8`).
  DatasetSplit split = DatasetSplit::kNone;
  // Every view's depth range instead of its bounds in poses_bounds.npy.
  std::optional<DepthRange> depth_range;
  bool force = false;  // replace an existing `out`
};

struct ImportLlffSummary {
  bool restored = false;             // from an ibr export's sidecar (export_sidecar.h)
  std::filesystem::path images_dir;  // the images read
  double scale = 1;                  // image width / the rows' W
  int references = 0;
  int targets = 0;
};

// Imports an LLFF scene folder: the rows of poses_bounds.npy matched, in order,
// to the images (.jpg, .jpeg, .png in name order) of the images folder, copied
// byte for byte; depth ranges from the bounds. Writes nothing on failure.
absl::StatusOr<ImportLlffSummary> ImportLlff(const ImportLlffOptions& options);

}  // namespace ibr

#endif  // IBR_SCENE_IO_LLFF_H_
