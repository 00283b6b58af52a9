#ifndef IBR_VIEWER_DEMO_H_
#define IBR_VIEWER_DEMO_H_

// `ibr demo`: the whole system on this machine, a viewer on the thesis's walk
// through the synthetic corridor (or along any scene) against a swarm on
// loopback (DemoSwarm), each of the corridor's frames scored against its
// ground truth.

#include <string>

#include "absl/status/statusor.h"
#include "viewer/view_session.h"

namespace ibr {

struct DemoOptions {
  std::string out = "out/demo";  // replaced whole by each run, the scene and the CA carried over
  int peers = 3;                 // peers holding shards, at least 1
  // A scene directory to fly instead of the corridor, along the interpolated
  // path through its references: served as it is by the origin (read, never
  // written: depth maps only where it ships them), sharded into OUT, and not
  // scored (there is no ground truth).
  std::string scene;
  // The viewer's settings; its tracker, scene, walk, video and output
  // directories are the demo's own.
  ViewSessionOptions view;
};

// Writes the corridor, its shards and the swarm's identities into
// `options.out`, starts the swarm, runs the viewer over mutual TLS (this
// process's identity becomes the viewer's), stops the swarm and writes
// OUT/summary.md (not for a window). The output is put in place after a
// failed run too, for its servers' logs (OUT/logs), which a failure's message
// names. Tells `options.view.note` where the swarm's tracker is.
absl::StatusOr<ViewSessionResult> RunDemo(DemoOptions options);

}  // namespace ibr

#endif  // IBR_VIEWER_DEMO_H_
