#ifndef IBR_PEER_TRACKER_CLIENT_H_
#define IBR_PEER_TRACKER_CLIENT_H_

#include <string>
#include <utility>

#include "absl/status/statusor.h"
#include "scene/scene.h"

namespace ibr {

// A scene's id and manifest from the tracker, by id (64 hex digits, or a
// prefix of them that only one scene's id at the tracker starts with) or
// (scene_id empty) by name; the manifest is validated and checked against the id (DATA_LOSS if it
// does not hash to it), so a viewer trusts the tracker for nothing.
// `tracker`: host:port, or several comma-separated (TrackerSet: failover).
absl::StatusOr<std::pair<std::string, SceneManifest>> GetSceneFromTracker(
    const std::string& tracker, const std::string& scene_id, const std::string& scene_name);

}  // namespace ibr

#endif  // IBR_PEER_TRACKER_CLIENT_H_
