#ifndef IBR_SCENE_IO_COLMAP_H_
#define IBR_SCENE_IO_COLMAP_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/ids.h"
#include "scene/camera.h"
#include "scene/scene.h"

namespace ibr {

// COLMAP's text model format (cameras.txt, images.txt, points3D.txt), see
// https://colmap.github.io/format.html. COLMAP's pixel convention is ours: the
// centre of the top-left pixel is (0.5, 0.5), so coordinates pass unchanged.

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
  bool has_points3d = false;  // points3D.txt was present

  const ColmapCamera* FindCamera(CameraId id) const;
};

// Reads a text model from `dir`. points3D.txt is optional. Errors name the file
// and line: "DIR/images.txt:7: field 3 (QY) is not a number: 'abc'".
absl::StatusOr<ColmapModel> ReadColmapModel(const std::filesystem::path& dir);

// Writes cameras.txt, images.txt and points3D.txt into `dir` (created if
// needed), each file atomically.
absl::Status WriteColmapModel(const std::filesystem::path& dir, const ColmapModel& model);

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
  std::filesystem::path model_dir;   // cameras.txt, images.txt, points3D.txt
  std::filesystem::path images_dir;  // the images, by the names in images.txt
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
  bool force = false;  // replace an existing `out`
};

struct ImportColmapSummary {
  int images = 0;
  int undistorted = 0;            // images remapped from a distorted camera model
  int depth_from_points = 0;      // images whose depth range came from 3D points
  int depth_from_fallback = 0;    // images that took fallback_depth_range
};

// Imports a COLMAP text model as a scene. Pinhole models are taken as they are
// and their image files copied byte for byte. Distorted models (SIMPLE_RADIAL,
// RADIAL, OPENCV) are undistorted with OpenCV onto a pinhole camera with the
// same focal length and principal point (pixels whose source falls outside the
// original image become black) and re-encoded in the original format. The
// scene is written to a temporary directory and renamed into place.
absl::StatusOr<ImportColmapSummary> ImportColmap(const ImportColmapOptions& options);

// COLMAP's distortion of normalized image coordinates (x/z, y/z) for a camera
// model; identity for the pinhole models. Exposed for tests.
Eigen::Vector2d ColmapDistortNormalized(const ColmapCamera& camera, const Eigen::Vector2d& xy);

}  // namespace ibr

#endif  // IBR_SCENE_IO_COLMAP_H_
