#ifndef IBR_PEER_IMAGE_STORE_H_
#define IBR_PEER_IMAGE_STORE_H_

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "common/ids.h"
#include "scene/scene.h"

namespace ibr {

// The encoded image files a peer serves, and their depth maps where the scene
// has them, held in memory (a scene's references are tens of MB; serving from
// memory keeps the disk off the transfer path) and checked against the
// manifest: nothing unverified is ever served. Thread-safe.
class ImageStore {
 public:
  // Loads a scene directory or a shard of one: every present image is read and
  // added (Add's checks; the error names the file), and so is every listed
  // depth map of a present image that is there (one that fails its checks is
  // left out with a warning: the image is served without it). With
  // `require_all`, a missing image is an error (an origin holds the whole
  // scene).
  static absl::StatusOr<std::unique_ptr<ImageStore>> Open(const std::filesystem::path& dir,
                                                          bool require_all);
  // An empty store for a manifest (a viewer's cache).
  explicit ImageStore(SceneManifest manifest);

  const SceneManifest& manifest() const { return manifest_; }
  const std::string& scene_id() const { return scene_id_; }

  // The bytes of a held image, or nullptr.
  std::shared_ptr<const std::string> Get(ImageId id) const;
  // The bytes of a held image's depth map, or nullptr.
  std::shared_ptr<const std::string> GetDepth(ImageId id) const;
  // Adds an image after checking it against its manifest entry without a
  // decode (CheckImageBytes): DATA_LOSS for bytes whose size or SHA-256
  // differ, or that are no PNG or JPEG; INVALID_ARGUMENT for a header whose
  // format or pixel size disagrees with the entry and its camera (the
  // manifest itself is wrong); NOT_FOUND for an id not in the manifest. The
  // message names the image.
  absl::Status Add(ImageId id, std::shared_ptr<const std::string> bytes);
  // Adds an image's depth map, checked the same way (CheckDepthMapBytes;
  // NOT_FOUND also when the manifest lists no depth map for it).
  absl::Status AddDepth(ImageId id, std::shared_ptr<const std::string> bytes);
  void Remove(ImageId id);                 // the image and its depth map
  std::vector<ImageId> Held() const;       // ascending
  std::vector<ImageId> HeldDepth() const;  // images whose depth map is held, ascending

 private:
  const SceneManifest manifest_;
  const std::string scene_id_;
  mutable absl::Mutex mutex_;
  std::map<ImageId, std::shared_ptr<const std::string>> images_ ABSL_GUARDED_BY(mutex_);
  std::map<ImageId, std::shared_ptr<const std::string>> depth_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace ibr

#endif  // IBR_PEER_IMAGE_STORE_H_
