#ifndef IBR_PEER_PEER_NODE_H_
#define IBR_PEER_PEER_NODE_H_

// A peer of the swarm, assembled from its parts: the asset store over a scene
// directory (or a shard of one), the Peer service over it, a fetcher of its
// own for Replicate, the gRPC server and the announcer that keeps its lease
// at the tracker. `ibr peer` runs one until SIGTERM or SIGINT.

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "peer/announcer.h"
#include "peer/grpc_fetcher.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "proto/rpc_server.h"

namespace ibr {

struct PeerNodeOptions {
  std::string listen = "127.0.0.1:0";      // host:port to listen on; port 0: any free port
  std::string advertise;                   // host others reach it at; empty: the listen host
                                           // (127.0.0.1 for a wildcard)
  std::string tracker = "127.0.0.1:7700";  // host:port, or several comma-separated
  std::filesystem::path scene;             // scene directory or shard to serve
  std::string peer_id;              // empty: role and process id; under TLS the certificate's name
  std::filesystem::path port_file;  // gets the bound port once announced; empty: none
  bool origin = false;              // holds every image of the scene and publishes it
  int chunk_kib = 256;              // Fetch stream chunk size, KiB
  int tracker_wait_s = 10;          // how long the first announce waits for the tracker
  FaultOptions faults;              // injected into what the service serves
};

// A running peer. Errors of the options are INVALID_ARGUMENT and name the
// `ibr peer` flag (its fields mirror the flags): a --peer-id other than the
// certificate's name under TLS, a TLS identity without a certificate, an
// --origin whose certificate is not an origin's.
class PeerNode {
 public:
  // Opens the store, starts the server, announces (publishing the scene where
  // the tracker lacks it), writes the port file, and logs what it serves.
  static absl::StatusOr<std::unique_ptr<PeerNode>> Start(const PeerNodeOptions& options);
  ~PeerNode();  // Stop()
  PeerNode(const PeerNode&) = delete;
  PeerNode& operator=(const PeerNode&) = delete;

  // Leaves the tracker first (fetchers stop picking this peer), then gives
  // the open streams a short grace before they are cancelled. Idempotent.
  void Stop();

  const std::string& peer_id() const { return peer_id_; }
  const std::string& address() const { return address_; }  // as announced

 private:
  PeerNode() = default;
  absl::Status StartServing(const PeerNodeOptions& options);
  absl::StatusOr<int> Replicate(const std::vector<ImageId>& ids);

  std::string peer_id_;
  std::string address_;
  std::unique_ptr<ImageStore> store_;
  std::unique_ptr<GrpcFetcher> fetcher_;
  std::unique_ptr<PeerService> service_;
  std::unique_ptr<RpcServer> server_;
  std::unique_ptr<Announcer> announcer_;
  std::atomic<Announcer*> announced_{nullptr};  // set once the first announce succeeded
  absl::Mutex replicate_mutex_;                 // one Replicate fetches at a time
  bool stopped_ = false;
};

// `ibr peer`: blocks SIGTERM and SIGINT, starts a PeerNode, and stops it when
// one of them comes.
absl::Status RunPeerNode(const PeerNodeOptions& options);

}  // namespace ibr

#endif  // IBR_PEER_PEER_NODE_H_
