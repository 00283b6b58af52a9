#include "peer/peer_service.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include <glog/logging.h>
#include <grpcpp/alarm.h>
#include <grpcpp/support/proto_buffer_reader.h>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/address.h"
#include "common/status.h"
#include "proto/raw_unary.h"
#include "proto/rpc.h"

namespace ibr {
namespace {

void SleepMs(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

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

// One Fetch stream: writes chunk after chunk, each when the last is sent.
// Faults: a latency before the first chunk (an alarm, not a sleep: callback
// threads are shared), a drop (finish with UNAVAILABLE at the cut), a stall
// (stop at the cut and wait for the client to cancel).
class PeerService::FetchReactor : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  struct Plan {
    ImageId id;
    std::string client;  // the peer address of the caller, for the log
    std::shared_ptr<const std::string> bytes;
    uint64_t offset = 0;
    uint64_t cut = 0;  // no byte at or past it is sent
    bool stall = false;
    bool corrupt = false;
    int latency_ms = 0;
    size_t chunk_bytes = 0;
  };

  FetchReactor(std::atomic<uint32_t>* load, const grpc::Status& error) : load_(*load) {
    ++load_;
    Finish(error);
  }
  FetchReactor(std::atomic<uint32_t>* load, Plan plan)
      : load_(*load), plan_(std::move(plan)), start_offset_(plan_.offset) {
    ++load_;
    if (plan_.latency_ms > 0) {
      alarm_.Set(std::chrono::system_clock::now() + std::chrono::milliseconds(plan_.latency_ms),
                 [this](bool) { Next(); });
    } else {
      Next();
    }
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      End({grpc::StatusCode::CANCELLED, "Fetch: the client went away"});
      return;
    }
    plan_.offset += sent_;
    Next();
  }
  void OnCancel() override {
    std::lock_guard lock(mutex_);
    cancelled_ = true;
    if (stalled_) EndLocked({grpc::StatusCode::CANCELLED, "fault injection: stalled"});
  }
  void OnDone() override {
    --load_;
    delete this;
  }

 private:
  static void PutVarint(std::string& out, uint64_t value) {
    while (value >= 0x80) {
      out.push_back(static_cast<char>(value | 0x80));
      value >>= 7;
    }
    out.push_back(static_cast<char>(value));
  }

  void Next() {
    const uint64_t size = plan_.bytes->size();
    if (plan_.offset >= size) {
      End(grpc::Status::OK);
      return;
    }
    if (plan_.offset >= plan_.cut) {
      if (!plan_.stall) {
        End({grpc::StatusCode::UNAVAILABLE, "fault injection: stream dropped"});
        return;
      }
      std::lock_guard lock(mutex_);
      stalled_ = true;  // OnCancel ends it
      if (cancelled_) EndLocked({grpc::StatusCode::CANCELLED, "fault injection: stalled"});
      return;
    }
    const uint64_t n =
        std::min<uint64_t>(plan_.chunk_bytes, std::min(size, plan_.cut) - plan_.offset);
    // FetchChunk on the wire: offset (field 1), total_size (3), data (2).
    std::string header;
    header.push_back(0x08);
    PutVarint(header, plan_.offset);
    header.push_back(0x18);
    PutVarint(header, size);
    header.push_back(0x12);
    PutVarint(header, n);
    grpc::Slice slices[2] = {grpc::Slice(header), DataSlice(n)};
    message_ = grpc::ByteBuffer(slices, 2);
    sent_ = n;
    VLOG(2) << "Fetch of image " << plan_.id << " by " << plan_.client << ": chunk at byte "
            << plan_.offset << ", " << n << " bytes";
    StartWrite(&message_);
  }

  // The chunk's bytes: a view of the held image, which the slice keeps alive;
  // a corrupted copy when this image is to be served corrupted.
  grpc::Slice DataSlice(uint64_t n) {
    const std::string& bytes = *plan_.bytes;
    const uint64_t middle = bytes.size() / 2;
    if (plan_.corrupt && plan_.offset <= middle && middle < plan_.offset + n) {
      std::string copy = bytes.substr(plan_.offset, n);
      copy[middle - plan_.offset] ^= 0x5A;
      return grpc::Slice(copy);
    }
    auto* hold = new std::shared_ptr<const std::string>(plan_.bytes);
    return grpc::Slice(
        const_cast<char*>(bytes.data()) + plan_.offset, n,
        [](void* p) { delete static_cast<std::shared_ptr<const std::string>*>(p); }, hold);
  }

  void End(const grpc::Status& status) {
    std::lock_guard lock(mutex_);
    EndLocked(status);
  }
  void EndLocked(const grpc::Status& status) {
    if (finished_) return;
    finished_ = true;
    VLOG(1) << "Fetch of image " << plan_.id << " by " << plan_.client << " from byte "
            << start_offset_ << ": sent " << plan_.offset - start_offset_ << " of "
            << plan_.bytes->size() << " bytes, " << FromGrpc(status);
    Finish(status);
  }

  std::atomic<uint32_t>& load_;
  Plan plan_;
  const uint64_t start_offset_ = 0;
  grpc::Alarm alarm_;
  grpc::ByteBuffer message_;
  uint64_t sent_ = 0;
  std::mutex mutex_;  // guards the flags below
  bool cancelled_ = false;
  bool stalled_ = false;
  bool finished_ = false;
};

grpc::ServerWriteReactor<grpc::ByteBuffer>* PeerService::Fetch(grpc::CallbackServerContext* context,
                                                               const grpc::ByteBuffer* raw) {
  auto refuse = [&](grpc::StatusCode code, const std::string& message) {
    const grpc::Status status(code, message);
    VLOG(1) << "Fetch by " << context->peer() << " refused: " << FromGrpc(status);
    return new FetchReactor(&load_, status);
  };
  // Counted before the request is read: an open stream costs memory whatever it asks.
  if (load_.load() >= options_.max_streams) {
    return refuse(grpc::StatusCode::RESOURCE_EXHAUSTED,
                  absl::StrCat("Fetch: peer ", options_.peer_id, " serves ", options_.max_streams,
                               " streams at once, all open; try another holder"));
  }
  v1::FetchRequest request;
  grpc::ByteBuffer copy(*raw);
  if (!grpc::GenericDeserialize<grpc::ProtoBufferReader, v1::FetchRequest>(&copy, &request).ok()) {
    return refuse(grpc::StatusCode::INVALID_ARGUMENT,
                  "Fetch: the request is not an ibr.v1.FetchRequest");
  }
  const ImageId id(request.image_id());
  if (request.scene_id() != store_.scene_id()) {
    return refuse(grpc::StatusCode::INVALID_ARGUMENT,
                  absl::StrCat("Fetch: this peer serves scene ", store_.scene_id(), ", not '",
                               ClipForMessage(request.scene_id()), "'"));
  }
  const bool depth = request.asset() == v1::ASSET_DEPTH;
  if (!depth && request.asset() != v1::ASSET_IMAGE) {
    return refuse(
        grpc::StatusCode::INVALID_ARGUMENT,
        absl::StrCat("Fetch: asset ", request.asset(), " is neither ASSET_IMAGE nor ASSET_DEPTH"));
  }
  FetchReactor::Plan plan;
  plan.id = id;
  plan.bytes = depth ? store_.GetDepth(id) : store_.Get(id);
  if (plan.bytes == nullptr) {
    return refuse(grpc::StatusCode::NOT_FOUND,
                  absl::StrCat("Fetch: peer ", options_.peer_id, " does not hold ",
                               depth ? "the depth map of " : "", "image ", id.value()));
  }
  const uint64_t size = plan.bytes->size();
  if (request.offset() > size) {
    return refuse(grpc::StatusCode::OUT_OF_RANGE,
                  absl::StrCat("Fetch: offset ", request.offset(), " is past the ", size,
                               " bytes of image ", id.value()));
  }
  // The caller's address costs an allocation: only when it is logged.
  if (VLOG_IS_ON(1)) plan.client = context->peer();
  plan.offset = request.offset();
  plan.cut = size + 1;
  plan.chunk_bytes = options_.chunk_bytes;
  const FaultOptions& faults = options_.faults;
  if (faults.any()) {
    plan.latency_ms = faults.latency_ms;
    const uint64_t remaining = size - plan.offset;
    if (Uniform() < faults.drop) {
      plan.cut = plan.offset + static_cast<uint64_t>(Uniform() * remaining);
      VLOG(1) << "fault injection: the Fetch of image " << id << " drops at byte " << plan.cut;
    } else if (Uniform() < faults.stall) {
      plan.cut = plan.offset + static_cast<uint64_t>(Uniform() * remaining);
      plan.stall = true;
      VLOG(1) << "fault injection: the Fetch of image " << id << " stalls at byte " << plan.cut;
    }
    plan.corrupt = CorruptImage(id);
    if (plan.corrupt) VLOG(1) << "fault injection: image " << id << " goes out corrupted";
  }
  return new FetchReactor(&load_, std::move(plan));
}

grpc::Status PeerService::Holdings(grpc::ServerContextBase* context,
                                   const v1::HoldingsRequest* request,
                                   v1::HoldingsResponse* response) {
  if (!request->scene_id().empty() && request->scene_id() != store_.scene_id()) {
    VLOG(1) << "Holdings by " << context->peer() << " refused: another scene";
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("Holdings: this peer serves scene ", store_.scene_id())};
  }
  for (ImageId id : store_.Held()) response->add_image_ids(id.value());
  for (ImageId id : store_.HeldDepth()) response->add_depth_image_ids(id.value());
  response->set_load(load_.load());
  VLOG(1) << "Holdings by " << context->peer() << ": " << response->image_ids_size() << " images";
  return grpc::Status::OK;
}

grpc::Status PeerService::Ping(grpc::ServerContextBase* context, const v1::PingRequest*,
                               v1::PingResponse* response) {
  VLOG(1) << "Ping by " << context->peer();
  if (options_.faults.latency_ms > 0) SleepMs(options_.faults.latency_ms);
  response->set_load(load_.load());
  response->set_peer_id(options_.peer_id);
  return grpc::Status::OK;
}

grpc::Status PeerService::Replicate(grpc::ServerContextBase* context,
                                    const v1::ReplicateRequest* request,
                                    v1::ReplicateResponse* response) {
  auto answer = [&](const grpc::Status& status) {
    VLOG(1) << "Replicate of " << request->image_ids_size() << " images by " << context->peer()
            << ": " << response->fetched() << " fetched, " << response->already_held()
            << " already held, " << FromGrpc(status);
    return status;
  };
  if (!options_.replicate) {
    return answer({grpc::StatusCode::UNIMPLEMENTED, "Replicate: this peer does not fetch"});
  }
  // Replicate makes this peer dial and fetch: over TLS only a swarm member
  // that is not a viewer may ask (docs/security.md).
  if (SecureCall(*context)) {
    const std::optional<CallerIdentity> caller = CallerOf(*context);
    if (!caller.has_value()) {
      return answer(
          {grpc::StatusCode::UNAUTHENTICATED, "Replicate needs a client certificate of the swarm"});
    }
    if (caller->revoked) return answer(RevokedStatus(*caller, "Replicate"));
    if (caller->role != "tracker" && caller->role != "origin" && caller->role != "peer") {
      return answer({grpc::StatusCode::PERMISSION_DENIED,
                     absl::StrCat("Replicate: '", caller->name, "' is a ",
                                  caller->role.substr(0, 16), ", not a tracker, origin or peer")});
    }
  }
  if (request->scene_id() != store_.scene_id()) {
    return answer({grpc::StatusCode::INVALID_ARGUMENT,
                   absl::StrCat("Replicate: this peer serves scene ", store_.scene_id())});
  }
  // Each id counts once, however often the request repeats it: the fetches
  // are bounded by the scene, not by the request's size.
  std::vector<ImageId> missing;
  absl::flat_hash_set<uint32_t> asked;
  for (uint32_t raw : request->image_ids()) {
    if (!asked.insert(raw).second) continue;
    const ImageId id(raw);
    if (store_.manifest().FindImage(id) == nullptr) {
      return answer({grpc::StatusCode::INVALID_ARGUMENT,
                     absl::StrCat("Replicate: image id ", raw, " is not in the scene")});
    }
    if (store_.Get(id) != nullptr) {
      response->set_already_held(response->already_held() + 1);
    } else {
      missing.push_back(id);
    }
  }
  absl::StatusOr<int> fetched = options_.replicate(missing);
  if (!fetched.ok()) return answer(ToGrpc(Annotate(fetched.status(), "Replicate")));
  response->set_fetched(*fetched);
  return answer(grpc::Status::OK);
}

grpc::ServerUnaryReactor* PeerService::Holdings(grpc::CallbackServerContext* context,
                                                const grpc::ByteBuffer* request,
                                                grpc::ByteBuffer* response) {
  return AnswerRaw<v1::HoldingsRequest, v1::HoldingsResponse>(
      context, request, response, "Holdings",
      [&](const v1::HoldingsRequest* q, v1::HoldingsResponse* r) {
        return Holdings(context, q, r);
      });
}

grpc::ServerUnaryReactor* PeerService::Ping(grpc::CallbackServerContext* context,
                                            const grpc::ByteBuffer* request,
                                            grpc::ByteBuffer* response) {
  return AnswerRaw<v1::PingRequest, v1::PingResponse>(
      context, request, response, "Ping",
      [&](const v1::PingRequest* q, v1::PingResponse* r) { return Ping(context, q, r); });
}

grpc::ServerUnaryReactor* PeerService::Replicate(grpc::CallbackServerContext* context,
                                                 const grpc::ByteBuffer* raw,
                                                 grpc::ByteBuffer* out) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  auto request = std::make_unique<v1::ReplicateRequest>();
  if (const grpc::Status parsed = ParseRawRequest(raw, "Replicate", request.get()); !parsed.ok()) {
    reactor->Finish(parsed);
    return reactor;
  }
  if (replicating_.fetch_add(1) >= kMaxReplicates) {
    replicating_.fetch_sub(1);
    reactor->Finish(
        {grpc::StatusCode::RESOURCE_EXHAUSTED,
         absl::StrCat("Replicate: this peer runs ", kMaxReplicates, " already; ask again later")});
    return reactor;
  }
  // The fetches block: not on gRPC's callback threads. The call, and so
  // `context` and `out`, lasts until Finish.
  std::thread([this, context, reactor, out, request = std::move(request)] {
    v1::ReplicateResponse response;
    const grpc::Status status = Replicate(context, request.get(), &response);
    replicating_.fetch_sub(1);
    FinishRaw(reactor, status, response, out);
  }).detach();
  return reactor;
}

}  // namespace ibr
