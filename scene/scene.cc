#include "scene/scene.h"

#include <algorithm>

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/image_header.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

// A file of a reference (its image, depth map or mask) in messages: its path
// and its manifest entry.
std::string FileLabel(const fs::path& path, size_t index, const ReferenceImage& image) {
  return absl::StrCat(path.string(), " (", kManifestFileName, " ", ManifestImageLabel(index, image),
                      ")");
}

// The bytes of `path`, checked by `check` against the manifest entry.
using BytesCheck = absl::Status (*)(const SceneManifest&, const ReferenceImage&,
                                    absl::string_view, absl::string_view);
absl::StatusOr<std::string> ReadAndCheckFile(const Scene& scene, const fs::path& path,
                                             size_t index, const ReferenceImage& image,
                                             BytesCheck check) {
  const std::string label = FileLabel(path, index, image);
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return Annotate(bytes.status(), label + ": cannot read the file");
  IBR_RETURN_IF_ERROR(check(scene.manifest, image, *bytes, label));
  return bytes;
}

absl::StatusOr<std::string> ReadAndCheck(const Scene& scene, size_t index,
                                         const ReferenceImage& image) {
  return ReadAndCheckFile(scene, scene.ImagePath(image), index, image, CheckImageBytes);
}

absl::StatusOr<std::string> ReadAndCheckDepth(const Scene& scene, size_t index,
                                              const ReferenceImage& image) {
  return ReadAndCheckFile(scene, scene.DepthPath(image), index, image, CheckDepthMapBytes);
}

absl::StatusOr<std::string> ReadAndCheckMask(const Scene& scene, size_t index,
                                             const ReferenceImage& image) {
  return ReadAndCheckFile(scene, scene.MaskPath(image), index, image, CheckMaskBytes);
}

// Whether the listed mask of a present image may be used; a warning in
// `scene` where it may not.
bool MaskUsable(Scene& scene, size_t index, const ReferenceImage& image, bool verify) {
  std::error_code ec;
  if (!fs::exists(scene.MaskPath(image), ec)) {
    scene.warnings.push_back(absl::StrCat(FileLabel(scene.MaskPath(image), index, image),
                                          ": mask is missing; no pixel of it is known background"));
    return false;
  }
  if (!verify) return true;
  if (absl::Status s = ReadAndCheckMask(scene, index, image).status(); !s.ok()) {
    scene.warnings.push_back(
        absl::StrCat(s.message(), "; the mask is not used, no pixel of it is known background"));
    return false;
  }
  return true;
}

size_t IndexOf(const Scene& scene, const ReferenceImage& image) {
  const size_t index = static_cast<size_t>(&image - scene.manifest.images.data());
  CHECK_LT(index, scene.manifest.images.size()) << "image not of this scene";
  return index;
}

}  // namespace

fs::path Scene::ImagePath(const ReferenceImage& image) const {
  return dir / kImagesDirName / image.name;
}

fs::path Scene::DepthPath(const ReferenceImage& image) const {
  return dir / kDepthDirName / DepthMapName(image.id);
}

fs::path Scene::MaskPath(const ReferenceImage& image) const {
  return dir / kMasksDirName / MaskName(image.id);
}

bool Scene::HasDepth(ImageId id) const {
  return std::binary_search(depth_present.begin(), depth_present.end(), id);
}

bool Scene::HasMask(ImageId id) const {
  return std::binary_search(mask_present.begin(), mask_present.end(), id);
}

absl::StatusOr<Scene> LoadScene(const fs::path& dir, const LoadSceneOptions& options) {
  Scene scene;
  scene.dir = dir;
  const fs::path manifest_path = dir / kManifestFileName;
  absl::StatusOr<std::string> json = ReadFile(manifest_path);
  if (!json.ok()) {
    return absl::Status(json.status().code(), absl::StrCat(manifest_path.string(),
                                                           ": cannot read the scene manifest (is ",
                                                           dir.string(), " a scene directory?)"));
  }
  IBR_ASSIGN_OR_RETURN(scene.manifest, ManifestFromJson(*json, manifest_path.string()));
  for (size_t i = 0; i < scene.manifest.images.size(); ++i) {
    const ReferenceImage& image = scene.manifest.images[i];
    std::error_code ec;
    if (!fs::exists(scene.ImagePath(image), ec)) {
      if (options.require_all_images) {
        return absl::NotFoundError(
            absl::StrCat(FileLabel(scene.ImagePath(image), i, image), ": file is missing"));
      }
      continue;
    }
    if (options.verify_images) {
      if (absl::Status s = ReadAndCheck(scene, i, image).status(); !s.ok()) {
        if (!options.skip_unusable_images) return s;
        scene.warnings.push_back(absl::StrCat(s.message(), "; the image is not used"));
        continue;
      }
    }
    scene.present.push_back(image.id);
    if (image.mask.has_value() && MaskUsable(scene, i, image, options.verify_images)) {
      scene.mask_present.push_back(image.id);
    }
    if (!image.depth.has_value()) continue;
    if (!fs::exists(scene.DepthPath(image), ec)) {
      scene.warnings.push_back(absl::StrCat(FileLabel(scene.DepthPath(image), i, image),
                                            ": depth map is missing; its depth will be searched"));
      continue;
    }
    if (options.verify_images) {
      if (absl::Status s = ReadAndCheckDepth(scene, i, image).status(); !s.ok()) {
        scene.warnings.push_back(
            absl::StrCat(s.message(), "; the depth map is not used, its depth will be searched"));
        continue;
      }
    }
    scene.depth_present.push_back(image.id);
  }
  return scene;
}

absl::StatusOr<std::string> ReadImageFile(const Scene& scene, const ReferenceImage& image) {
  return ReadAndCheck(scene, IndexOf(scene, image), image);
}

absl::StatusOr<std::string> ReadDepthMapFile(const Scene& scene, const ReferenceImage& image) {
  return ReadAndCheckDepth(scene, IndexOf(scene, image), image);
}

absl::StatusOr<std::string> ReadMaskFile(const Scene& scene, const ReferenceImage& image) {
  return ReadAndCheckMask(scene, IndexOf(scene, image), image);
}

absl::Status WriteManifest(const fs::path& dir, const SceneManifest& manifest) {
  IBR_RETURN_IF_ERROR(
      Annotate(ValidateManifest(manifest), "refusing to write an invalid manifest"));
  return WriteFileAtomic(dir / kManifestFileName, ManifestToJson(manifest));
}

}  // namespace ibr
