#ifndef IBR_SCENE_IO_COLMAP_H_
#define IBR_SCENE_IO_COLMAP_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/ids.h"
#include "scene/camera.h"
#include "scene/io/dataset.h"
#include "scene/scene.h"

namespace ibr {

// COLMAP's model formats, see https://colmap.github.io/format.html: text
// (cameras.txt, images.txt, points3D.txt) and binary (cameras.bin, images.bin,
// points3D.bin: little-endian, COLMAP's default output). COLMAP's pixel
// convention is ours: the centre of the top-left pixel is (0.5, 0.5), so
// coordinates pass unchanged.

enum class ColmapFormat { kText, kBinary };

enum class ColmapCameraModel { kSimplePinhole, kPinhole, kSimpleRadial, kRadial, kOpenCv };

struct ColmapCamera {
  CameraId id;
  ColmapCameraModel model = ColmapCameraModel::kPinhole;
  int width = 0;
  int height = 0;
  // In COLMAP's order: SIMPLE_PINHOLE f cx cy; PINHOLE fx fy cx cy;
  // SIMPLE_RADIAL f cx cy k; RADIAL f cx cy k1 k2; OPENCV fx fy cx cy k1 k2 p1 p2.
  std::vector<double> params;
};

inline constexpr int64_t kNoPoint3D = -1;

struct ColmapObservation {
  Eigen::Vector2d xy;                 // pixels, COLMAP convention
  int64_t point3d_id = kNoPoint3D;    // kNoPoint3D when not triangulated
};

struct ColmapImage {
  ImageId id;
  Rigid3d cam_from_world;  // normalized quaternion
  CameraId camera_id;
  std::string name;
  std::vector<ColmapObservation> points2d;
};

struct ColmapPoint3D {
  Eigen::Vector3d xyz;
};

struct ColmapModel {
  std::vector<ColmapCamera> cameras;  // file order
  std::vector<ColmapImage> images;    // ascending id
  std::map<int64_t, ColmapPoint3D> points3d;
  bool has_points3d = false;  // points3D.txt / points3D.bin was present
  ColmapFormat format = ColmapFormat::kText;  // what ReadColmapModel read

  // "images.txt" or "images.bin", as `format` names its files.
  std::string FileName(absl::string_view stem) const;

  const ColmapCamera* FindCamera(CameraId id) const;
};

// The format of the model in `dir`: binary when it holds cameras.bin and
// images.bin (even if text files are there too: COLMAP writes binary by default
// and a text copy beside it is usually an older export), else text when it holds
// cameras.txt and images.txt. NOT_FOUND lists what was looked for.
absl::StatusOr<ColmapFormat> DetectColmapFormat(const std::filesystem::path& dir);

// Reads the model in `dir`, text or binary (DetectColmapFormat). points3D is
// optional. Text errors name the file and line: "DIR/images.txt:7: field 3 (QY)
// is not a finite number: 'abc'"; binary errors the file, record and field:
// "DIR/images.bin: image 2 (byte 170): field TX: file ends ...". A count is
// checked against the bytes left before anything is allocated for it.
absl::StatusOr<ColmapModel> ReadColmapModel(const std::filesystem::path& dir);

// Writes the model into `dir` (created if needed) as cameras, images and
// points3D in `format`, each file atomically. Image names must not contain
// whitespace in the text format.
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
  std::filesystem::path out;         // the scene directory to write
  std::string scene_name;            // default: the name of `out`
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
  std::filesystem::path model_dir;   // the model folder read
  std::filesystem::path images_dir;  // the images folder read
  ColmapFormat format = ColmapFormat::kText;
  int images = 0;   // references
  int targets = 0;  // held out (ImportColmapOptions.split)
  int undistorted = 0;            // images remapped from a distorted camera model
  int depth_from_points = 0;      // images whose depth range came from 3D points
  int depth_from_fallback = 0;    // images that took fallback_depth_range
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
