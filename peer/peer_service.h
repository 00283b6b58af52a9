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

// The ibr.v1.Peer service over an ImageStore. Fetch is served by the
// callback API with raw messages: each chunk goes out as a small header (the
// FetchChunk fields, encoded by hand) and a slice that points into the held
// image, so the server copies no image byte in user space. To a client it is
// the FetchChunk stream of peer.proto.
class PeerService final : public v1::Peer::WithRawCallbackMethod_Fetch<v1::Peer::Service> {
 public:
  PeerService(ImageStore* store, PeerServiceOptions options);

  grpc::ServerWriteReactor<grpc::ByteBuffer>* Fetch(grpc::CallbackServerContext* context,
                                                    const grpc::ByteBuffer* request) override;
  grpc::Status Holdings(grpc::ServerContext*, const v1::HoldingsRequest* request,
                        v1::HoldingsResponse* response) override;
  grpc::Status Ping(grpc::ServerContext*, const v1::PingRequest*,
                    v1::PingResponse* response) override;
  grpc::Status Replicate(grpc::ServerContext*, const v1::ReplicateRequest* request,
                         v1::ReplicateResponse* response) override;

  // Fetch streams being served now.
  uint32_t load() const { return load_.load(); }

 private:
  class FetchReactor;
  double Uniform();  // [0, 1), from the fault seed
  bool CorruptImage(ImageId id) const;

  ImageStore& store_;
  const PeerServiceOptions options_;
  std::atomic<uint32_t> load_{0};
  std::mutex rng_mutex_;
  std::mt19937_64 rng_;
};

}  // namespace ibr

#endif  // IBR_PEER_PEER_SERVICE_H_
