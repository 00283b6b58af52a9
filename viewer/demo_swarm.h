#ifndef IBR_VIEWER_DEMO_SWARM_H_
#define IBR_VIEWER_DEMO_SWARM_H_

// What `ibr demo` runs a viewer against: the synthetic corridor with its
// depth maps split over shards, the swarm's identities, and the swarm itself
// (a tracker, an origin and a peer per shard as child processes of this one,
// on loopback, over mutual TLS); and the ground truth of any view of the
// corridor, to score the viewer's frames.

#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/process.h"
#include "scene/camera.h"

namespace ibr {

// The demo's scene and its shards.
struct DemoScene {
  std::filesystem::path scene;   // the corridor, whole: the origin's
  std::filesystem::path shards;  // shard-0 ... shard-<peers - 1>
};

// The corridor in `out/scene` with its depth maps (kept between runs: both
// are deterministic), or `source` as it is where not empty, split over
// `peers` shards (each image on two, or one with a single peer) in
// `out/shards`. Shows its progress on stderr.
absl::StatusOr<DemoScene> WriteDemoScene(const std::filesystem::path& out, int peers,
                                         const std::filesystem::path& source = {});

// The demo's identities: a CA in `tls`/ca (kept between runs) and a key and
// certificate per participant in `tls`/NAME: tracker, origin, viewer and
// peer-0 ... peer-<peers - 1>.
absl::Status WriteDemoIdentities(const std::filesystem::path& tls, int peers);

// The ground truth of a view: `cam_from_world` rendered at `size`.
using GroundTruth = std::function<cv::Mat(const Rigid3d& cam_from_world, cv::Size size)>;

// The corridor ray-cast at a pose, with the intrinsics of its references
// scaled to the width asked for (as the viewer scales them).
absl::StatusOr<GroundTruth> DemoGroundTruth();

// The demo's servers, as child processes of this one on loopback: a tracker,
// an origin with the whole scene and a peer per shard, each `ibr` (this
// process's binary) with the identity of its name from WriteDemoIdentities,
// their logs in `logs`. Whatever is still running when this goes is killed
// (ChildProcess).
class DemoSwarm {
 public:
  DemoSwarm(std::filesystem::path logs, std::filesystem::path tls)
      : logs_(std::move(logs)), tls_(std::move(tls)) {}

  // Starts the tracker, then the origin, then `peers` shard peers, each once
  // it serves.
  absl::Status Start(const DemoScene& scene, int peers);

  // The tracker's host:port, once started.
  const std::string& tracker() const { return tracker_; }

  // SIGTERM to every server, then up to 10 s each to end; an error when one
  // did not exit cleanly.
  absl::Status Stop();

 private:
  // Starts `ibr <args>` as the identity `name`; the port it bound.
  absl::StatusOr<int> Spawn(const std::string& name, std::vector<std::string> args);

  std::filesystem::path logs_;
  std::filesystem::path tls_;
  std::string tracker_;
  std::vector<std::unique_ptr<ChildProcess>> children_;
};

}  // namespace ibr

#endif  // IBR_VIEWER_DEMO_SWARM_H_
