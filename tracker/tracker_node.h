#ifndef IBR_TRACKER_TRACKER_NODE_H_
#define IBR_TRACKER_TRACKER_NODE_H_

// The tracker, assembled: the directory on its store (in this process or in
// a Redis that several trackers share), the Tracker service over it, and the
// gRPC server. `ibr tracker` runs one until SIGTERM or SIGINT.

#include <filesystem>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "proto/rpc_server.h"
#include "tracker/directory.h"
#include "tracker/tracker_service.h"

namespace ibr {

struct TrackerNodeOptions {
  std::string listen = "127.0.0.1:7700";  // host:port to listen on; port 0: any free port
  std::string store = "memory";           // where the directory lives (OpenDirectory)
  std::filesystem::path port_file;        // gets the bound port once listening; empty: none
  DirectorySettings directory;            // leases, scene TTL, per-identity limits
};

// A running tracker.
class TrackerNode {
 public:
  // Opens the directory (a Redis must answer now), starts the server, writes
  // the port file and logs where it listens.
  static absl::StatusOr<std::unique_ptr<TrackerNode>> Start(const TrackerNodeOptions& options);
  ~TrackerNode();  // Stop()
  TrackerNode(const TrackerNode&) = delete;
  TrackerNode& operator=(const TrackerNode&) = delete;

  // Gives the open calls a short grace, then cancels them. Idempotent.
  void Stop();

  int port() const { return server_->port(); }

 private:
  TrackerNode() = default;

  std::unique_ptr<Directory> directory_;
  std::unique_ptr<TrackerService> service_;
  std::unique_ptr<RpcServer> server_;
  bool stopped_ = false;
};

// `ibr tracker`: blocks SIGTERM and SIGINT, starts a TrackerNode, and stops it
// when one of them comes.
absl::Status RunTrackerNode(const TrackerNodeOptions& options);

}  // namespace ibr

#endif  // IBR_TRACKER_TRACKER_NODE_H_
