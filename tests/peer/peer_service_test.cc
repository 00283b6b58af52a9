// The ibr.v1.Peer service in process, over gRPC's in-process channel (no
// socket; the messages are still encoded and parsed): what each rpc answers,
// errors and injected faults included.
#include "peer/peer_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "proto/rpc.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyDepthMaps;
using ::ibr::testing::WriteTinyScene;
using ::testing::ElementsAre;

constexpr size_t kChunkBytes = 1000;

// What a Fetch stream delivered, and how it ended.
struct Fetched {
  std::string bytes;
  int chunks = 0;
  absl::Status status;
};

class PeerServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), 3);
    auto store = ImageStore::Open(dir_.path(), /*require_all=*/true);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
  }
  void TearDown() override {
    if (server_ != nullptr) server_->Shutdown();
  }

  void Start(PeerServiceOptions options = {}) {
    options.peer_id = "p";
    options.chunk_bytes = kChunkBytes;
    service_ = std::make_unique<PeerService>(store_.get(), std::move(options));
    grpc::ServerBuilder builder;
    ConfigureServer(builder, kPeerMaxRequestBytes);
    builder.RegisterService(service_.get());
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    stub_ = v1::Peer::NewStub(server_->InProcessChannel(grpc::ChannelArguments()));
  }

  Fetched Fetch(const std::string& scene_id, uint32_t image, uint64_t offset,
                absl::Duration deadline = absl::Seconds(10), v1::Asset asset = v1::ASSET_IMAGE) {
    v1::FetchRequest request;
    request.set_scene_id(scene_id);
    request.set_image_id(image);
    request.set_offset(offset);
    request.set_asset(asset);
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + deadline));
    auto reader = stub_->Fetch(&context, request);
    v1::FetchChunk chunk;
    Fetched fetched;
    while (reader->Read(&chunk)) {
      EXPECT_EQ(chunk.offset(), offset + fetched.bytes.size());
      EXPECT_EQ(chunk.total_size(), asset == v1::ASSET_DEPTH
                                        ? store_->GetDepth(ImageId(image))->size()
                                        : store_->Get(ImageId(image))->size());
      fetched.bytes += chunk.data();
      ++fetched.chunks;
    }
    fetched.status = FromGrpc(reader->Finish());
    return fetched;
  }
  Fetched Fetch(const ReferenceImage& image, uint64_t offset = 0) {
    return Fetch(store_->scene_id(), image.id.value(), offset);
  }
  absl::StatusOr<v1::HoldingsResponse> Holdings(const std::string& scene_id) {
    v1::HoldingsRequest request;
    request.set_scene_id(scene_id);
    v1::HoldingsResponse response;
    grpc::ClientContext context;
    IBR_RETURN_IF_ERROR(FromGrpc(stub_->Holdings(&context, request, &response)));
    return response;
  }
  absl::StatusOr<v1::ReplicateResponse> Replicate(const std::string& scene_id,
                                                  const std::vector<uint32_t>& ids) {
    v1::ReplicateRequest request;
    request.set_scene_id(scene_id);
    for (uint32_t id : ids) request.add_image_ids(id);
    v1::ReplicateResponse response;
    grpc::ClientContext context;
    IBR_RETURN_IF_ERROR(FromGrpc(stub_->Replicate(&context, request, &response)));
    return response;
  }
  const std::string& Whole(const ReferenceImage& image) { return *store_->Get(image.id); }

  TempDir dir_;
  SceneManifest manifest_;
  std::unique_ptr<ImageStore> store_;
  std::unique_ptr<PeerService> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::Peer::Stub> stub_;
};

TEST_F(PeerServiceTest, FetchStreamsTheImageInChunksAndResumesFromAnOffset) {
  Start();
  const ReferenceImage& image = manifest_.images[1];
  const std::string& whole = Whole(image);
  ASSERT_GT(whole.size(), 2 * kChunkBytes);
  const Fetched all = Fetch(image);
  ASSERT_TRUE(all.status.ok()) << all.status;
  EXPECT_EQ(all.bytes, whole);
  EXPECT_EQ(all.chunks, static_cast<int>((whole.size() + kChunkBytes - 1) / kChunkBytes));
  EXPECT_EQ(Fetch(image, 1234).bytes, whole.substr(1234));
  const Fetched at_end = Fetch(image, whole.size());
  EXPECT_TRUE(at_end.status.ok()) << at_end.status;
  EXPECT_EQ(at_end.chunks, 0);
}

TEST_F(PeerServiceTest, FetchRefusesWhatItCannotServeWithTheReason) {
  Start();
  const ReferenceImage& image = manifest_.images[0];
  EXPECT_THAT(Fetch(image, Whole(image).size() + 1).status,
              StatusIs(absl::StatusCode::kOutOfRange, "is past the"));
  EXPECT_THAT(Fetch(store_->scene_id(), 99, 0).status,
              StatusIs(absl::StatusCode::kNotFound, "peer p does not hold image 99"));
  EXPECT_THAT(Fetch("other", image.id.value(), 0).status,
              StatusIs(absl::StatusCode::kInvalidArgument, "serves scene"));
  store_->Remove(image.id);
  EXPECT_THAT(Fetch(image).status, StatusIs(absl::StatusCode::kNotFound, "does not hold"));
}

TEST_F(PeerServiceTest, FetchServesADepthMapAsItsOwnAsset) {
  WriteTinyDepthMaps(dir_.path(), manifest_);
  std::filesystem::remove(dir_.path() / kDepthDirName / DepthMapName(manifest_.images[2].id));
  auto store = ImageStore::Open(dir_.path(), /*require_all=*/true);
  ASSERT_TRUE(store.ok()) << store.status();
  store_ = *std::move(store);
  Start();
  const uint32_t id = manifest_.images[0].id.value();
  const Fetched depth = Fetch(store_->scene_id(), id, 0, absl::Seconds(10), v1::ASSET_DEPTH);
  ASSERT_TRUE(depth.status.ok()) << depth.status;
  EXPECT_EQ(depth.bytes, *store_->GetDepth(ImageId(id)));
  EXPECT_NE(depth.bytes, *store_->Get(ImageId(id)));
  EXPECT_THAT(Fetch(store_->scene_id(), manifest_.images[2].id.value(), 0, absl::Seconds(10),
                    v1::ASSET_DEPTH)
                  .status,
              StatusIs(absl::StatusCode::kNotFound, "does not hold the depth map of image 3"));
  EXPECT_THAT(Fetch(store_->scene_id(), id, 0, absl::Seconds(10), static_cast<v1::Asset>(7)).status,
              StatusIs(absl::StatusCode::kInvalidArgument, "asset 7"));
  auto holdings = Holdings(store_->scene_id());
  ASSERT_TRUE(holdings.ok()) << holdings.status();
  EXPECT_THAT(holdings->depth_image_ids(), ::testing::ElementsAre(1u, 2u));
}

TEST_F(PeerServiceTest, HoldingsListTheStoreAndPingNamesThePeer) {
  Start();
  store_->Remove(manifest_.images[1].id);
  for (const std::string& scene : {store_->scene_id(), std::string()}) {
    const absl::StatusOr<v1::HoldingsResponse> holdings = Holdings(scene);
    ASSERT_TRUE(holdings.ok()) << holdings.status();
    EXPECT_THAT(holdings->image_ids(),
                ElementsAre(manifest_.images[0].id.value(), manifest_.images[2].id.value()));
    EXPECT_EQ(holdings->load(), 0u);
  }
  EXPECT_THAT(Holdings("other").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "serves scene"));

  v1::PingResponse ping;
  grpc::ClientContext context;
  ASSERT_TRUE(stub_->Ping(&context, v1::PingRequest(), &ping).ok());
  EXPECT_EQ(ping.peer_id(), "p");
  EXPECT_EQ(ping.load(), 0u);
  EXPECT_NE(server_->GetHealthCheckService(), nullptr);
}

TEST_F(PeerServiceTest, ReplicateFetchesOnlyWhatIsMissing) {
  std::vector<ImageId> asked;
  PeerServiceOptions options;
  options.replicate = [&](const std::vector<ImageId>& ids) -> absl::StatusOr<int> {
    asked = ids;
    return static_cast<int>(ids.size());
  };
  Start(options);
  store_->Remove(manifest_.images[2].id);
  const absl::StatusOr<v1::ReplicateResponse> response = Replicate(
      store_->scene_id(), {manifest_.images[0].id.value(), manifest_.images[2].id.value()});
  ASSERT_TRUE(response.ok()) << response.status();
  EXPECT_THAT(asked, ElementsAre(manifest_.images[2].id));
  EXPECT_EQ(response->fetched(), 1u);
  EXPECT_EQ(response->already_held(), 1u);

  asked.clear();
  EXPECT_THAT(Replicate(store_->scene_id(), {99}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "image id 99 is not in the scene"));
  EXPECT_THAT(Replicate("other", {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "serves scene"));
  EXPECT_TRUE(asked.empty());
}

TEST_F(PeerServiceTest, ReplicateErrorsKeepTheFetchersCode) {
  PeerServiceOptions options;
  options.replicate = [](const std::vector<ImageId>&) -> absl::StatusOr<int> {
    return absl::UnavailableError("no intact copy");
  };
  Start(options);
  store_->Remove(manifest_.images[0].id);
  EXPECT_THAT(Replicate(store_->scene_id(), {manifest_.images[0].id.value()}).status(),
              StatusIs(absl::StatusCode::kUnavailable, "Replicate: no intact copy"));
}

TEST_F(PeerServiceTest, ReplicateIsUnimplementedWithoutAFetcher) {
  Start();
  EXPECT_THAT(Replicate(store_->scene_id(), {}).status(),
              StatusIs(absl::StatusCode::kUnimplemented, "does not fetch"));
}

TEST_F(PeerServiceTest, ADroppedStreamEndsUnavailableAfterAPrefix) {
  PeerServiceOptions options;
  options.faults.drop = 1;
  Start(options);
  const ReferenceImage& image = manifest_.images[0];
  const Fetched fetched = Fetch(image);
  EXPECT_THAT(fetched.status, StatusIs(absl::StatusCode::kUnavailable, "dropped"));
  EXPECT_LT(fetched.bytes.size(), Whole(image).size());
  EXPECT_EQ(fetched.bytes, Whole(image).substr(0, fetched.bytes.size()));
}

TEST_F(PeerServiceTest, ACorruptImageHasOneFlippedByteInItsMiddleOnEveryStream) {
  PeerServiceOptions options;
  options.faults.corrupt = 1;
  Start(options);
  const ReferenceImage& image = manifest_.images[0];
  const std::string& whole = Whole(image);
  const size_t middle = whole.size() / 2;
  for (int stream = 0; stream < 2; ++stream) {
    const Fetched fetched = Fetch(image);
    ASSERT_TRUE(fetched.status.ok()) << fetched.status;
    ASSERT_EQ(fetched.bytes.size(), whole.size());
    EXPECT_NE(fetched.bytes[middle], whole[middle]);
    EXPECT_EQ(fetched.bytes.substr(0, middle), whole.substr(0, middle));
    EXPECT_EQ(fetched.bytes.substr(middle + 1), whole.substr(middle + 1));
  }
  EXPECT_EQ(Fetch(image, middle + 1).bytes, whole.substr(middle + 1));
  EXPECT_EQ(Whole(image), whole);  // the held copy stays intact
}

TEST_F(PeerServiceTest, AStalledStreamCountsInTheLoadUntilTheClientGivesUp) {
  PeerServiceOptions options;
  options.faults.stall = 1;
  Start(options);
  const ReferenceImage& image = manifest_.images[0];
  Fetched stalled;
  std::thread client(
      [&] { stalled = Fetch(store_->scene_id(), image.id.value(), 0, absl::Milliseconds(500)); });
  const absl::Time give_up = absl::Now() + absl::Seconds(5);
  while (service_->load() == 0 && absl::Now() < give_up) absl::SleepFor(absl::Milliseconds(5));
  EXPECT_EQ(service_->load(), 1u);
  const absl::StatusOr<v1::HoldingsResponse> holdings = Holdings(store_->scene_id());
  ASSERT_TRUE(holdings.ok()) << holdings.status();
  EXPECT_EQ(holdings->load(), 1u);
  client.join();
  EXPECT_THAT(stalled.status, StatusIs(absl::StatusCode::kDeadlineExceeded, ""));
  EXPECT_LT(stalled.bytes.size(), Whole(image).size());
  while (service_->load() != 0 && absl::Now() < give_up) absl::SleepFor(absl::Milliseconds(5));
  EXPECT_EQ(service_->load(), 0u);
}

// Streams that never end (stalled here, as a client that never reads holds
// them) are served up to max_streams; one more is refused with
// RESOURCE_EXHAUSTED, and once they end the peer serves again.
TEST_F(PeerServiceTest, FetchStreamsPastTheCapAreRefusedUntilOthersEnd) {
  PeerServiceOptions options;
  options.faults.stall = 1;
  options.max_streams = 3;
  Start(options);
  const ReferenceImage& image = manifest_.images[0];
  std::vector<std::thread> clients;
  std::vector<Fetched> stalled(3);
  for (int i = 0; i < 3; ++i) {
    clients.emplace_back([&, i] {
      stalled[i] = Fetch(store_->scene_id(), image.id.value(), 0, absl::Milliseconds(1500));
    });
  }
  const absl::Time give_up = absl::Now() + absl::Seconds(5);
  while (service_->load() < 3 && absl::Now() < give_up) absl::SleepFor(absl::Milliseconds(5));
  ASSERT_EQ(service_->load(), 3u);
  const Fetched refused = Fetch(image);
  EXPECT_THAT(refused.status,
              StatusIs(absl::StatusCode::kResourceExhausted, "serves 3 streams at once"));
  EXPECT_TRUE(refused.bytes.empty());
  for (std::thread& client : clients) client.join();
  while (service_->load() != 0 && absl::Now() < give_up) absl::SleepFor(absl::Milliseconds(5));
  EXPECT_EQ(service_->load(), 0u);
  // Served again (stalled as before, but no longer refused).
  const Fetched again = Fetch(store_->scene_id(), image.id.value(), 0, absl::Milliseconds(300));
  EXPECT_THAT(again.status, StatusIs(absl::StatusCode::kDeadlineExceeded, ""));
}

}  // namespace
}  // namespace ibr
