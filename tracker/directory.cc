#include "tracker/directory.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/address.h"
#include "common/sha256.h"

namespace ibr {

Directory::Directory(DirectorySettings settings, Clock clock)
    : settings_(settings), clock_(std::move(clock)) {}

bool Directory::Live(const Lease& lease, absl::Time now) const {
  return now - lease.holder.last_seen <= settings_.lease_ttl;
}

bool Directory::Expired(const SceneEntry& scene, absl::Time now) const {
  return now - scene.alive_until > settings_.scene_ttl;
}

bool Directory::ExpiredNow(const SceneEntry& scene, absl::Time now) const {
  absl::Time alive_until = scene.alive_until;
  for (const auto& [peer_id, lease] : scene.leases) {
    alive_until = std::max(alive_until, lease.holder.last_seen + settings_.lease_ttl);
  }
  return now - alive_until > settings_.scene_ttl;
}

void Directory::ExpireScenes(absl::Time now) {
  for (auto it = scenes_.begin(); it != scenes_.end();) {
    SceneEntry& scene = it->second;
    for (const auto& [peer_id, lease] : scene.leases) {
      scene.alive_until = std::max(scene.alive_until, lease.holder.last_seen + settings_.lease_ttl);
    }
    it = Expired(scene, now) ? scenes_.erase(it) : std::next(it);
  }
  // Buckets refill in 2 s; an idle one is full, the same as none.
  std::erase_if(announce_buckets_,
                [&](const auto& entry) { return now - entry.second.last > absl::Seconds(2); });
}

bool Directory::TakeAnnounceToken(const std::string& identity, absl::Time now) {
  const double burst = 2 * settings_.announces_per_second;
  auto [it, inserted] = announce_buckets_.try_emplace(identity, Bucket{burst, now});
  Bucket& bucket = it->second;
  if (!inserted) {
    bucket.tokens = std::min(burst, bucket.tokens + absl::ToDoubleSeconds(now - bucket.last) *
                                                        settings_.announces_per_second);
    bucket.last = now;
  }
  if (bucket.tokens < 1) return false;
  bucket.tokens -= 1;
  return true;
}

absl::StatusOr<std::string> Directory::Publish(const std::string& name, const std::string& manifest,
                                               const std::vector<ImageId>& image_ids,
                                               const std::string& claimed_id,
                                               const std::string& owner) {
  if (manifest.size() > settings_.max_manifest_bytes) {
    return absl::InvalidArgumentError(
        absl::StrFormat("manifest of %d bytes exceeds the limit of %d", manifest.size(),
                        settings_.max_manifest_bytes));
  }
  const std::string id = Sha256Hex(manifest);
  if (!claimed_id.empty() && claimed_id != id) {
    return absl::FailedPreconditionError(
        absl::StrCat("scene id ", ClipForMessage(claimed_id),
                     " does not match the manifest sent, which hashes to ", id));
  }
  const absl::Time now = clock_();
  absl::MutexLock lock(&mutex_);
  ExpireScenes(now);
  if (auto it = scenes_.find(id); it != scenes_.end()) {
    it->second.alive_until = std::max(it->second.alive_until, now);
    return id;
  }
  size_t owned = 0;
  for (const auto& [other_id, scene] : scenes_) {
    if (scene.name == name && scene.owner != owner) {
      return absl::PermissionDeniedError(
          absl::StrCat("the scene name '", ClipForMessage(name), "' belongs to another publisher"));
    }
    owned += scene.owner == owner;
  }
  if (scenes_.size() >= settings_.max_scenes) {
    return absl::ResourceExhaustedError(
        absl::StrFormat("the tracker holds its limit of %d scenes", settings_.max_scenes));
  }
  if (!owner.empty() && owned >= settings_.max_scenes_per_identity) {
    return absl::ResourceExhaustedError(absl::StrFormat("'%s' has published its quota of %d scenes",
                                                        owner, settings_.max_scenes_per_identity));
  }
  SceneEntry& entry = scenes_[id];
  entry.name = name;
  entry.owner = owner;
  entry.alive_until = now;
  entry.manifest = manifest;
  entry.image_ids.insert(image_ids.begin(), image_ids.end());
  return id;
}

absl::StatusOr<std::string> Directory::GetManifest(const std::string& scene_id) const {
  const absl::Time now = clock_();
  absl::MutexLock lock(&mutex_);
  auto it = scenes_.find(scene_id);
  if (it == scenes_.end() || ExpiredNow(it->second, now)) {
    return absl::NotFoundError("no scene published with id " + ClipForMessage(scene_id));
  }
  return it->second.manifest;
}

absl::Status Directory::Announce(const Announcement& a, const std::string& identity) {
  if (a.peer_id.empty()) return absl::InvalidArgumentError("announce: peer_id is empty");
  if (a.peer_id.size() > settings_.max_peer_id_bytes) {
    return absl::InvalidArgumentError(
        absl::StrFormat("announce: peer_id longer than %d bytes", settings_.max_peer_id_bytes));
  }
  if (a.address.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("announce from ", a.peer_id, ": address is empty"));
  }
  if (a.address.size() > settings_.max_address_bytes) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "announce from %s: address longer than %d bytes", a.peer_id, settings_.max_address_bytes));
  }
  // A holder list is what fetchers dial: nothing but host:port goes in.
  if (absl::Status s = ValidateHostPort(a.address); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("announce from ", a.peer_id, ": ", s.message()));
  }
  const absl::Time now = clock_();
  absl::MutexLock lock(&mutex_);
  ExpireScenes(now);
  if (!TakeAnnounceToken(identity.empty() ? a.peer_id : identity, now)) {
    return absl::ResourceExhaustedError(
        absl::StrFormat("announce from %s: more than %g announces a second", a.peer_id,
                        settings_.announces_per_second));
  }
  auto it = scenes_.find(a.scene_id);
  if (it == scenes_.end()) {
    return absl::NotFoundError(absl::StrCat(
        "announce from ", a.peer_id, ": no scene published with id ", ClipForMessage(a.scene_id)));
  }
  SceneEntry& scene = it->second;
  for (ImageId id : a.held) {
    if (!scene.image_ids.contains(id)) {
      return absl::InvalidArgumentError(absl::StrCat("announce from ", a.peer_id, ": image id ",
                                                     id.value(), " is not in scene ", a.scene_id));
    }
  }
  std::erase_if(scene.leases, [&](const auto& entry) { return !Live(entry.second, now); });
  if (!scene.leases.contains(a.peer_id) && scene.leases.size() >= settings_.max_peers_per_scene) {
    return absl::ResourceExhaustedError(absl::StrFormat("scene %s has its limit of %d live peers",
                                                        a.scene_id, settings_.max_peers_per_scene));
  }
  Lease& lease = scene.leases[a.peer_id];
  lease.holder = {a.peer_id, a.address, a.role, a.load, now};
  lease.held = a.held;
  std::sort(lease.held.begin(), lease.held.end());
  lease.held.erase(std::unique(lease.held.begin(), lease.held.end()), lease.held.end());
  return absl::OkStatus();
}

void Directory::Leave(const std::string& scene_id, const std::string& peer_id) {
  absl::MutexLock lock(&mutex_);
  auto it = scenes_.find(scene_id);
  if (it != scenes_.end()) it->second.leases.erase(peer_id);
}

std::vector<SceneListing> Directory::ListScenes() const {
  const absl::Time now = clock_();
  absl::MutexLock lock(&mutex_);
  std::vector<SceneListing> listings;
  for (const auto& [id, scene] : scenes_) {
    if (ExpiredNow(scene, now)) continue;
    const auto live = std::count_if(scene.leases.begin(), scene.leases.end(),
                                    [&](const auto& entry) { return Live(entry.second, now); });
    listings.push_back({id, scene.name, scene.image_ids.size(), static_cast<size_t>(live)});
  }
  return listings;
}

absl::StatusOr<std::map<ImageId, std::vector<Holder>>> Directory::Locate(
    const std::string& scene_id, const std::vector<ImageId>& image_ids) const {
  const absl::Time now = clock_();
  absl::MutexLock lock(&mutex_);
  auto it = scenes_.find(scene_id);
  if (it == scenes_.end() || ExpiredNow(it->second, now)) {
    return absl::NotFoundError("no scene published with id " + ClipForMessage(scene_id));
  }
  const SceneEntry& scene = it->second;
  if (image_ids.size() > scene.image_ids.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("locate: %d image ids asked, more than the %d of scene %s",
                        image_ids.size(), scene.image_ids.size(), scene_id));
  }
  std::map<ImageId, std::vector<Holder>> holders;
  for (ImageId id : image_ids) {
    if (!scene.image_ids.contains(id)) {
      return absl::InvalidArgumentError(
          absl::StrCat("locate: image id ", id.value(), " is not in scene ", scene_id));
    }
    holders[id];
  }
  for (const auto& [peer_id, lease] : scene.leases) {
    if (!Live(lease, now)) continue;
    for (auto& [id, list] : holders) {
      if (std::binary_search(lease.held.begin(), lease.held.end(), id)) {
        list.push_back(lease.holder);
      }
    }
  }
  return holders;
}

}  // namespace ibr
