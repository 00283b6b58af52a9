#ifndef IBR_PEER_ANNOUNCER_H_
#define IBR_PEER_ANNOUNCER_H_

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "common/ids.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/tracker_set.h"
#include "scene/scene.h"

namespace ibr {

struct AnnouncerOptions {
  std::string tracker;  // host:port, or several comma-separated (TrackerSet: failover)
  SceneManifest manifest;
  std::string peer_id;
  std::string address;  // where this peer's service listens, as others reach it
  v1::Role role = v1::ROLE_PEER;
  std::function<std::vector<ImageId>()> held;  // what to announce, read each time
  std::function<uint32_t()> load;
  absl::Duration connect_timeout = absl::Seconds(10);  // for the first announce
};

// Keeps a peer's lease at the tracker: announces at the interval the tracker
// asks for, and at once after Notify(). When the tracker does not know the
// scene (it restarted, it keeps no state) it publishes the manifest, which
// every peer holds whole, and announces again. Leaves on Stop().
class Announcer {
 public:
  // Publishes the scene if the tracker lacks it and announces once; an
  // unreachable tracker (within connect_timeout) is an UNAVAILABLE error that
  // names its address. With several trackers, every call fails over
  // (TrackerSet): a lease is renewed at whichever answers. A peer that may not publish (under TLS
  // only an origin may) waits up to connect_timeout for the origin to, then fails
  // FAILED_PRECONDITION.
  static absl::StatusOr<std::unique_ptr<Announcer>> Start(AnnouncerOptions options);
  ~Announcer();  // Stop()

  void Notify();  // the holdings changed
  void Stop();    // leaves the swarm; idempotent

 private:
  explicit Announcer(AnnouncerOptions options);
  absl::Status AnnounceOnce();
  void Run();

  const AnnouncerOptions options_;
  const std::string scene_id_;
  std::unique_ptr<TrackerSet> trackers_;        // set by Start
  absl::Duration interval_ = absl::Seconds(3);  // Run thread only after Start

  std::mutex mutex_;
  std::condition_variable wake_;
  bool notified_ = false;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace ibr

#endif  // IBR_PEER_ANNOUNCER_H_
