#ifndef IBR_SCENE_MANIFEST_H_
#define IBR_SCENE_MANIFEST_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/ids.h"
#include "scene/camera.h"

namespace ibr {

// The scene model: the manifest of reference images and their calibration, in
// plain C++ types. On disk it is `scene.json`, the ibr.v1.SceneManifest in
// protobuf JSON (proto/ibr/v1/scene.proto); the protobuf types stay inside
// scene/manifest_proto.cc.

enum class ImageEncoding { kPng, kJpeg };

// Depths along the optical axis (camera z), scene units. Valid: 0 < near < far < inf.
struct DepthRange {
  double near = 0;
  double far = 0;
  bool operator==(const DepthRange&) const = default;
};

// How a depth map file is encoded (scene.proto's DepthEncoding,
// scene/io/depth_io.h).
enum class DepthEncoding {
  kInverse16Confidence8,             // RGB: no provenance (every depth is estimated)
  kInverse16Confidence8Provenance8,  // RGBA: alpha is the pixel's provenance
};

// A reference's depth map file, `depth/<image id>.png` (proto DepthMap).
struct DepthMapFile {
  uint64_t byte_size = 0;     // bytes of the file
  std::string sha256;         // of the file, lower-case hex
  std::string inputs_sha256;  // of what it was computed from: a change makes it stale
  DepthEncoding encoding = DepthEncoding::kInverse16Confidence8Provenance8;
  bool operator==(const DepthMapFile&) const = default;
};

// A reference's foreground mask file, `masks/<image id>.png` (proto
// ForegroundMask): 8-bit grey, 255 foreground, 0 background (scene/io/mask_io.h).
struct MaskFile {
  uint64_t byte_size = 0;  // bytes of the file
  std::string sha256;      // of the file, lower-case hex
  bool operator==(const MaskFile&) const = default;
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
  uint64_t byte_size = 0;             // bytes of the encoded file
  std::string sha256;                 // of the encoded file, lower-case hex
  std::optional<DepthMapFile> depth;  // none: viewers search depth per frame
  std::optional<MaskFile> mask;       // none: no pixel is known to be background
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

// The most pixels a camera of a manifest may have (8192 x 8192; a 64 MP image
// decodes to 192 MiB): a manifest cannot make a reader allocate more, and
// every decode refuses a header that claims more before it starts.
inline constexpr int64_t kMaxImagePixels = int64_t{1} << 26;

// Checks everything about a manifest that needs no image file: unique ids and
// names, safe names, known camera ids, positive finite focal lengths and sizes
// (at most kMaxImagePixels),
// finite unit quaternions (to 1e-6), finite translations, valid depth ranges.
// The error names the field, e.g. "images[3] (id 4, 'r003.png').pose: ...".
absl::Status ValidateManifest(const SceneManifest& manifest);

// "images[3] (id 4, 'r003.png')": how errors name an image of a manifest.
std::string ManifestImageLabel(size_t index, const ReferenceImage& image);

// The image a person names on the command line: by its file name under
// images/ ("ref_003.png"), by that name without its extension ("ref_003"), or,
// where no name matches, by its 0-based position in the manifest ("3"), which
// is how the built-in scenes number their files (image ids start at 1, as in
// COLMAP, and are no user's business). Its index in `images`; NOT_FOUND saying
// what was tried otherwise.
absl::StatusOr<size_t> FindImageByUserName(const SceneManifest& manifest, absl::string_view name);

// The depth map's file name of an image, relative to the scene's depth/.
std::string DepthMapName(ImageId id);

// The foreground mask's file name of an image, relative to the scene's masks/.
std::string MaskName(ImageId id);

// A name from a manifest or a model becomes a path under images/, so it must be
// relative, with '/' separators, no '.' or '..' component, no control
// character, and name a file (no trailing '/'). Every importer checks its
// model's names with this before it writes anything.
absl::Status ValidateImageName(const std::string& name);

// The encoding a file name's extension stands for: .jpg or .jpeg is JPEG,
// anything else PNG.
ImageEncoding EncodingFromName(absl::string_view name);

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
// Whether `s` is a SHA-256 as a manifest and a scene id write it: 64
// lowercase hex digits.
bool IsSha256Hex(absl::string_view s);

}  // namespace ibr

#endif  // IBR_SCENE_MANIFEST_H_
