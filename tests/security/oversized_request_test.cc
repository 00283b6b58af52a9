// Oversized requests, to make a server buffer and parse megabytes: a Fetch
// carrying a 15 MB scene_id to a peer, and a request past the manifest limit
// to the tracker, from a client that sends messages of any size to real
// servers on 127.0.0.1. What must hold: each service takes no more than its
// largest honest request (a peer kilobytes, the tracker a manifest); a larger
// one fails with RESOURCE_EXHAUSTED before it is parsed, and honest requests
// still work. And requests that are no message at all.
#include <gmock/gmock.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "common/status.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"
#include "tracker/memory_directory.h"
#include "tracker/tracker_service.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;

constexpr size_t kAttackBytes = 15'000'000;  // the scene_id of the attack

// A channel that sends messages of any size: the attacker's client.
std::shared_ptr<grpc::Channel> UnlimitedChannel(int port) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port),
                                   grpc::InsecureChannelCredentials(), args);
}

// How `method` ("/ibr.v1.Service/Rpc") answers bytes that are no protobuf
// message.
grpc::Status CallWithJunk(const std::shared_ptr<grpc::Channel>& channel,
                          const std::string& method) {
  grpc::GenericStub stub(channel);
  const std::string junk = "\xff\xff\xff\xff\x0f\x12\x99 not a message";
  grpc::Slice slice(junk);
  grpc::ByteBuffer request(&slice, 1), response;
  grpc::ClientContext context;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, method, grpc::StubOptions(), &request, &response,
                 [&](grpc::Status status) { done.set_value(status); });
  return done.get_future().get();
}

// `service` on a tracker's server on 127.0.0.1 (`port` gets its port).
absl::StatusOr<std::unique_ptr<grpc::Server>> ServeTracker(TrackerService& service, int* port) {
  grpc::ServerBuilder builder;
  ConfigureServer(builder, kTrackerMaxRequestBytes);
  builder.RegisterService(&service);
  return StartServer(builder, "127.0.0.1:0", port);
}

class PeerRequestSizeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), 2);
    absl::StatusOr<std::unique_ptr<ImageStore>> store = ImageStore::Open(dir_.path(), true);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
    PeerServiceOptions options;
    options.peer_id = "origin";
    service_ = std::make_unique<PeerService>(store_.get(), options);
    grpc::ServerBuilder builder;
    ConfigureServer(builder, kPeerMaxRequestBytes);
    builder.RegisterService(service_.get());
    int port = 0;
    absl::StatusOr<std::unique_ptr<grpc::Server>> server =
        StartServer(builder, "127.0.0.1:0", &port);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    stub_channel_ = UnlimitedChannel(port);
    stub_ = v1::Peer::NewStub(stub_channel_);
  }
  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown();
  }

  // The bytes a Fetch streamed, or how it ended.
  absl::StatusOr<std::string> Fetch(const v1::FetchRequest& request) {
    grpc::ClientContext context;
    std::unique_ptr<grpc::ClientReader<v1::FetchChunk>> reader = stub_->Fetch(&context, request);
    std::string bytes;
    v1::FetchChunk chunk;
    while (reader->Read(&chunk)) bytes += chunk.data();
    IBR_RETURN_IF_ERROR(FromGrpc(reader->Finish()));
    return bytes;
  }

  TempDir dir_;
  SceneManifest manifest_;
  std::unique_ptr<ImageStore> store_;
  std::unique_ptr<PeerService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::shared_ptr<grpc::Channel> stub_channel_;
  std::unique_ptr<v1::Peer::Stub> stub_;
};

TEST_F(PeerRequestSizeTest, AFifteenMegabyteFetchIsRefusedAndAnHonestOneServed) {
  v1::FetchRequest attack;
  attack.set_scene_id(std::string(kAttackBytes, 'a'));
  attack.set_image_id(manifest_.images[0].id.value());
  EXPECT_THAT(Fetch(attack).status(), StatusIs(absl::StatusCode::kResourceExhausted, ""));

  v1::FetchRequest honest;
  honest.set_scene_id(store_->scene_id());
  honest.set_image_id(manifest_.images[0].id.value());
  absl::StatusOr<std::string> bytes = Fetch(honest);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, *store_->Get(manifest_.images[0].id));
}

TEST_F(PeerRequestSizeTest, ARequestJustOverTheLimitIsRefusedToo) {
  v1::ReplicateRequest request;
  request.set_scene_id(std::string(kPeerMaxRequestBytes, 'a'));
  v1::ReplicateResponse response;
  grpc::ClientContext context;
  EXPECT_THAT(FromGrpc(stub_->Replicate(&context, request, &response)),
              StatusIs(absl::StatusCode::kResourceExhausted, ""));
}

// Bytes that are no protobuf message, to each of a peer's unary rpcs: each
// is INVALID_ARGUMENT naming the message it expected, and the peer still
// answers.
TEST_F(PeerRequestSizeTest, AMalformedRequestIsInvalidArgumentNamingTheMessage) {
  for (const char* rpc : {"Holdings", "Ping", "Replicate"}) {
    EXPECT_THAT(FromGrpc(CallWithJunk(stub_channel_, absl::StrCat("/ibr.v1.Peer/", rpc))),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         absl::StrCat(rpc, ": the request is not an ibr.v1.", rpc, "Request")));
  }
  grpc::ClientContext context;
  v1::PingResponse pong;
  ASSERT_TRUE(stub_->Ping(&context, v1::PingRequest(), &pong).ok());
  EXPECT_EQ(pong.peer_id(), "origin");
}

// Replicate waits on fetches, each on a thread of its own: a flood of them
// holds at most PeerService::kMaxReplicates; one more is refused at once.
TEST(PeerReplicate, AtMostFourRunAtOnceAndOneMoreIsRefused) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyScene(dir.path(), 2);
  absl::StatusOr<std::unique_ptr<ImageStore>> store = ImageStore::Open(dir.path(), true);
  ASSERT_TRUE(store.ok()) << store.status();
  std::mutex mutex;
  std::condition_variable changed;
  int running = 0;
  bool release = false;
  PeerServiceOptions options;
  options.peer_id = "origin";
  options.replicate = [&](const std::vector<ImageId>&) -> absl::StatusOr<int> {
    std::unique_lock lock(mutex);
    ++running;
    changed.notify_all();
    changed.wait(lock, [&] { return release; });
    return 0;
  };
  PeerService service(store->get(), options);
  grpc::ServerBuilder builder;
  ConfigureServer(builder, kPeerMaxRequestBytes);
  builder.RegisterService(&service);
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> server = StartServer(builder, "127.0.0.1:0", &port);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::Peer::NewStub(UnlimitedChannel(port));
  v1::ReplicateRequest request;
  request.set_scene_id((*store)->scene_id());
  std::vector<std::thread> waiting;
  std::atomic<int> ok{0};
  for (int k = 0; k < PeerService::kMaxReplicates; ++k) {
    waiting.emplace_back([&] {
      grpc::ClientContext context;
      v1::ReplicateResponse response;
      ok += stub->Replicate(&context, request, &response).ok();
    });
  }
  {
    std::unique_lock lock(mutex);
    ASSERT_TRUE(changed.wait_for(lock, std::chrono::seconds(10),
                                 [&] { return running == PeerService::kMaxReplicates; }));
  }
  grpc::ClientContext context;
  v1::ReplicateResponse response;
  EXPECT_THAT(FromGrpc(stub->Replicate(&context, request, &response)),
              StatusIs(absl::StatusCode::kResourceExhausted, "runs 4 already"));
  {
    std::lock_guard lock(mutex);
    release = true;
  }
  changed.notify_all();
  for (std::thread& t : waiting) t.join();
  EXPECT_EQ(ok.load(), PeerService::kMaxReplicates);
  (*server)->Shutdown();
}

TEST(TrackerRequestSize, ARequestOverTheManifestLimitIsRefusedAndPublishStillWorks) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyScene(dir.path(), 2);
  MemoryDirectory directory;
  TrackerService service(&directory);
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> server = ServeTracker(service, &port);
  ASSERT_TRUE(server.ok()) << server.status();
  std::unique_ptr<v1::Tracker::Stub> stub = v1::Tracker::NewStub(UnlimitedChannel(port));

  v1::GetSceneRequest attack;
  attack.set_name(std::string(kTrackerMaxRequestBytes + 1000, 'a'));
  v1::GetSceneResponse got;
  {
    grpc::ClientContext context;
    EXPECT_THAT(FromGrpc(stub->GetScene(&context, attack, &got)),
                StatusIs(absl::StatusCode::kResourceExhausted, ""));
  }

  v1::PublishSceneRequest publish;
  *publish.mutable_manifest() = ManifestToProto(manifest);
  v1::PublishSceneResponse published;
  {
    grpc::ClientContext context;
    ASSERT_TRUE(stub->PublishScene(&context, publish, &published).ok());
  }
  v1::GetSceneRequest honest;
  honest.set_scene_id(published.scene_id());
  grpc::ClientContext context;
  ASSERT_TRUE(stub->GetScene(&context, honest, &got).ok());
  EXPECT_EQ(got.manifest().images_size(), 2);
  (*server)->Shutdown();
}

// Bytes that are no protobuf message, to each of the tracker's rpcs: each is
// INVALID_ARGUMENT naming the message it expected (gRPC's own answer would be
// UNIMPLEMENTED with no message), and the tracker still answers.
TEST(TrackerRequestSize, AMalformedRequestIsInvalidArgumentNamingTheMessage) {
  MemoryDirectory directory;
  TrackerService service(&directory);
  int port = 0;
  absl::StatusOr<std::unique_ptr<grpc::Server>> server = ServeTracker(service, &port);
  ASSERT_TRUE(server.ok()) << server.status();
  const std::shared_ptr<grpc::Channel> channel = UnlimitedChannel(port);
  for (const char* rpc :
       {"PublishScene", "GetScene", "Announce", "Leave", "ListScenes", "Locate"}) {
    EXPECT_THAT(FromGrpc(CallWithJunk(channel, absl::StrCat("/ibr.v1.Tracker/", rpc))),
                StatusIs(absl::StatusCode::kInvalidArgument,
                         absl::StrCat(rpc, ": the request is not an ibr.v1.", rpc, "Request")));
  }
  auto tracker = v1::Tracker::NewStub(channel);
  grpc::ClientContext context;
  v1::ListScenesResponse listed;
  EXPECT_TRUE(tracker->ListScenes(&context, v1::ListScenesRequest(), &listed).ok());
  (*server)->Shutdown();
}

}  // namespace
}  // namespace ibr
