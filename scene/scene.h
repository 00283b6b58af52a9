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

// A scene directory: `scene.json` (the manifest) and `images/`. Loading it
// checks every image file by size, SHA-256 and header (format, pixel size
// against its camera) without decoding it, so the daemons that only move
// bytes need no image codec; decoding is scene/io/image_io.h's.

inline constexpr char kManifestFileName[] = "scene.json";
inline constexpr char kImagesDirName[] = "images";

struct LoadSceneOptions {
  // Fail when an image of the manifest has no file. Off for a peer's shard,
  // which holds only some of the images.
  bool require_all_images = true;
  // Read every present image and check its byte size, SHA-256 and header.
  // Off: only check that the file exists.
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

// Reads one image file of a scene and checks it against the manifest
// (CheckImageBytes); the error names the file and the manifest entry.
absl::StatusOr<std::string> ReadImageFile(const Scene& scene, const ReferenceImage& image);

// Validates the manifest and writes `dir/scene.json` atomically.
absl::Status WriteManifest(const std::filesystem::path& dir, const SceneManifest& manifest);

}  // namespace ibr

#endif  // IBR_SCENE_SCENE_H_
