#include "tracker/directory_errors.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/address.h"

namespace ibr::directory_errors {

absl::Status UnknownScene(const std::string& scene_id) {
  return absl::NotFoundError("no scene published with id " + ClipForMessage(scene_id));
}

absl::Status NameTaken(const std::string& name) {
  return absl::PermissionDeniedError(
      absl::StrCat("the scene name '", ClipForMessage(name), "' belongs to another publisher"));
}

absl::Status TrackerFull(size_t max_scenes) {
  return absl::ResourceExhaustedError(
      absl::StrFormat("the tracker holds its limit of %d scenes", max_scenes));
}

absl::Status QuotaFull(const std::string& owner, size_t max_scenes_per_identity) {
  return absl::ResourceExhaustedError(
      absl::StrFormat("'%s' has published its quota of %d scenes", owner, max_scenes_per_identity));
}

absl::Status AnnounceRate(const std::string& peer_id, double announces_per_second) {
  return absl::ResourceExhaustedError(absl::StrFormat(
      "announce from %s: more than %g announces a second", peer_id, announces_per_second));
}

absl::Status AnnounceUnknownScene(const std::string& peer_id, const std::string& scene_id) {
  return absl::NotFoundError(absl::StrCat(
      "announce from ", peer_id, ": no scene published with id ", ClipForMessage(scene_id)));
}

absl::Status AnnounceImageNotInScene(const std::string& peer_id, ImageId id,
                                     const std::string& scene_id) {
  return absl::InvalidArgumentError(absl::StrCat("announce from ", peer_id, ": image id ",
                                                 id.value(), " is not in scene ", scene_id));
}

absl::Status PeersFull(const std::string& scene_id, size_t max_peers_per_scene) {
  return absl::ResourceExhaustedError(
      absl::StrFormat("scene %s has its limit of %d live peers", scene_id, max_peers_per_scene));
}

absl::Status LocateTooMany(size_t asked, size_t images, const std::string& scene_id) {
  return absl::InvalidArgumentError(absl::StrFormat(
      "locate: %d image ids asked, more than the %d of scene %s", asked, images, scene_id));
}

absl::Status LocateImageNotInScene(ImageId id, const std::string& scene_id) {
  return absl::InvalidArgumentError(
      absl::StrCat("locate: image id ", id.value(), " is not in scene ", scene_id));
}

}  // namespace ibr::directory_errors
