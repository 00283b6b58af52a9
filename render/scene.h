#ifndef IBR_RENDER_SCENE_H_
#define IBR_RENDER_SCENE_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "absl/status/statusor.h"
#include "common/ids.h"
#include "render/camera.h"

namespace ibr {

// The scene model: the manifest of reference images and their calibration, in
// plain C++ types. On disk a scene is a directory with `scene.json` (the
// ibr.v1.SceneManifest in protobuf JSON, see proto/ibr/v1/scene.proto) and
// `images/`. The protobuf types stay inside scene.cc.

inline constexpr char kManifestFileName[] = "scene.json";
inline constexpr char kImagesDirName[] = "images";

enum class ImageEncoding { kPng, kJpeg };

// Depths along the optical axis (camera z), scene units. Valid: 0 < near < far < inf.
struct DepthRange {
  double near = 0;
  double far = 0;
  bool operator==(const DepthRange&) const = default;
};

struct SceneCamera {
  CameraId id;
  Intrinsics intrinsics;
};

struct ReferenceImage {
  ImageId id;
  std::string name;  // relative to images/
  CameraId camera_id;
  Rigid3d cam_from_world;
  DepthRange depth_range;
  ImageEncoding encoding = ImageEncoding::kPng;
  uint64_t byte_size = 0;  // bytes of the encoded file
  std::string sha256;      // of the encoded file, lower-case hex
};

struct SceneManifest {
  std::string name;
  std::vector<SceneCamera> cameras;
  std::vector<ReferenceImage> images;  // ascending id
  DepthRange depth_range;              // union of the images' ranges

  // nullptr when there is no such camera / image.
  const SceneCamera* FindCamera(CameraId id) const;
  const ReferenceImage* FindImage(ImageId id) const;
  // The calibrated camera of an image of a validated manifest.
  Camera CameraOf(const ReferenceImage& image) const;
};

// Checks everything about a manifest that needs no image file: unique ids and
// names, safe names, known camera ids, positive finite focal lengths and sizes,
// finite unit quaternions (to 1e-6), finite translations, valid depth ranges.
// The error names the field, e.g. "images[3] (id 4, 'r003.png').pose: ...".
absl::Status ValidateManifest(const SceneManifest& manifest);

// Sets manifest.depth_range to the union of the images' ranges.
void UpdateSceneDepthRange(SceneManifest& manifest);

// Protobuf JSON text of the manifest (snake_case field names), and back. Parsing
// validates; `source` (a file name) is put in front of any error.
std::string ManifestToJson(const SceneManifest& manifest);
absl::StatusOr<SceneManifest> ManifestFromJson(absl::string_view json, absl::string_view source);

// The canonical binary encoding of the manifest (deterministic protobuf
// serialization), and the scene id: its SHA-256 in hex. Anyone holding the id
// can verify the manifest, and through the manifest every image.
std::string SerializeManifest(const SceneManifest& manifest);
std::string SceneIdOf(const SceneManifest& manifest);

// Image encode/decode. Images are 8-bit, 3-channel BGR cv::Mat (OpenCV order).
absl::StatusOr<std::string> EncodeImage(const cv::Mat& bgr, ImageEncoding encoding);
absl::StatusOr<cv::Mat> DecodeImage(absl::string_view bytes, absl::string_view source);

struct LoadSceneOptions {
  // Fail when an image of the manifest has no file. Off for a peer's shard,
  // which holds only some of the images.
  bool require_all_images = true;
  // Read every present image: check byte size and SHA-256, decode it, check its
  // pixel size against its camera. Off: only check that the file exists.
  bool verify_images = true;
};

struct Scene {
  std::filesystem::path dir;
  SceneManifest manifest;
  std::vector<ImageId> present;  // images whose file exists, ascending id

  std::filesystem::path ImagePath(const ReferenceImage& image) const;
};

// Loads and validates a scene directory. Errors name the file and the field.
absl::StatusOr<Scene> LoadScene(const std::filesystem::path& dir,
                                const LoadSceneOptions& options = {});

// Reads, verifies (size, SHA-256, pixel size) and decodes one image of a scene.
absl::StatusOr<cv::Mat> LoadImage(const Scene& scene, const ReferenceImage& image);

// Encodes `bgr` into `images_dir / image.name` and fills in image.byte_size,
// image.sha256 and image.encoding (from the name's extension: .png or .jpg).
absl::Status WriteReferenceImage(const std::filesystem::path& images_dir,
                                 const cv::Mat& bgr, ReferenceImage& image);

// Validates the manifest and writes `dir/scene.json` atomically.
absl::Status WriteManifest(const std::filesystem::path& dir, const SceneManifest& manifest);

}  // namespace ibr

#endif  // IBR_RENDER_SCENE_H_
