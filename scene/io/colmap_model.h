#ifndef IBR_SCENE_IO_COLMAP_MODEL_H_
#define IBR_SCENE_IO_COLMAP_MODEL_H_

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/ids.h"
#include "scene/camera.h"

namespace ibr {

// A COLMAP sparse model in memory, as https://colmap.github.io/format.html
// defines it, whatever the encoding it was read from: text (colmap_text.h)
// or binary (colmap_binary.h); colmap.h reads either and imports a model as
// a scene. COLMAP's pixel convention is ours: the centre of the top-left pixel
// is (0.5, 0.5), so coordinates pass unchanged.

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
  Eigen::Vector2d xy;               // pixels, COLMAP convention
  int64_t point3d_id = kNoPoint3D;  // kNoPoint3D when not triangulated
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
  bool has_points3d = false;                  // points3D.txt / points3D.bin was present
  ColmapFormat format = ColmapFormat::kText;  // the encoding it was read from

  // "images.txt" or "images.bin", as `format` names its files.
  std::string FileName(absl::string_view stem) const;

  const ColmapCamera* FindCamera(CameraId id) const;
};

// What the readers and writers know of each camera model.
struct ColmapCameraModelInfo {
  ColmapCameraModel model;
  const char* name;   // in cameras.txt, e.g. "SIMPLE_RADIAL"
  int32_t id;         // model_id in cameras.bin (COLMAP's colmap/sensor/models.h)
  size_t num_params;  // the length of ColmapCamera::params
  bool distorted;     // has distortion terms (not SIMPLE_PINHOLE or PINHOLE)
};

const ColmapCameraModelInfo& ColmapCameraModelInfoOf(ColmapCameraModel model);

// The model of a name in cameras.txt, or of a model_id in cameras.bin;
// nullptr for one that is not read.
const ColmapCameraModelInfo* FindColmapCameraModel(absl::string_view name);
const ColmapCameraModelInfo* FindColmapCameraModel(int32_t id);

// What the text and the binary reader share.

// The parsers of one encoding: each reads one file into a model whose format
// is `format` (which names the files in messages).
struct ColmapParsers {
  ColmapFormat format;
  absl::Status (*cameras)(const std::filesystem::path& file, ColmapModel& model);
  absl::Status (*images)(const std::filesystem::path& file, ColmapModel& model);  // cameras read
  absl::Status (*points3d)(const std::filesystem::path& file, ColmapModel& model);
};

// Reads the cameras, images and, when its file is there, points3D of the
// model in `dir` with `parsers`.
absl::StatusOr<ColmapModel> ReadColmapFiles(const std::filesystem::path& dir,
                                            const ColmapParsers& parsers);

// Checks of either encoding's fields. Each message says what is
// wrong; the reader puts the place (file and line, or file and record) in
// front.

// INVALID_ARGUMENT unless 0 < width, height <= 65536.
absl::Status CheckColmapImageSize(int64_t width, int64_t height);

// Adds `camera`, its params read, to `model`: its focal lengths must be
// positive and its id new.
absl::Status AddColmapCamera(ColmapCamera camera, ColmapModel& model);

// Checks an image's pose (a unit quaternion, which it then normalizes), its
// camera (already in `model`) and its id and name (not in `seen_ids` and
// `seen_names`, which it extends).
absl::Status CheckColmapImage(ColmapImage& image, const ColmapModel& model,
                              std::set<ImageId>& seen_ids, std::set<std::string>& seen_names);

// Puts `model.images` in ascending id order.
void SortColmapImages(ColmapModel& model);

}  // namespace ibr

#endif  // IBR_SCENE_IO_COLMAP_MODEL_H_
