#ifndef IBR_PEER_PEER_SERVICE_H_
#define IBR_PEER_PEER_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "peer/image_store.h"

namespace ibr {

// Faults a peer injects on purpose, for the fault tests (`ibr peer --fault-*`).
struct FaultOptions {
  double drop = 0;     // share of Fetch streams ended with UNAVAILABLE mid-transfer
  double corrupt = 0;  // share of images (fixed per image id) served with a flipped byte
  double stall = 0;    // share of Fetch streams that stop sending without closing
  int latency_ms = 0;  // added before the first chunk of every Fetch and to Ping
  uint64_t seed = 1;   // of the choices above
  bool any() const { return drop > 0 || corrupt > 0 || stall > 0 || latency_ms > 0; }
};

struct PeerServiceOptions {
  std::string peer_id;
  size_t chunk_bytes = 256 << 10;
  // Fetch streams served at once, at most; one more is refused with
  // RESOURCE_EXHAUSTED (its fetcher tries another holder), so that clients
  // that open streams and never read hold a bounded share of the peer's memory.
  uint32_t max_streams = 256;
  FaultOptions faults;
  // Fetches the given images into the store (replication on request); sets
  // the number fetched. Unset: Replicate answers UNIMPLEMENTED.
  std::function<absl::StatusOr<int>(const std::vector<ImageId>&)> replicate;
};

// Every rpc of ibr.v1.Peer on the callback API, each taking its request as
// bytes (proto/raw_unary.h: bytes that are no request message are
// INVALID_ARGUMENT naming it).
using RawPeerService = v1::Peer::WithRawCallbackMethod_Fetch<
    v1::Peer::WithRawCallbackMethod_Holdings<v1::Peer::WithRawCallbackMethod_Ping<
        v1::Peer::WithRawCallbackMethod_Replicate<v1::Peer::Service>>>>;

// The ibr.v1.Peer service over an ImageStore. Fetch sends each chunk as a
// small header (the FetchChunk fields, encoded by hand) and a slice that
// points into the held image, so the server copies no image byte in user
// space; to a client it is the FetchChunk stream of peer.proto. Holdings and
// Ping are answered on the thread that read them; Replicate, which waits on
// fetches, on a thread of its own, at most kMaxReplicates at once.
class PeerService final : public RawPeerService {
 public:
  static constexpr int kMaxReplicates = 4;

  PeerService(ImageStore* store, PeerServiceOptions options);

  grpc::ServerWriteReactor<grpc::ByteBuffer>* Fetch(grpc::CallbackServerContext* context,
                                                    const grpc::ByteBuffer* request) override;
  // The unary rpcs as plain functions of (context, request, response), which
  // the raw entry points below, the tests and the fuzzer call.
  grpc::Status Holdings(grpc::ServerContextBase* context, const v1::HoldingsRequest* request,
                        v1::HoldingsResponse* response);
  grpc::Status Ping(grpc::ServerContextBase* context, const v1::PingRequest*,
                    v1::PingResponse* response);
  grpc::Status Replicate(grpc::ServerContextBase* context, const v1::ReplicateRequest* request,
                         v1::ReplicateResponse* response);

  grpc::ServerUnaryReactor* Holdings(grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Ping(grpc::CallbackServerContext* context,
                                 const grpc::ByteBuffer* request,
                                 grpc::ByteBuffer* response) override;
  // One more than kMaxReplicates at once is RESOURCE_EXHAUSTED.
  grpc::ServerUnaryReactor* Replicate(grpc::CallbackServerContext* context,
                                      const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;

  // Fetch streams being served now.
  uint32_t load() const { return load_.load(); }

 private:
  class FetchReactor;
  double Uniform();  // [0, 1), from the fault seed
  bool CorruptImage(ImageId id) const;

  ImageStore& store_;
  const PeerServiceOptions options_;
  std::atomic<uint32_t> load_{0};
  std::atomic<int> replicating_{0};
  std::mutex rng_mutex_;
  std::mt19937_64 rng_;
};

}  // namespace ibr

#endif  // IBR_PEER_PEER_SERVICE_H_
