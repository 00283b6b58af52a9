#include "tracker/tracker_node.h"

#include <glog/logging.h>

#include "absl/time/clock.h"
#include "common/status.h"
#include "proto/rpc.h"
#include "proto/rpc_server.h"

namespace ibr {
namespace {

// Shutting down: calls get this long to end before they are cancelled.
constexpr absl::Duration kShutdownGrace = absl::Seconds(2);

}  // namespace

absl::StatusOr<std::unique_ptr<TrackerNode>> TrackerNode::Start(const TrackerNodeOptions& options) {
  PrepareServingProcess();  // before any thread allocates
  std::unique_ptr<TrackerNode> node(new TrackerNode());
  DirectorySettings settings = options.directory;
  // A Redis over TLS is checked against the swarm's CA, and shown the
  // tracker's certificate if it asks for one.
  if (const TlsFiles* tls = ProcessTls(); tls != nullptr) {
    settings.redis_tls = {tls->ca_pem, tls->cert_pem, tls->key_pem};
  }
  IBR_ASSIGN_OR_RETURN(node->directory_, OpenDirectory(options.store, settings));
  node->service_ = std::make_unique<TrackerService>(node->directory_.get());
  IBR_ASSIGN_OR_RETURN(node->server_,
                       RpcServer::Start({.listen = options.listen,
                                         .max_request_bytes = kTrackerMaxRequestBytes,
                                         .services = {node->service_.get()}}));
  if (!options.port_file.empty()) {
    IBR_RETURN_IF_ERROR(WritePortFile(options.port_file, node->port()));
  }
  LOG(INFO) << "tracker listening on " << options.listen.substr(0, options.listen.rfind(':')) << ":"
            << node->port() << " (lease " << absl::ToInt64Milliseconds(options.directory.lease_ttl)
            << " ms, announce every "
            << absl::ToInt64Milliseconds(options.directory.announce_interval) << " ms, store "
            << ShownStore(options.store) << "); " << ServerSecurityNote();
  return node;
}

void TrackerNode::Stop() {
  if (stopped_ || server_ == nullptr) return;
  stopped_ = true;
  server_->Shutdown(kShutdownGrace);
  LOG(INFO) << "tracker stopped";
}

TrackerNode::~TrackerNode() { Stop(); }

absl::Status RunTrackerNode(const TrackerNodeOptions& options) {
  BlockTerminationSignals();
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<TrackerNode> node, TrackerNode::Start(options));
  const int signal = WaitForTerminationSignal();
  LOG(INFO) << TerminationSignalName(signal) << ", shutting down";
  node->Stop();
  return absl::OkStatus();
}

}  // namespace ibr
