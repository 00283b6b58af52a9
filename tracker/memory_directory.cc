#include "tracker/memory_directory.h"

#include <glog/logging.h>

#include <algorithm>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"
#include "ibr/v1/tracker_state.pb.h"
#include "tracker/directory_errors.h"

namespace ibr {

MemoryDirectory::MemoryDirectory(DirectorySettings settings, Clock clock)
    : Directory(settings, std::move(clock)) {}

absl::StatusOr<std::unique_ptr<MemoryDirectory>> MemoryDirectory::Open(DirectorySettings settings,
                                                                       Clock clock) {
  auto directory = std::make_unique<MemoryDirectory>(std::move(settings), std::move(clock));
  if (!directory->settings().state_file.empty()) {
    const absl::Time now = directory->Now();
    absl::MutexLock lock(&directory->mutex_);
    IBR_RETURN_IF_ERROR(directory->LoadState(now));
  }
  return directory;
}

absl::Status MemoryDirectory::LoadState(absl::Time now) {
  const std::filesystem::path& path = settings().state_file;
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return absl::OkStatus();
  IBR_ASSIGN_OR_RETURN(const std::string bytes, ReadFile(path));
  v1::TrackerState state;
  if (!state.ParseFromString(bytes)) {
    return absl::DataLossError(
        absl::StrCat(path.string(), ": not a tracker state file (ibr.v1.TrackerState)"));
  }
  for (int i = 0; i < state.scenes_size(); ++i) {
    const v1::TrackerState::Scene& stored = state.scenes(i);
    if (Sha256Hex(stored.manifest()) != stored.scene_id()) {
      return absl::DataLossError(absl::StrCat(path.string(), ": scenes[", i,
                                              "]: the manifest does not hash to its scene_id"));
    }
    SceneEntry& entry = scenes_[stored.scene_id()];
    entry.name = stored.name();
    entry.owner = stored.owner();
    entry.manifest = stored.manifest();
    entry.alive_until = std::max(absl::FromUnixMicros(stored.alive_until_unix_us()), now);
    for (uint32_t id : stored.image_ids()) entry.image_ids.insert(ImageId(id));
  }
  LOG(INFO) << "tracker state: " << scenes_.size() << " scenes from " << path.string();
  return absl::OkStatus();
}

absl::Status MemoryDirectory::SaveState() const {
  if (settings().state_file.empty()) return absl::OkStatus();
  v1::TrackerState state;
  for (const auto& [id, scene] : scenes_) {
    v1::TrackerState::Scene* stored = state.add_scenes();
    stored->set_scene_id(id);
    stored->set_name(scene.name);
    stored->set_owner(scene.owner);
    stored->set_manifest(scene.manifest);
    for (ImageId image : scene.image_ids) stored->add_image_ids(image.value());
    stored->set_alive_until_unix_us(absl::ToUnixMicros(scene.alive_until));
  }
  return WriteFileAtomic(settings().state_file, state.SerializeAsString());
}

bool MemoryDirectory::Live(const Lease& lease, absl::Time now) const {
  return now - lease.holder.last_seen <= settings().lease_ttl;
}

bool MemoryDirectory::Expired(const SceneEntry& scene, absl::Time now) const {
  return now - scene.alive_until > settings().scene_ttl;
}

bool MemoryDirectory::ExpiredNow(const SceneEntry& scene, absl::Time now) const {
  absl::Time alive_until = scene.alive_until;
  for (const auto& [peer_id, lease] : scene.leases) {
    alive_until = std::max(alive_until, lease.holder.last_seen + settings().lease_ttl);
  }
  return now - alive_until > settings().scene_ttl;
}

void MemoryDirectory::ExpireScenes(absl::Time now) {
  const size_t before = scenes_.size();
  for (auto it = scenes_.begin(); it != scenes_.end();) {
    SceneEntry& scene = it->second;
    for (const auto& [peer_id, lease] : scene.leases) {
      scene.alive_until =
          std::max(scene.alive_until, lease.holder.last_seen + settings().lease_ttl);
    }
    it = Expired(scene, now) ? scenes_.erase(it) : std::next(it);
  }
  if (scenes_.size() < before) {
    if (const absl::Status saved = SaveState(); !saved.ok()) LOG(ERROR) << saved;
  }
  // Buckets refill in 2 s; an idle one is full, the same as none.
  std::erase_if(announce_buckets_,
                [&](const auto& entry) { return now - entry.second.last > absl::Seconds(2); });
}

bool MemoryDirectory::TakeAnnounceToken(const std::string& identity, absl::Time now) {
  const double burst = 2 * settings().announces_per_second;
  auto [it, inserted] = announce_buckets_.try_emplace(identity, Bucket{burst, now});
  Bucket& bucket = it->second;
  if (!inserted) {
    bucket.tokens = std::min(burst, bucket.tokens + absl::ToDoubleSeconds(now - bucket.last) *
                                                        settings().announces_per_second);
    bucket.last = now;
  }
  if (bucket.tokens < 1) return false;
  bucket.tokens -= 1;
  return true;
}

absl::StatusOr<std::string> MemoryDirectory::PublishChecked(const std::string& id,
                                                            const std::string& name,
                                                            const std::string& manifest,
                                                            const std::vector<ImageId>& image_ids,
                                                            const std::string& owner) {
  const absl::Time now = Now();
  absl::MutexLock lock(&mutex_);
  ExpireScenes(now);
  if (auto it = scenes_.find(id); it != scenes_.end()) {
    it->second.alive_until = std::max(it->second.alive_until, now);
    return id;
  }
  size_t owned = 0;
  for (const auto& [other_id, scene] : scenes_) {
    if (scene.name == name && scene.owner != owner) {
      return directory_errors::NameTaken(name);
    }
    owned += scene.owner == owner;
  }
  if (scenes_.size() >= settings().max_scenes) {
    return directory_errors::TrackerFull(settings().max_scenes);
  }
  if (!owner.empty() && owned >= settings().max_scenes_per_identity) {
    return directory_errors::QuotaFull(owner, settings().max_scenes_per_identity);
  }
  SceneEntry& entry = scenes_[id];
  entry.name = name;
  entry.owner = owner;
  entry.alive_until = now;
  entry.manifest = manifest;
  entry.image_ids.insert(image_ids.begin(), image_ids.end());
  // Kept only once it is on disk, where there is a state file.
  if (absl::Status saved = SaveState(); !saved.ok()) {
    scenes_.erase(id);
    return saved;
  }
  return id;
}

absl::StatusOr<std::string> MemoryDirectory::GetManifest(const std::string& scene_id) const {
  const absl::Time now = Now();
  absl::MutexLock lock(&mutex_);
  auto it = scenes_.find(scene_id);
  if (it == scenes_.end() || ExpiredNow(it->second, now)) {
    return directory_errors::UnknownScene(scene_id);
  }
  return it->second.manifest;
}

absl::Status MemoryDirectory::AnnounceChecked(const Announcement& a, const std::string& identity) {
  const absl::Time now = Now();
  absl::MutexLock lock(&mutex_);
  ExpireScenes(now);
  if (!TakeAnnounceToken(identity, now)) {
    return directory_errors::AnnounceRate(a.peer_id, settings().announces_per_second);
  }
  auto it = scenes_.find(a.scene_id);
  if (it == scenes_.end()) {
    return directory_errors::AnnounceUnknownScene(a.peer_id, a.scene_id);
  }
  SceneEntry& scene = it->second;
  for (ImageId id : a.held) {
    if (!scene.image_ids.contains(id)) {
      return directory_errors::AnnounceImageNotInScene(a.peer_id, id, a.scene_id);
    }
  }
  std::erase_if(scene.leases, [&](const auto& entry) { return !Live(entry.second, now); });
  if (!scene.leases.contains(a.peer_id) && scene.leases.size() >= settings().max_peers_per_scene) {
    return directory_errors::PeersFull(a.scene_id, settings().max_peers_per_scene);
  }
  Lease& lease = scene.leases[a.peer_id];
  lease.holder = {a.peer_id, a.address, a.role, a.load, now};
  lease.held = a.held;  // sorted and unique
  return absl::OkStatus();
}

absl::Status MemoryDirectory::Leave(const std::string& scene_id, const std::string& peer_id) {
  absl::MutexLock lock(&mutex_);
  auto it = scenes_.find(scene_id);
  if (it != scenes_.end()) it->second.leases.erase(peer_id);
  return absl::OkStatus();
}

absl::StatusOr<std::vector<SceneListing>> MemoryDirectory::ListScenes() const {
  const absl::Time now = Now();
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

absl::StatusOr<std::map<ImageId, std::vector<Holder>>> MemoryDirectory::Locate(
    const std::string& scene_id, const std::vector<ImageId>& image_ids) const {
  const absl::Time now = Now();
  absl::MutexLock lock(&mutex_);
  auto it = scenes_.find(scene_id);
  if (it == scenes_.end() || ExpiredNow(it->second, now)) {
    return directory_errors::UnknownScene(scene_id);
  }
  const SceneEntry& scene = it->second;
  if (image_ids.size() > scene.image_ids.size()) {
    return directory_errors::LocateTooMany(image_ids.size(), scene.image_ids.size(), scene_id);
  }
  std::map<ImageId, std::vector<Holder>> holders;
  for (ImageId id : image_ids) {
    if (!scene.image_ids.contains(id)) {
      return directory_errors::LocateImageNotInScene(id, scene_id);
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
