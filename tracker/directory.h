#ifndef IBR_TRACKER_DIRECTORY_H_
#define IBR_TRACKER_DIRECTORY_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/ids.h"
#include "tracker/redis_tls.h"

namespace ibr {

// The tracker's state, with no network: which scenes are published (their
// canonical manifest bytes) and which live peers hold which images. A peer's
// entry is a lease: it lives `lease_ttl` past its last announce, and goes at
// once when the peer leaves. The gRPC service wraps it.
//
// One interface, two stores: MemoryDirectory (memory_directory.h, the
// default: nothing to start) and RedisDirectory (redis_directory.h: several
// trackers share one Redis). Both keep the same rules, checked by the same
// tests; time is always the tracker's injected clock.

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
  // The memory store only: where its published scenes (names, owners,
  // manifests) are kept across restarts (MemoryDirectory::Open); empty: not
  // kept.
  std::filesystem::path state_file;
  // The Redis store over TLS only (rediss://): the CA its certificate must
  // chain to and the tracker's own certificate, if Redis asks for one. The
  // tracker fills it from its --tls identity; IBR_REDIS_CA_FILE replaces the
  // CA (RedisDirectory::Open).
  RedisTls redis_tls;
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

// Thread-safe in both implementations. The checks that need no state
// (sizes, the scene id, addresses) are made here, once, for both stores; the
// store does the rest atomically, so two trackers on one store cannot both
// take a name, a quota slot or a lease slot.
class Directory {
 public:
  using Clock = std::function<absl::Time()>;
  Directory(DirectorySettings settings, Clock clock);
  virtual ~Directory() = default;
  Directory(const Directory&) = delete;
  Directory& operator=(const Directory&) = delete;

  const DirectorySettings& settings() const { return settings_; }

  // Publishes a scene: its canonical manifest bytes and the ids of its images;
  // returns the scene id, SHA-256 of the bytes. If `claimed_id` is not empty it
  // must equal that hash (FAILED_PRECONDITION otherwise: the manifest conflicts
  // with the id). Publishing the same manifest again is a no-op (and renews
  // the scene's TTL). A name belongs to the `owner` that first published it:
  // another owner's different manifest under that name is PERMISSION_DENIED
  // (dev mode publishes with the empty owner: no ownership among anonymous
  // publishers). RESOURCE_EXHAUSTED past max_scenes or the owner's quota.
  // Every call below may also fail with UNAVAILABLE when the store is down.
  absl::StatusOr<std::string> Publish(const std::string& name, const std::string& manifest,
                                      const std::vector<ImageId>& image_ids,
                                      const std::string& claimed_id = "",
                                      const std::string& owner = "");

  // The manifest bytes of a published scene; NOT_FOUND otherwise.
  virtual absl::StatusOr<std::string> GetManifest(const std::string& scene_id) const = 0;

  // Records or renews a peer's lease and replaces its holdings. NOT_FOUND for
  // an unknown scene, INVALID_ARGUMENT for an image id not in the manifest or
  // an empty peer id, RESOURCE_EXHAUSTED past max_peers_per_scene or the
  // identity's announce rate. `identity`, for the rate quota: the
  // certificate's name under TLS; empty (dev mode) counts as the peer id.
  absl::Status Announce(const Announcement& announcement, const std::string& identity = "");

  // Drops a peer's lease at once. Unknown peers are ignored.
  virtual absl::Status Leave(const std::string& scene_id, const std::string& peer_id) = 0;

  // The live scenes, by scene id.
  virtual absl::StatusOr<std::vector<SceneListing>> ListScenes() const = 0;

  // The live holders of each requested image (an image with none maps to an
  // empty list), each list by peer id. NOT_FOUND for an unknown scene,
  // INVALID_ARGUMENT for an id not in the manifest.
  virtual absl::StatusOr<std::map<ImageId, std::vector<Holder>>> Locate(
      const std::string& scene_id, const std::vector<ImageId>& image_ids) const = 0;

 protected:
  // Publish and Announce once the stateless checks passed: `id` is the
  // manifest's hash, `held` is sorted and unique, `identity` is not empty.
  virtual absl::StatusOr<std::string> PublishChecked(const std::string& id, const std::string& name,
                                                     const std::string& manifest,
                                                     const std::vector<ImageId>& image_ids,
                                                     const std::string& owner) = 0;
  virtual absl::Status AnnounceChecked(const Announcement& announcement,
                                       const std::string& identity) = 0;

  absl::Time Now() const { return clock_(); }

 private:
  const DirectorySettings settings_;
  const Clock clock_;
};

// The directory a `--store` names: "memory" (MemoryDirectory),
// "redis://[[USER]:PASSWORD@]HOST:PORT[/DB]" or "unix:///PATH/TO.sock"
// (RedisDirectory, which connects once here: UNAVAILABLE if it cannot).
// INVALID_ARGUMENT otherwise.
absl::StatusOr<std::unique_ptr<Directory>> OpenDirectory(const std::string& store,
                                                         DirectorySettings settings = {},
                                                         Directory::Clock clock = absl::Now);

// `store` as errors and logs show it: what a redis:// URL has before '@' (its
// password) as "***".
std::string ShownStore(const std::string& store);

}  // namespace ibr

#endif  // IBR_TRACKER_DIRECTORY_H_
