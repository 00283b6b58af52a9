#ifndef IBR_TRACKER_REDIS_DIRECTORY_H_
#define IBR_TRACKER_REDIS_DIRECTORY_H_

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "tracker/directory.h"

struct redisContext;
struct redisReply;

namespace ibr {

// The directory in a Redis that several trackers share. Every operation is
// one Lua script (EVALSHA), so it is one round trip and atomic against the
// other trackers: two publishers of one name, two renewals of one lease, two
// takers of one quota slot are serialised by Redis. Time is the tracker's
// injected clock, passed to each script: a scene or lease is live by the
// timestamps stored with it, exactly as in MemoryDirectory; Redis key TTLs
// (PEXPIRE, lease TTL + scene TTL + a minute) only collect what trackers
// that died left behind. Keys start with "ibr:". Connections come from a
// small pool; a broken one is dropped and the call retried once on a new
// one, and when Redis is down calls fail with UNAVAILABLE naming the store.
// Trackers sharing a Redis should run with the same settings and clocks
// synchronised to well under the lease TTL (NTP).
class RedisDirectory final : public Directory {
 public:
  // `store`: "redis://[[USER]:PASSWORD@]HOST:PORT[/DB]" or
  // "unix:///PATH/TO.sock". A Redis that asks for a password (requirepass,
  // ACL users) gets the URL's, else IBR_REDIS_PASSWORD's, else the contents of
  // the file IBR_REDIS_PASSWORD_FILE names (a Docker secret; trailing
  // whitespace dropped), with IBR_REDIS_USER's user, by AUTH on every
  // connection. Connects and loads
  // the scripts: UNAVAILABLE if Redis cannot be reached or refuses the
  // password. No error or log line shows the password.
  static absl::StatusOr<std::unique_ptr<RedisDirectory>> Open(const std::string& store,
                                                              DirectorySettings settings = {},
                                                              Clock clock = absl::Now);
  ~RedisDirectory() override;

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
  struct Endpoint {
    std::string host;  // with `port`, for redis:// and rediss://
    int port = 0;
    bool tls = false;  // rediss://
    RedisTls tls_files;
    std::string socket_path;  // for unix://
    int db = 0;
    std::string user, password;  // AUTH's; no AUTH when `password` is empty
  };
  struct ReplyDeleter {
    void operator()(redisReply* reply) const;
  };
  using Reply = std::unique_ptr<redisReply, ReplyDeleter>;
  enum Script { kPublish, kAnnounce, kLeave, kManifest, kList, kLocate, kNumScripts };

  RedisDirectory(std::string store, Endpoint endpoint, DirectorySettings settings, Clock clock);

  // A connection from the pool, or a new one (`fresh`, or none idle).
  absl::StatusOr<redisContext*> Acquire(bool fresh) const;
  void Release(redisContext* context) const;
  absl::Status Unavailable(const std::string& what) const;
  // Runs a script with `args` (its ARGV; no KEYS: one Redis, no cluster).
  absl::StatusOr<Reply> Eval(Script script, const std::vector<std::string>& args) const;
  // The tracker's clock and the TTLs, as the scripts take them (microseconds).
  std::vector<std::string> Times() const;

  const std::string store_;  // as given, for messages
  const Endpoint endpoint_;
  std::array<std::string, kNumScripts> shas_;  // set in Open
  mutable absl::Mutex mutex_;
  mutable std::vector<redisContext*> idle_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace ibr

#endif  // IBR_TRACKER_REDIS_DIRECTORY_H_
