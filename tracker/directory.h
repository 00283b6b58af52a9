#ifndef IBR_TRACKER_DIRECTORY_H_
#define IBR_TRACKER_DIRECTORY_H_

#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/ids.h"

namespace ibr {

// The tracker's state, with no network: which scenes are published (their
// canonical manifest bytes) and which live peers hold which images. A peer's
// entry is a lease: it lives `lease_ttl` past its last announce, and goes at
// once when the peer leaves. Thread-safe. The gRPC service wraps it.

struct DirectorySettings {
  absl::Duration lease_ttl = absl::Seconds(10);         // a silent peer is gone after this
  absl::Duration announce_interval = absl::Seconds(3);  // what peers are told to keep
  size_t max_scenes = 64;                               // published scenes
  size_t max_manifest_bytes = 8 << 20;                  // per scene
  size_t max_peers_per_scene = 1024;                    // live leases per scene
  size_t max_address_bytes = 256;                       // per announce
  size_t max_peer_id_bytes = 128;                       // per announce
  // A scene with no live lease is dropped this long after its last one ended
  // (or after it was published, if no peer ever announced it).
  absl::Duration scene_ttl = absl::Minutes(10);
  // Per identity (the publisher's or announcer's): scenes it may own, and
  // announces per second it may make (a burst of twice that).
  size_t max_scenes_per_identity = 16;
  double announces_per_second = 20;
};

enum class PeerRole { kOrigin, kPeer, kViewer };

struct Announcement {
  std::string scene_id;
  std::string peer_id;
  std::string address;  // where its Peer service listens, host:port
  PeerRole role = PeerRole::kPeer;
  std::vector<ImageId> held;  // replaces what the peer announced before
  uint32_t load = 0;          // streams it is serving now
};

struct Holder {
  std::string peer_id;
  std::string address;
  PeerRole role = PeerRole::kPeer;
  uint32_t load = 0;
  absl::Time last_seen;
};

struct SceneListing {
  std::string scene_id;
  std::string name;
  size_t images = 0;
  size_t live_peers = 0;
};

class Directory {
 public:
  using Clock = std::function<absl::Time()>;
  explicit Directory(DirectorySettings settings = {}, Clock clock = absl::Now);

  const DirectorySettings& settings() const { return settings_; }

  // Publishes a scene: its canonical manifest bytes and the ids of its images;
  // returns the scene id, SHA-256 of the bytes. If `claimed_id` is not empty it
  // must equal that hash (FAILED_PRECONDITION otherwise: the manifest conflicts
  // with the id). Publishing the same manifest again is a no-op (and renews
  // the scene's TTL). A name belongs to the `owner` that first published it:
  // another owner's different manifest under that name is PERMISSION_DENIED
  // (dev mode publishes with the empty owner: no ownership among anonymous
  // publishers). RESOURCE_EXHAUSTED past max_scenes or the owner's quota.
  absl::StatusOr<std::string> Publish(const std::string& name, const std::string& manifest,
                                      const std::vector<ImageId>& image_ids,
                                      const std::string& claimed_id = "",
                                      const std::string& owner = "");

  // The manifest bytes of a published scene; NOT_FOUND otherwise.
  absl::StatusOr<std::string> GetManifest(const std::string& scene_id) const;

  // Records or renews a peer's lease and replaces its holdings. NOT_FOUND for
  // an unknown scene, INVALID_ARGUMENT for an image id not in the manifest or
  // an empty peer id, RESOURCE_EXHAUSTED past max_peers_per_scene or the
  // identity's announce rate. `identity`, for the rate quota: the
  // certificate's name under TLS; empty (dev mode) counts as the peer id.
  absl::Status Announce(const Announcement& announcement, const std::string& identity = "");

  // Drops a peer's lease at once. Unknown peers are ignored.
  void Leave(const std::string& scene_id, const std::string& peer_id);

  std::vector<SceneListing> ListScenes() const;

  // The live holders of each requested image (an image with none maps to an
  // empty list). NOT_FOUND for an unknown scene, INVALID_ARGUMENT for an id
  // not in the manifest.
  absl::StatusOr<std::map<ImageId, std::vector<Holder>>> Locate(
      const std::string& scene_id, const std::vector<ImageId>& image_ids) const;

 private:
  struct Lease {
    Holder holder;
    std::vector<ImageId> held;
  };
  struct SceneEntry {
    std::string name;
    std::string owner;
    absl::Time alive_until;  // published, or the end of its last lease
    std::string manifest;
    std::set<ImageId> image_ids;
    std::map<std::string, Lease> leases;  // by peer id
  };

  struct Bucket {
    double tokens = 0;
    absl::Time last;
  };

  bool Live(const Lease& lease, absl::Time now) const;
  bool Expired(const SceneEntry& scene, absl::Time now) const;
  // Expired, counting its leases (for readers, which do not update the entry).
  bool ExpiredNow(const SceneEntry& scene, absl::Time now) const;
  void ExpireScenes(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Takes one announce from `identity`'s bucket; false when it is empty.
  bool TakeAnnounceToken(const std::string& identity, absl::Time now)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);

  const DirectorySettings settings_;
  const Clock clock_;
  mutable absl::Mutex mutex_;
  std::map<std::string, SceneEntry> scenes_ ABSL_GUARDED_BY(mutex_);
  std::map<std::string, Bucket> announce_buckets_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace ibr

#endif  // IBR_TRACKER_DIRECTORY_H_
