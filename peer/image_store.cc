#include "peer/image_store.h"

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/image_header.h"

namespace ibr {

absl::StatusOr<std::unique_ptr<ImageStore>> ImageStore::Open(const std::filesystem::path& dir,
                                                             bool require_all) {
  LoadSceneOptions options;
  options.require_all_images = require_all;
  options.verify_images = false;  // checked below, on the bytes that will be served
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(dir, options));
  auto store = std::make_unique<ImageStore>(scene.manifest);
  for (ImageId id : scene.present) {
    const ReferenceImage& image = *scene.manifest.FindImage(id);
    IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(scene.ImagePath(image)));
    IBR_RETURN_IF_ERROR(
        Annotate(store->Add(id, std::make_shared<const std::string>(std::move(bytes))),
                 scene.ImagePath(image).string()));
  }
  for (const std::string& warning : scene.warnings) LOG(WARNING) << warning;
  for (ImageId id : scene.depth_present) {
    const ReferenceImage& image = *scene.manifest.FindImage(id);
    absl::StatusOr<std::string> bytes = ReadFile(scene.DepthPath(image));
    absl::Status added = bytes.status();
    if (bytes.ok())
      added = store->AddDepth(id, std::make_shared<const std::string>(*std::move(bytes)));
    LOG_IF(WARNING, !added.ok()) << scene.DepthPath(image).string() << ": " << added.message()
                                 << "; image " << id << " is served without its depth map";
  }
  return store;
}

ImageStore::ImageStore(SceneManifest manifest)
    : manifest_(std::move(manifest)), scene_id_(SceneIdOf(manifest_)) {}

std::shared_ptr<const std::string> ImageStore::Get(ImageId id) const {
  absl::MutexLock lock(&mutex_);
  auto it = images_.find(id);
  return it == images_.end() ? nullptr : it->second;
}

absl::Status ImageStore::Add(ImageId id, std::shared_ptr<const std::string> bytes) {
  const ReferenceImage* image = manifest_.FindImage(id);
  if (image == nullptr) {
    return absl::NotFoundError(absl::StrCat("image id ", id.value(), " is not in the manifest"));
  }
  IBR_RETURN_IF_ERROR(CheckImageBytes(manifest_, *image, *bytes,
                                      ManifestImageLabel(image - manifest_.images.data(), *image)));
  absl::MutexLock lock(&mutex_);
  images_[id] = std::move(bytes);
  return absl::OkStatus();
}

std::shared_ptr<const std::string> ImageStore::GetDepth(ImageId id) const {
  absl::MutexLock lock(&mutex_);
  auto it = depth_.find(id);
  return it == depth_.end() ? nullptr : it->second;
}

absl::Status ImageStore::AddDepth(ImageId id, std::shared_ptr<const std::string> bytes) {
  const ReferenceImage* image = manifest_.FindImage(id);
  if (image == nullptr) {
    return absl::NotFoundError(absl::StrCat("image id ", id.value(), " is not in the manifest"));
  }
  IBR_RETURN_IF_ERROR(CheckDepthMapBytes(
      manifest_, *image, *bytes, ManifestImageLabel(image - manifest_.images.data(), *image)));
  absl::MutexLock lock(&mutex_);
  depth_[id] = std::move(bytes);
  return absl::OkStatus();
}

void ImageStore::Remove(ImageId id) {
  absl::MutexLock lock(&mutex_);
  images_.erase(id);
  depth_.erase(id);
}

std::vector<ImageId> ImageStore::Held() const {
  absl::MutexLock lock(&mutex_);
  std::vector<ImageId> ids;
  for (const auto& [id, bytes] : images_) ids.push_back(id);
  return ids;
}

std::vector<ImageId> ImageStore::HeldDepth() const {
  absl::MutexLock lock(&mutex_);
  std::vector<ImageId> ids;
  for (const auto& [id, bytes] : depth_) ids.push_back(id);
  return ids;
}

}  // namespace ibr
