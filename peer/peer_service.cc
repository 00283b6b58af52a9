#include "peer/peer_service.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "absl/strings/str_cat.h"
#include "common/grpc_util.h"
#include "common/status.h"

namespace ibr {
namespace {

void SleepMs(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// Counts a stream as load while it lives.
class LoadGuard {
 public:
  explicit LoadGuard(std::atomic<uint32_t>& load) : load_(load) { ++load_; }
  ~LoadGuard() { --load_; }

 private:
  std::atomic<uint32_t>& load_;
};

}  // namespace

PeerService::PeerService(ImageStore* store, PeerServiceOptions options)
    : store_(*store), options_(std::move(options)), rng_(options_.faults.seed) {}

double PeerService::Uniform() {
  std::lock_guard lock(rng_mutex_);
  return std::uniform_real_distribution<double>(0, 1)(rng_);
}

bool PeerService::CorruptImage(ImageId id) const {
  if (options_.faults.corrupt <= 0) return false;
  std::mt19937_64 rng(options_.faults.seed * 0x9E3779B97F4A7C15ULL + id.value());
  return std::uniform_real_distribution<double>(0, 1)(rng) < options_.faults.corrupt;
}

grpc::Status PeerService::Fetch(grpc::ServerContext* context, const v1::FetchRequest* request,
                                grpc::ServerWriter<v1::FetchChunk>* writer) {
  LoadGuard guard(load_);
  ++streams_;
  const ImageId id(request->image_id());
  if (request->scene_id() != store_.scene_id()) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("Fetch: this peer serves scene ", store_.scene_id(), ", not '",
                         request->scene_id(), "'")};
  }
  std::shared_ptr<const std::string> bytes = store_.Get(id);
  if (bytes == nullptr) {
    return {grpc::StatusCode::NOT_FOUND,
            absl::StrCat("Fetch: peer ", options_.peer_id, " does not hold image ", id.value())};
  }
  const uint64_t size = bytes->size();
  if (request->offset() > size) {
    return {grpc::StatusCode::OUT_OF_RANGE,
            absl::StrCat("Fetch: offset ", request->offset(), " is past the ", size,
                         " bytes of image ", id.value())};
  }
  const FaultOptions& faults = options_.faults;
  uint64_t cut = size + 1;  // where a dropped or stalled stream stops
  bool stall = false;
  if (faults.any()) {
    if (faults.latency_ms > 0) SleepMs(faults.latency_ms);
    const uint64_t remaining = size - request->offset();
    if (Uniform() < faults.drop) {
      cut = request->offset() + static_cast<uint64_t>(Uniform() * remaining);
    } else if (Uniform() < faults.stall) {
      cut = request->offset() + static_cast<uint64_t>(Uniform() * remaining);
      stall = true;
    }
  }
  const bool corrupt = CorruptImage(id);

  v1::FetchChunk chunk;
  chunk.set_total_size(size);
  for (uint64_t offset = request->offset(); offset < size;) {
    if (offset >= cut) {
      if (!stall) return {grpc::StatusCode::UNAVAILABLE, "fault injection: stream dropped"};
      while (!context->IsCancelled()) SleepMs(10);  // until the client gives up
      return {grpc::StatusCode::CANCELLED, "fault injection: stalled"};
    }
    const uint64_t n = std::min<uint64_t>(options_.chunk_bytes, std::min(size, cut) - offset);
    chunk.set_offset(offset);
    chunk.set_data(bytes->data() + offset, n);
    if (corrupt && offset <= size / 2 && size / 2 < offset + n) {
      (*chunk.mutable_data())[size / 2 - offset] ^= 0x5A;
    }
    if (!writer->Write(chunk)) {
      return {grpc::StatusCode::CANCELLED, "Fetch: the client went away"};
    }
    bytes_sent_ += n;
    offset += n;
  }
  return grpc::Status::OK;
}

grpc::Status PeerService::Holdings(grpc::ServerContext*, const v1::HoldingsRequest* request,
                                   v1::HoldingsResponse* response) {
  if (!request->scene_id().empty() && request->scene_id() != store_.scene_id()) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("Holdings: this peer serves scene ", store_.scene_id())};
  }
  for (ImageId id : store_.Held()) response->add_image_ids(id.value());
  response->set_load(load_.load());
  return grpc::Status::OK;
}

grpc::Status PeerService::Ping(grpc::ServerContext*, const v1::PingRequest*,
                               v1::PingResponse* response) {
  if (options_.faults.latency_ms > 0) SleepMs(options_.faults.latency_ms);
  response->set_load(load_.load());
  response->set_peer_id(options_.peer_id);
  return grpc::Status::OK;
}

grpc::Status PeerService::Replicate(grpc::ServerContext*, const v1::ReplicateRequest* request,
                                    v1::ReplicateResponse* response) {
  if (!options_.replicate) {
    return {grpc::StatusCode::UNIMPLEMENTED, "Replicate: this peer does not fetch"};
  }
  if (request->scene_id() != store_.scene_id()) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("Replicate: this peer serves scene ", store_.scene_id())};
  }
  std::vector<ImageId> missing;
  for (uint32_t raw : request->image_ids()) {
    const ImageId id(raw);
    if (store_.manifest().FindImage(id) == nullptr) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrCat("Replicate: image id ", raw, " is not in the scene")};
    }
    if (store_.Get(id) != nullptr) {
      response->set_already_held(response->already_held() + 1);
    } else {
      missing.push_back(id);
    }
  }
  absl::StatusOr<int> fetched = options_.replicate(missing);
  if (!fetched.ok()) return ToGrpc(Annotate(fetched.status(), "Replicate"));
  response->set_fetched(*fetched);
  return grpc::Status::OK;
}

}  // namespace ibr
