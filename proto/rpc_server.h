#ifndef IBR_PROTO_RPC_SERVER_H_
#define IBR_PROTO_RPC_SERVER_H_

// An ibr node's gRPC server (tracker, peer, viewer) that keeps accepting
// connections. gRPC (1.51, Debian's) stops accepting on a listener for good
// after an accept error other than EAGAIN or ECONNABORTED: EMFILE, when a
// flood of connections has taken every descriptor the process may open, so
// the server stayed deaf after the flood ended. An RpcServer checks its
// listening sockets every `check_interval`: connections waiting in their
// accept queue for `stalled_checks` checks in a row while the process has
// descriptors free mean that nobody accepts them, and the server is built
// again on the same port (SO_REUSEPORT lets the new listener bind beside the
// old one, whose calls then get a grace before it goes). The same check caps
// the connections it accepted, per client address and in all, which gRPC
// 1.51 cannot. docs/security.md.

#include <grpcpp/server.h>

#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace ibr {

struct RpcServerOptions {
  std::string listen;  // host:port; port 0: any free port
  // ConfigureServer's limit (kPeerMaxRequestBytes, kTrackerMaxRequestBytes).
  int max_request_bytes = 0;
  std::vector<grpc::Service*> services;  // each outlives the server
  absl::Duration check_interval = absl::Seconds(1);
  int stalled_checks = 3;
  // Connections the server keeps, from one client address and in all; at a
  // check, those past either are shut down, the newest first (gRPC 1.51 has
  // no such cap: a flood is cut back once a check_interval, not refused).
  int max_connections_per_address = 512;
  int max_connections = 8192;
};

// What the process's listening TCP sockets on `port` hold: the connections
// the kernel has completed and nobody has accepted yet, over all of them
// (IPv4 and IPv6); the connections the process accepted on `port`, by
// descriptor; and how many descriptors the process has open against its soft
// limit. `listeners` 0: none listens on `port`.
struct AcceptedConnection {
  int fd = -1;
  unsigned long inode = 0;  // the socket's, to tell it from a later one on the same fd
  std::string address;      // the client's IP address, as text
};
struct ListenerState {
  int listeners = 0;
  int waiting = 0;
  std::vector<AcceptedConnection> accepted;
  int open_descriptors = 0;
  int descriptor_limit = 0;
};
ListenerState ListenersOn(int port);

// Once per process, for one that serves: raises its soft limit on open
// descriptors to its hard limit, and caps glibc's malloc arenas at 2 (unless
// MALLOC_ARENA_MAX is set; by default a thread may get an arena of its own,
// up to 8 per core, whose free memory no other thread reuses, and a server's
// RSS creeps up under floods of large requests and short connections). Call
// before the process starts threads; RpcServer::Start calls it too.
void PrepareServingProcess();

class RpcServer {
 public:
  // Configures (ConfigureServer) and starts the server as StartServer does,
  // with the process's identity, after PrepareServingProcess. UNAVAILABLE or
  // INVALID_ARGUMENT as StartServer.
  static absl::StatusOr<std::unique_ptr<RpcServer>> Start(RpcServerOptions options);
  ~RpcServer();  // Shutdown(zero)
  RpcServer(const RpcServer&) = delete;
  RpcServer& operator=(const RpcServer&) = delete;

  int port() const { return port_; }
  // Stops watching, then gives open calls `grace` before cancelling them.
  // Idempotent.
  void Shutdown(absl::Duration grace);
  // How many times the server was built again since Start.
  int rebuilds() const;

 private:
  explicit RpcServer(RpcServerOptions options) : options_(std::move(options)) {}
  absl::StatusOr<std::unique_ptr<grpc::Server>> Build(const std::string& listen, int* port) const;
  void Watch();
  void Rebuild(int waiting);
  // Shuts down the connections of `state` past the options' caps, the
  // newest first: those first seen at a later check, and of those seen at
  // one check, the later descriptor (the kernel gives the lowest free one, so
  // connections accepted one after another get rising descriptors). Socket
  // inodes do not tell: the kernel hands them out in batches per CPU.
  void CutConnections(const ListenerState& state);

  const RpcServerOptions options_;
  int port_ = 0;
  // The watcher's: the check at which each accepted socket (by inode) was
  // first seen, and the checks made.
  std::map<unsigned long, uint64_t> first_seen_;
  uint64_t checks_ = 0;
  std::thread watcher_;
  mutable absl::Mutex mutex_;
  std::unique_ptr<grpc::Server> server_ ABSL_GUARDED_BY(mutex_);
  bool stopping_ ABSL_GUARDED_BY(mutex_) = false;
  int rebuilds_ ABSL_GUARDED_BY(mutex_) = 0;
};

}  // namespace ibr

#endif  // IBR_PROTO_RPC_SERVER_H_
