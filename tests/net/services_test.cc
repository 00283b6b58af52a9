// The tracker and peer services in process, over a real loopback channel:
// what each rpc answers, errors included.
#include <memory>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "proto/rpc.h"
#include "common/status.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/image_store.h"
#include "peer/peer_service.h"
#include "scene/manifest_proto.h"
#include "tests/support/test_support.h"
#include "tracker/tracker_service.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;
using ::testing::ElementsAre;

class ServicesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), 3);
    auto store = ImageStore::Open(dir_.path(), /*require_all=*/true);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
    PeerServiceOptions options;
    options.peer_id = "p";
    options.chunk_bytes = 1000;
    peer_service_ = std::make_unique<PeerService>(store_.get(), options);
    grpc::ServerBuilder builder;
    ConfigureServer(builder);
    builder.RegisterService(&tracker_service_);
    builder.RegisterService(peer_service_.get());
    int port = 0;
    auto server = StartServer(builder, "127.0.0.1:0", &port);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    auto channel = MakeChannel("127.0.0.1:" + std::to_string(port));
    tracker_ = v1::Tracker::NewStub(channel);
    peer_ = v1::Peer::NewStub(channel);
  }
  void TearDown() override { server_->Shutdown(); }

  absl::StatusOr<std::string> Publish(const v1::SceneManifest& manifest,
                                      const std::string& claimed = "") {
    v1::PublishSceneRequest request;
    *request.mutable_manifest() = manifest;
    request.set_scene_id(claimed);
    v1::PublishSceneResponse response;
    grpc::ClientContext context;
    IBR_RETURN_IF_ERROR(FromGrpc(tracker_->PublishScene(&context, request, &response)));
    return response.scene_id();
  }
  absl::Status Announce(const std::string& scene_id, std::vector<uint32_t> held) {
    v1::AnnounceRequest request;
    request.set_scene_id(scene_id);
    request.set_peer_id("p");
    request.set_address("127.0.0.1:1");
    for (uint32_t id : held) request.add_held_image_ids(id);
    v1::AnnounceResponse response;
    grpc::ClientContext context;
    return FromGrpc(tracker_->Announce(&context, request, &response));
  }
  // The bytes a Fetch stream sends from `offset`, or its error.
  absl::StatusOr<std::string> Fetch(const std::string& scene_id, uint32_t image,
                                    uint64_t offset, int* chunks = nullptr) {
    v1::FetchRequest request;
    request.set_scene_id(scene_id);
    request.set_image_id(image);
    request.set_offset(offset);
    grpc::ClientContext context;
    auto reader = peer_->Fetch(&context, request);
    v1::FetchChunk chunk;
    std::string bytes;
    int n = 0;
    while (reader->Read(&chunk)) {
      EXPECT_EQ(chunk.offset(), offset + bytes.size());
      bytes += chunk.data();
      ++n;
    }
    if (chunks != nullptr) *chunks = n;
    IBR_RETURN_IF_ERROR(FromGrpc(reader->Finish()));
    return bytes;
  }

  TempDir dir_;
  SceneManifest manifest_;
  std::unique_ptr<ImageStore> store_;
  Directory directory_;
  TrackerService tracker_service_{&directory_};
  std::unique_ptr<PeerService> peer_service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::Tracker::Stub> tracker_;
  std::unique_ptr<v1::Peer::Stub> peer_;
};

TEST_F(ServicesTest, PublishReturnsTheManifestHashAndRefusesAConflictingId) {
  const v1::SceneManifest proto = ManifestToProto(manifest_);
  auto id = Publish(proto);
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(*id, SceneIdOf(manifest_));
  EXPECT_EQ(*Publish(proto, *id), *id);
  EXPECT_THAT(Publish(proto, std::string(64, 'a')).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "does not match the manifest"));
  v1::SceneManifest bad = proto;
  bad.mutable_images(1)->mutable_pose()->set_qw(7);
  EXPECT_THAT(Publish(bad).status(), StatusIs(absl::StatusCode::kInvalidArgument, "images[1]"));
}

TEST_F(ServicesTest, GetSceneByNameOrIdGivesTheSameManifest) {
  const std::string id = *Publish(ManifestToProto(manifest_));
  for (bool by_name : {false, true}) {
    v1::GetSceneRequest request;
    if (by_name) {
      request.set_name(manifest_.name);
    } else {
      request.set_scene_id(id);
    }
    v1::GetSceneResponse response;
    grpc::ClientContext context;
    ASSERT_TRUE(tracker_->GetScene(&context, request, &response).ok());
    EXPECT_EQ(response.scene_id(), id);
    auto manifest = ManifestFromProto(response.manifest());
    ASSERT_TRUE(manifest.ok());
    EXPECT_EQ(SceneIdOf(*manifest), id);
  }
  v1::GetSceneRequest request;
  request.set_name("nope");
  v1::GetSceneResponse response;
  grpc::ClientContext context;
  EXPECT_THAT(FromGrpc(tracker_->GetScene(&context, request, &response)),
              StatusIs(absl::StatusCode::kNotFound, "no scene published with name 'nope'"));
}

TEST_F(ServicesTest, AnnounceAndLocateOverTheWire) {
  const std::string id = *Publish(ManifestToProto(manifest_));
  EXPECT_THAT(Announce(id, {99}), StatusIs(absl::StatusCode::kInvalidArgument, "image id 99"));
  EXPECT_THAT(Announce("unknown", {}), StatusIs(absl::StatusCode::kNotFound, "unknown"));
  ASSERT_TRUE(Announce(id, {manifest_.images[0].id.value()}).ok());
  v1::LocateRequest request;
  request.set_scene_id(id);
  request.add_image_ids(manifest_.images[0].id.value());
  request.add_image_ids(manifest_.images[1].id.value());
  v1::LocateResponse response;
  grpc::ClientContext context;
  ASSERT_TRUE(tracker_->Locate(&context, request, &response).ok());
  ASSERT_EQ(response.locations_size(), 2);
  ASSERT_EQ(response.locations(0).holders_size(), 1);
  EXPECT_EQ(response.locations(0).holders(0).address(), "127.0.0.1:1");
  EXPECT_EQ(response.locations(1).holders_size(), 0);
}

TEST_F(ServicesTest, FetchStreamsChunksAndResumesFromAnOffset) {
  const ReferenceImage& image = manifest_.images[1];
  const std::string whole = *store_->Get(image.id);
  int chunks = 0;
  auto bytes = Fetch(store_->scene_id(), image.id.value(), 0, &chunks);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, whole);
  EXPECT_EQ(chunks, static_cast<int>((whole.size() + 999) / 1000));
  EXPECT_EQ(*Fetch(store_->scene_id(), image.id.value(), 1234), whole.substr(1234));
  EXPECT_EQ(*Fetch(store_->scene_id(), image.id.value(), whole.size()), "");
  EXPECT_THAT(Fetch(store_->scene_id(), image.id.value(), whole.size() + 1).status(),
              StatusIs(absl::StatusCode::kOutOfRange, "past the"));
  EXPECT_THAT(Fetch(store_->scene_id(), 99, 0).status(),
              StatusIs(absl::StatusCode::kNotFound, "does not hold image 99"));
  EXPECT_THAT(Fetch("other", image.id.value(), 0).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "serves scene"));
}

TEST_F(ServicesTest, HoldingsListTheStoreAndHealthIsServed) {
  v1::HoldingsRequest request;
  request.set_scene_id(store_->scene_id());
  v1::HoldingsResponse response;
  grpc::ClientContext context;
  ASSERT_TRUE(peer_->Holdings(&context, request, &response).ok());
  EXPECT_THAT(response.image_ids(),
              ElementsAre(manifest_.images[0].id.value(), manifest_.images[1].id.value(),
                          manifest_.images[2].id.value()));
  EXPECT_TRUE(server_->GetHealthCheckService() != nullptr);
}

}  // namespace
}  // namespace ibr
