#ifndef IBR_SCENE_IO_COLMAP_H_
#define IBR_SCENE_IO_COLMAP_H_

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "scene/camera.h"
#include "scene/io/colmap_model.h"
#include "scene/io/dataset.h"
#include "scene/scene.h"

namespace ibr {

// COLMAP models (colmap_model.h) in and out, in either encoding
// (colmap_text.h, colmap_binary.h), found in a workspace and imported as a
// scene.

// The format of the model in `dir`: binary when it holds cameras.bin and
// images.bin (even if text files are there too: COLMAP writes binary by default
// and a text copy beside it is usually an older export), else text when it holds
// cameras.txt and images.txt. NOT_FOUND lists what was looked for.
absl::StatusOr<ColmapFormat> DetectColmapFormat(const std::filesystem::path& dir);

// Reads the model in `dir`, text (ReadColmapText) or binary (ReadColmapBinary)
// as DetectColmapFormat finds it. points3D is optional.
absl::StatusOr<ColmapModel> ReadColmapModel(const std::filesystem::path& dir);

// Writes the model into `dir` (created if needed) as cameras, images and
// points3D in `format` (WriteColmapText, WriteColmapBinary), each file
// atomically.
absl::Status WriteColmapModel(const std::filesystem::path& dir, const ColmapModel& model,
                              ColmapFormat format = ColmapFormat::kText);

// Where a COLMAP model and its images are in a folder a user points at.
struct ColmapWorkspace {
  std::filesystem::path model_dir;   // holds cameras.{bin,txt} and images.{bin,txt}
  std::filesystem::path images_dir;  // empty when not found
  std::vector<std::filesystem::path> images_looked_at;  // when not found
  ColmapFormat format = ColmapFormat::kText;
};

// Finds the model in `source`: `source` itself, or `source`/sparse/0,
// `source`/sparse, `source`/0 (the first that holds a model). The images are
// the first existing folder of `source`/images, and `images` beside the model
// folder or beside its parent (the workspace layout: W/images next to
// W/sparse/0). NOT_FOUND lists every folder looked at.
absl::StatusOr<ColmapWorkspace> FindColmapWorkspace(const std::filesystem::path& source);

// The pinhole intrinsics of a SIMPLE_PINHOLE or PINHOLE camera. A distorted
// model is refused (INVALID_ARGUMENT saying to import it, which undistorts).
absl::StatusOr<Intrinsics> PinholeIntrinsics(const ColmapCamera& camera);

// The calibrated pinhole camera of every image of a model, by image name, in
// ascending image id order. Used for target poses; distortion is refused.
absl::StatusOr<std::vector<std::pair<std::string, Camera>>> ColmapPinholeCameras(
    const ColmapModel& model);

// A COLMAP model (pinhole cameras, no 3D points) with a manifest's cameras and
// poses, so that a scene can be exported, and targets written.
ColmapModel ColmapModelFromManifest(const SceneManifest& manifest);

struct ImportColmapOptions {
  // A model folder (text or binary) or a workspace holding one, as
  // FindColmapWorkspace finds it.
  std::filesystem::path model_dir;
  // The images, by the names in the model; empty: found by FindColmapWorkspace.
  std::filesystem::path images_dir;
  std::filesystem::path out;  // the scene directory to write
  std::string scene_name;     // default: the name of `out`
  // For images that observe no 3D point, or all images when the model has no
  // points3D.txt. Without it such an import fails, naming this field.
  std::optional<DepthRange> fallback_depth_range;
  // Per-image depth range from the depths of its observed points: the
  // `depth_percentile` and 1 - `depth_percentile` quantiles, widened by the
  // factor (1 + depth_margin) on each side (near / f, far * f).
  double depth_percentile = 0.02;
  double depth_margin = 0.25;
  // kStandard: every 8th image in name order from the first is a target
  // (Mip-NeRF 360's and 3DGS's protocol), written as synth writes targets.
  DatasetSplit split = DatasetSplit::kNone;
  bool force = false;  // replace an existing `out`
};

struct ImportColmapSummary {
  bool restored = false;             // from an ibr export's sidecar (export_sidecar.h)
  std::filesystem::path model_dir;   // the model folder read
  std::filesystem::path images_dir;  // the images folder read
  ColmapFormat format = ColmapFormat::kText;
  int images = 0;               // references
  int targets = 0;              // held out (ImportColmapOptions.split)
  int undistorted = 0;          // images remapped from a distorted camera model
  int depth_from_points = 0;    // images whose depth range came from 3D points
  int depth_from_fallback = 0;  // images that took fallback_depth_range
};

// Imports a COLMAP model (text or binary) as a scene. Pinhole models are taken as they are
// and their image files copied byte for byte. Distorted models (SIMPLE_RADIAL,
// RADIAL, OPENCV) are undistorted with OpenCV onto a pinhole camera with the
// same focal length and principal point (pixels whose source falls outside the
// original image become black) and re-encoded in the original format. The
// scene is written to a temporary directory and renamed into place.
absl::StatusOr<ImportColmapSummary> ImportColmap(const ImportColmapOptions& options);

// Remaps an image of `camera` onto its pinhole camera (the same focal lengths
// and principal point; pixels whose source falls outside the image become
// black), as ImportColmap does; an image of a pinhole camera is returned as is.
cv::Mat UndistortColmapImage(const cv::Mat& image, const ColmapCamera& camera);

// COLMAP's distortion of normalized image coordinates (x/z, y/z) for a camera
// model; identity for the pinhole models. Exposed for tests.
Eigen::Vector2d ColmapDistortNormalized(const ColmapCamera& camera, const Eigen::Vector2d& xy);

}  // namespace ibr

#endif  // IBR_SCENE_IO_COLMAP_H_
