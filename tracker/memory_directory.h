#ifndef IBR_TRACKER_MEMORY_DIRECTORY_H_
#define IBR_TRACKER_MEMORY_DIRECTORY_H_

#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "tracker/directory.h"

namespace ibr {

// The directory in this process's memory, under one mutex: the default store,
// nothing to start; its state goes with the process.
class MemoryDirectory final : public Directory {
 public:
  // Kept in this process only (settings.state_file is not read).
  explicit MemoryDirectory(DirectorySettings settings = {}, Clock clock = absl::Now);
  // With settings.state_file, the published scenes live on in it: read from
  // it here (a missing file is an empty directory), and written to it
  // atomically whenever a scene is added or dropped, so that a restarted
  // tracker keeps each name with its owner. A scene read back gets a fresh
  // scene TTL: its leases ended with the tracker, not with its peers, who
  // announce again. Errors name the file.
  static absl::StatusOr<std::unique_ptr<MemoryDirectory>> Open(DirectorySettings settings,
                                                               Clock clock = absl::Now);

  absl::StatusOr<std::string> GetManifest(const std::string& scene_id) const override;
  absl::Status Leave(const std::string& scene_id, const std::string& peer_id) override;
  absl::StatusOr<std::vector<SceneListing>> ListScenes() const override;
  absl::StatusOr<std::map<ImageId, std::vector<Holder>>> Locate(
      const std::string& scene_id, const std::vector<ImageId>& image_ids) const override;

 protected:
  absl::StatusOr<std::string> PublishChecked(const std::string& id, const std::string& name,
                                             const std::string& manifest,
                                             const std::vector<ImageId>& image_ids,
                                             const std::string& owner) override;
  absl::Status AnnounceChecked(const Announcement& announcement,
                               const std::string& identity) override;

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
  // Drops the expired scenes (and writes the state file if one went; a
  // failure to is logged, and the next write has another go).
  void ExpireScenes(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Writes the scenes to the state file, if there is one.
  absl::Status SaveState() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  absl::Status LoadState(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Takes one announce from `identity`'s bucket; false when it is empty.
  bool TakeAnnounceToken(const std::string& identity, absl::Time now)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);

  mutable absl::Mutex mutex_;
  std::map<std::string, SceneEntry> scenes_ ABSL_GUARDED_BY(mutex_);
  std::map<std::string, Bucket> announce_buckets_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace ibr

#endif  // IBR_TRACKER_MEMORY_DIRECTORY_H_
