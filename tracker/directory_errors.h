#ifndef IBR_TRACKER_DIRECTORY_ERRORS_H_
#define IBR_TRACKER_DIRECTORY_ERRORS_H_

#include <cstddef>
#include <string>

#include "absl/status/status.h"
#include "common/ids.h"

// The refusals of a Directory, worded once for both stores (memory and
// Redis), so that a client sees the same message from either.
namespace ibr::directory_errors {

absl::Status UnknownScene(const std::string& scene_id);
absl::Status NameTaken(const std::string& name);
absl::Status TrackerFull(size_t max_scenes);
absl::Status QuotaFull(const std::string& owner, size_t max_scenes_per_identity);
absl::Status AnnounceRate(const std::string& peer_id, double announces_per_second);
absl::Status AnnounceUnknownScene(const std::string& peer_id, const std::string& scene_id);
absl::Status AnnounceImageNotInScene(const std::string& peer_id, ImageId id,
                                     const std::string& scene_id);
absl::Status PeersFull(const std::string& scene_id, size_t max_peers_per_scene);
absl::Status LocateTooMany(size_t asked, size_t images, const std::string& scene_id);
absl::Status LocateImageNotInScene(ImageId id, const std::string& scene_id);

}  // namespace ibr::directory_errors

#endif  // IBR_TRACKER_DIRECTORY_ERRORS_H_
