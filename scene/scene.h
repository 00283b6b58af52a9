#ifndef IBR_SCENE_SCENE_H_
#define IBR_SCENE_SCENE_H_

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/ids.h"
#include "scene/manifest.h"

namespace ibr {

// A scene directory: `scene.json` (the manifest), `images/`, where the
// scene ships depth, `depth/` (DepthMapName per image) and, where an import
// knew the images' foreground, `masks/` (MaskName per image). Loading it
// checks every image file, and every depth map and mask the manifest lists,
// by size, SHA-256 and header (format, pixel size against its camera) without
// decoding it, so the daemons that only move bytes need no image codec;
// decoding is scene/io's. A missing or corrupt image is an error (a warning
// with LoadSceneOptions::skip_unusable_images); a missing or corrupt depth
// map is a warning: its image stays usable, with depth searched; so is a
// missing or corrupt mask: its image stays usable, with no pixel known to be
// background.

inline constexpr char kManifestFileName[] = "scene.json";
inline constexpr char kImagesDirName[] = "images";
inline constexpr char kDepthDirName[] = "depth";
inline constexpr char kMasksDirName[] = "masks";

struct LoadSceneOptions {
  // Fail when an image of the manifest has no file. Off for a peer's shard,
  // which holds only some of the images.
  bool require_all_images = true;
  // Read every present image and depth map and check its byte size, SHA-256
  // and header. Off: only check that the file exists.
  bool verify_images = true;
  // With verify_images: an image that fails its checks is left out of
  // `present` with a warning (that reference is unusable; the rest of the
  // scene is) instead of failing the load. For the commands that show or
  // render a scene; those that write one (shard, export) keep it an error.
  bool skip_unusable_images = false;
};

struct Scene {
  std::filesystem::path dir;
  SceneManifest manifest;
  std::vector<ImageId> present;  // images whose file exists, ascending id
  // Present images whose listed depth map is there too (and checked, with
  // verify_images), ascending id.
  std::vector<ImageId> depth_present;
  // Present images whose listed mask is there too (and checked, with
  // verify_images), ascending id.
  std::vector<ImageId> mask_present;
  // What loading let pass: listed depth maps and masks missing or failing
  // their checks, and images left out by skip_unusable_images.
  std::vector<std::string> warnings;

  std::filesystem::path ImagePath(const ReferenceImage& image) const;
  std::filesystem::path DepthPath(const ReferenceImage& image) const;
  std::filesystem::path MaskPath(const ReferenceImage& image) const;
  bool HasDepth(ImageId id) const;  // in depth_present
  bool HasMask(ImageId id) const;   // in mask_present
};

// Loads and validates a scene directory. Errors name the file and the field.
absl::StatusOr<Scene> LoadScene(const std::filesystem::path& dir,
                                const LoadSceneOptions& options = {});

// Reads one image file of a scene and checks it against the manifest
// (CheckImageBytes); the error names the file and the manifest entry.
absl::StatusOr<std::string> ReadImageFile(const Scene& scene, const ReferenceImage& image);

// The same for the image's depth map (CheckDepthMapBytes).
absl::StatusOr<std::string> ReadDepthMapFile(const Scene& scene, const ReferenceImage& image);

// The same for the image's foreground mask (CheckMaskBytes).
absl::StatusOr<std::string> ReadMaskFile(const Scene& scene, const ReferenceImage& image);

// Validates the manifest and writes `dir/scene.json` atomically.
absl::Status WriteManifest(const std::filesystem::path& dir, const SceneManifest& manifest);

}  // namespace ibr

#endif  // IBR_SCENE_SCENE_H_
