#include "tracker/directory.h"

#include <algorithm>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/address.h"
#include "common/sha256.h"
#include "common/status.h"
#include "tracker/memory_directory.h"
#include "tracker/redis_directory.h"

namespace ibr {

Directory::Directory(DirectorySettings settings, Clock clock)
    : settings_(settings), clock_(std::move(clock)) {}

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
  return PublishChecked(id, name, manifest, image_ids, owner);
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
  Announcement sorted = a;
  std::sort(sorted.held.begin(), sorted.held.end());
  sorted.held.erase(std::unique(sorted.held.begin(), sorted.held.end()), sorted.held.end());
  return AnnounceChecked(sorted, identity.empty() ? a.peer_id : identity);
}

absl::StatusOr<std::unique_ptr<Directory>> OpenDirectory(const std::string& store,
                                                         DirectorySettings settings,
                                                         Directory::Clock clock) {
  if (store == "memory") {
    IBR_ASSIGN_OR_RETURN(std::unique_ptr<MemoryDirectory> memory,
                         MemoryDirectory::Open(settings, std::move(clock)));
    return std::unique_ptr<Directory>(std::move(memory));
  }
  if (!settings.state_file.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--state ", settings.state_file.string(),
        ": only the memory store needs a state file (Redis keeps the directory itself)"));
  }
  if (absl::StartsWith(store, "redis://") || absl::StartsWith(store, "rediss://") ||
      absl::StartsWith(store, "unix://")) {
    IBR_ASSIGN_OR_RETURN(std::unique_ptr<RedisDirectory> redis,
                         RedisDirectory::Open(store, settings, std::move(clock)));
    return std::unique_ptr<Directory>(std::move(redis));
  }
  return absl::InvalidArgumentError(
      absl::StrCat("store '", ClipForMessage(ShownStore(store)),
                   "': expected memory, redis://HOST:PORT[/DB], rediss://HOST:PORT[/DB] or "
                   "unix:///PATH/TO.sock"));
}

std::string ShownStore(const std::string& store) {
  const size_t at = store.rfind('@');
  const size_t scheme = store.find("://");
  if (!(absl::StartsWith(store, "redis://") || absl::StartsWith(store, "rediss://")) ||
      at == std::string::npos) {
    return store;
  }
  return absl::StrCat(store.substr(0, scheme + 3), "***", store.substr(at));
}

}  // namespace ibr
