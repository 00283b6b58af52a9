// Each rpc of a peer: the input's first byte picks the rpc, the rest is
// parsed as its request message and handled by a PeerService over the tiny
// scene. Holdings, Ping and Replicate are called on the in-process object;
// Fetch (a callback-API stream) through the server's in-process channel,
// which hands the service the request's bytes as they came, to be parsed by
// the service itself. The stream is read to its end.
#include <glog/logging.h>
#include <google/protobuf/stubs/logging.h>
#include <grpcpp/grpcpp.h>

#include <cstddef>
#include <cstdint>
#include <memory>

#include "ibr/v1/peer.grpc.pb.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "proto/rpc.h"
#include "tests/fuzz/fuzz_support.h"

namespace ibr::fuzz {
namespace {

struct Peer {
  Peer() {
    // Invalid UTF-8 in a string field is an error protobuf logs on each
    // parse: the fuzzer meets it all the time.
    google::protobuf::SetLogHandler(nullptr);
    const std::filesystem::path dir = ScratchDir() / "scene";
    WriteTinyScene(dir, 3);
    store = *ImageStore::Open(dir, /*require_all=*/true);
    PeerServiceOptions options;
    options.peer_id = "fuzz";
    options.chunk_bytes = 512;  // several chunks per tiny image
    options.replicate = [](const std::vector<ImageId>& ids) -> absl::StatusOr<int> {
      return static_cast<int>(ids.size());
    };
    service = std::make_unique<PeerService>(store.get(), std::move(options));
    grpc::ServerBuilder builder;
    ConfigureServer(builder, kPeerMaxRequestBytes);
    builder.RegisterService(service.get());
    server = builder.BuildAndStart();
    CHECK(server != nullptr);
    stub = v1::Peer::NewStub(server->InProcessChannel(grpc::ChannelArguments()));
  }
  std::unique_ptr<ImageStore> store;
  std::unique_ptr<PeerService> service;
  std::unique_ptr<grpc::Server> server;
  std::unique_ptr<v1::Peer::Stub> stub;
};

template <typename Request>
bool Parse(absl::string_view bytes, const Peer& peer, Request& request) {
  if (!request.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) return false;
  if constexpr (requires { request.scene_id(); }) {
    if (request.scene_id() == kServedScene) request.set_scene_id(peer.store->scene_id());
  }
  return true;
}

template <typename Request, typename Response>
void Call(Peer& peer, absl::string_view bytes,
          grpc::Status (PeerService::*method)(grpc::ServerContextBase*, const Request*,
                                              Response*)) {
  Request request;
  if (!Parse(bytes, peer, request)) return;
  Response response;
  grpc::ServerContext context;
  (void)((*peer.service).*method)(&context, &request, &response);
}

void Fetch(Peer& peer, absl::string_view bytes) {
  v1::FetchRequest request;
  if (!Parse(bytes, peer, request)) return;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  std::unique_ptr<grpc::ClientReader<v1::FetchChunk>> reader = peer.stub->Fetch(&context, request);
  v1::FetchChunk chunk;
  while (reader->Read(&chunk)) {
  }
  (void)reader->Finish();
}

}  // namespace
}  // namespace ibr::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace ibr;
  using namespace ibr::fuzz;
  static Peer* peer = new Peer;
  if (size == 0) return 0;
  const absl::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 4) {
    case 0:
      Fetch(*peer, bytes);
      break;
    case 1:
      Call<v1::HoldingsRequest, v1::HoldingsResponse>(*peer, bytes, &PeerService::Holdings);
      break;
    case 2:
      Call<v1::PingRequest, v1::PingResponse>(*peer, bytes, &PeerService::Ping);
      break;
    case 3:
      Call<v1::ReplicateRequest, v1::ReplicateResponse>(*peer, bytes, &PeerService::Replicate);
      break;
  }
  return 0;
}
