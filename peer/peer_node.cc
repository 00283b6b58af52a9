#include "peer/peer_node.h"

#include <glog/logging.h>
#include <unistd.h>

#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "common/status.h"
#include "proto/rpc.h"
#include "proto/rpc_server.h"

namespace ibr {
namespace {

// Shutting down: streams get this long to end before they are cancelled.
constexpr absl::Duration kShutdownGrace = absl::Seconds(2);

// The peer's id: under TLS the certificate's name, which must then be an
// origin's for an origin; otherwise --peer-id or the role and process id.
absl::StatusOr<std::string> PeerIdOf(const PeerNodeOptions& options) {
  const TlsFiles* tls = ProcessTls();
  if (tls != nullptr && !options.peer_id.empty() && options.peer_id != tls->name) {
    return absl::InvalidArgumentError(absl::StrCat("--peer-id ", options.peer_id,
                                                   ": under --tls the peer id is the "
                                                   "certificate's name, '",
                                                   tls->name, "'"));
  }
  if (tls != nullptr && tls->name.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(tls->dir, ": a peer needs node.crt and node.key (`ibr swarm issue`)"));
  }
  if (tls != nullptr && options.origin && tls->role != "origin") {
    return absl::InvalidArgumentError(absl::StrCat("--origin: the certificate in ", tls->dir,
                                                   " is a ", tls->role, "'s, not an origin's"));
  }
  if (tls != nullptr) return tls->name;
  if (!options.peer_id.empty()) return options.peer_id;
  return absl::StrCat(options.origin ? "origin-" : "peer-", getpid());
}

}  // namespace

absl::StatusOr<std::unique_ptr<PeerNode>> PeerNode::Start(const PeerNodeOptions& options) {
  PrepareServingProcess();  // before any thread allocates
  std::unique_ptr<PeerNode> node(new PeerNode());
  IBR_ASSIGN_OR_RETURN(node->store_,
                       ImageStore::Open(options.scene, /*require_all=*/options.origin));
  IBR_ASSIGN_OR_RETURN(node->peer_id_, PeerIdOf(options));
  // A peer fetches for Replicate with a fetcher of its own.
  GrpcFetcherOptions fetcher;
  fetcher.tracker = options.tracker;
  fetcher.manifest = node->store_->manifest();
  fetcher.self_peer_id = node->peer_id_;
  IBR_ASSIGN_OR_RETURN(node->fetcher_, GrpcFetcher::Create(fetcher));
  IBR_RETURN_IF_ERROR(node->StartServing(options));
  const ImageStore& store = *node->store_;
  LOG(INFO) << absl::StrFormat(
      "%s (%s) serving %d of %d images of scene '%s' (%s) on %s%s; %s", node->peer_id_,
      options.origin ? "origin" : "peer", store.Held().size(), store.manifest().images.size(),
      store.manifest().name, store.scene_id(), node->address_,
      options.faults.any() ? ", with fault injection" : "", ServerSecurityNote());
  return node;
}

absl::Status PeerNode::StartServing(const PeerNodeOptions& options) {
  PeerServiceOptions service;
  service.peer_id = peer_id_;
  service.chunk_bytes = static_cast<size_t>(options.chunk_kib) << 10;
  service.faults = options.faults;
  service.replicate = [this](const std::vector<ImageId>& ids) { return Replicate(ids); };
  service_ = std::make_unique<PeerService>(store_.get(), service);

  IBR_ASSIGN_OR_RETURN(server_, RpcServer::Start({.listen = options.listen,
                                                  .max_request_bytes = kPeerMaxRequestBytes,
                                                  .services = {service_.get()}}));
  const int port = server_->port();
  address_ = options.advertise.empty() ? AdvertisedAddress(options.listen, port, "127.0.0.1")
                                       : absl::StrCat(options.advertise, ":", port);

  AnnouncerOptions announce;
  announce.tracker = options.tracker;
  announce.manifest = store_->manifest();
  announce.peer_id = peer_id_;
  announce.address = address_;
  announce.role = options.origin ? v1::ROLE_ORIGIN : v1::ROLE_PEER;
  announce.held = [this] { return store_->Held(); };
  announce.load = [this] { return service_->load(); };
  announce.connect_timeout = absl::Seconds(options.tracker_wait_s);
  absl::StatusOr<std::unique_ptr<Announcer>> announcer = Announcer::Start(announce);
  if (!announcer.ok()) {
    server_->Shutdown(absl::ZeroDuration());
    stopped_ = true;
    return announcer.status();
  }
  announcer_ = *std::move(announcer);
  announced_ = announcer_.get();
  if (!options.port_file.empty()) IBR_RETURN_IF_ERROR(WritePortFile(options.port_file, port));
  return absl::OkStatus();
}

// Fetches those of `ids` the store still lacks into it with the peer's own
// fetcher, one Replicate at a time (concurrent ones asking for the same
// images fetch them once), then tells the tracker at once.
absl::StatusOr<int> PeerNode::Replicate(const std::vector<ImageId>& asked) {
  absl::MutexLock lock(&replicate_mutex_);
  std::vector<ImageId> ids;
  for (ImageId id : asked) {
    if (store_->Get(id) == nullptr) ids.push_back(id);
  }
  std::vector<int> indices;
  for (ImageId id : ids) {
    indices.push_back(
        static_cast<int>(store_->manifest().FindImage(id) - store_->manifest().images.data()));
  }
  int fetched = 0;
  auto results = fetcher_->FetchAll(indices);
  for (size_t i = 0; i < ids.size(); ++i) {
    if (!results[i].ok()) return results[i].status();
    IBR_RETURN_IF_ERROR(store_->Add(ids[i], results[i]->image));
    if (results[i]->depth != nullptr) {
      IBR_RETURN_IF_ERROR(store_->AddDepth(ids[i], results[i]->depth));
    }
    ++fetched;
  }
  if (Announcer* announcer = announced_.load(); announcer != nullptr) announcer->Notify();
  return fetched;
}

void PeerNode::Stop() {
  if (stopped_ || server_ == nullptr) return;
  stopped_ = true;
  if (announcer_ != nullptr) announcer_->Stop();  // leave first: fetchers stop picking this peer
  server_->Shutdown(kShutdownGrace);
  LOG(INFO) << peer_id_ << " stopped";
}

PeerNode::~PeerNode() { Stop(); }

absl::Status RunPeerNode(const PeerNodeOptions& options) {
  BlockTerminationSignals();
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<PeerNode> node, PeerNode::Start(options));
  const int signal = WaitForTerminationSignal();
  LOG(INFO) << TerminationSignalName(signal) << ", leaving and shutting down";
  node->Stop();
  return absl::OkStatus();
}

}  // namespace ibr
