// The ibr.v1.Tracker service in process: each rpc called as gRPC would call
// it, no socket. What it answers, errors included, and that it converts
// between the messages and the Directory faithfully.
#include "tracker/tracker_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/status.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "tests/support/directory_stores.h"
#include "tests/support/test_support.h"
#include "tracker/memory_directory.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TinyManifest;

class TrackerServiceTest : public ::testing::Test {
 protected:
  static DirectorySettings Settings() {
    DirectorySettings settings;
    settings.lease_ttl = absl::Seconds(10);
    settings.announce_interval = absl::Milliseconds(1500);
    return settings;
  }

  // One rpc, called as gRPC calls it, with a server context of its own.
  template <typename Request, typename Response>
  absl::StatusOr<Response> Call(grpc::Status (TrackerService::*rpc)(grpc::ServerContextBase*,
                                                                    const Request*, Response*),
                                const Request& request) {
    Response response;
    grpc::ServerContext context;
    IBR_RETURN_IF_ERROR(FromGrpc((service_.*rpc)(&context, &request, &response)));
    return response;
  }
  absl::StatusOr<std::string> Publish(const v1::SceneManifest& manifest,
                                      const std::string& claimed = "") {
    v1::PublishSceneRequest request;
    *request.mutable_manifest() = manifest;
    request.set_scene_id(claimed);
    IBR_ASSIGN_OR_RETURN(const v1::PublishSceneResponse response,
                         Call(&TrackerService::PublishScene, request));
    return response.scene_id();
  }
  std::string PublishTiny() {
    absl::StatusOr<std::string> id = Publish(ManifestToProto(manifest_));
    EXPECT_TRUE(id.ok()) << id.status();
    return id.value_or("");
  }
  absl::StatusOr<v1::GetSceneResponse> GetScene(const v1::GetSceneRequest& request) {
    return Call(&TrackerService::GetScene, request);
  }
  absl::StatusOr<v1::AnnounceResponse> Announce(const std::string& scene_id,
                                                const std::string& peer_id,
                                                const std::vector<uint32_t>& held,
                                                v1::Role role = v1::ROLE_PEER, uint32_t load = 0) {
    v1::AnnounceRequest request;
    request.set_scene_id(scene_id);
    request.set_peer_id(peer_id);
    request.set_address(peer_id + ".local:7701");
    request.set_role(role);
    request.set_load(load);
    for (uint32_t id : held) request.add_held_image_ids(id);
    return Call(&TrackerService::Announce, request);
  }
  absl::StatusOr<v1::LocateResponse> Locate(const std::string& scene_id,
                                            const std::vector<uint32_t>& ids) {
    v1::LocateRequest request;
    request.set_scene_id(scene_id);
    for (uint32_t id : ids) request.add_image_ids(id);
    return Call(&TrackerService::Locate, request);
  }
  uint32_t ImageIdAt(int index) const { return manifest_.images[index].id.value(); }

  SceneManifest manifest_ = TinyManifest(3);
  absl::Time now_ = absl::FromUnixSeconds(1000);
  MemoryDirectory directory_{Settings(), [this] { return now_; }};
  TrackerService service_{&directory_};
};

TEST_F(TrackerServiceTest, PublishAnswersTheManifestHashAndRefusesAConflictingId) {
  const v1::SceneManifest proto = ManifestToProto(manifest_);
  const absl::StatusOr<std::string> id = Publish(proto);
  ASSERT_TRUE(id.ok()) << id.status();
  EXPECT_EQ(*id, SceneIdOf(manifest_));
  EXPECT_EQ(*Publish(proto, *id), *id);  // again, with the right claim: a no-op
  EXPECT_THAT(Publish(proto, std::string(64, 'a')).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "PublishScene: scene id aaaa"));
}

TEST_F(TrackerServiceTest, PublishRefusesAnInvalidManifestNamingTheField) {
  v1::SceneManifest bad = ManifestToProto(manifest_);
  bad.mutable_images(1)->mutable_pose()->set_qw(7);
  EXPECT_THAT(Publish(bad).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "PublishScene: manifest"));
  EXPECT_THAT(Publish(bad).status(), StatusIs(absl::StatusCode::kInvalidArgument, "images[1]"));
  EXPECT_TRUE(directory_.ListScenes()->empty());
}

TEST_F(TrackerServiceTest, GetSceneByNameOrIdGivesTheManifestThatWasPublished) {
  const std::string id = PublishTiny();
  for (bool by_name : {false, true}) {
    v1::GetSceneRequest request;
    if (by_name) {
      request.set_name(manifest_.name);
    } else {
      request.set_scene_id(id);
    }
    const absl::StatusOr<v1::GetSceneResponse> response = GetScene(request);
    ASSERT_TRUE(response.ok()) << response.status();
    EXPECT_EQ(response->scene_id(), id);
    const absl::StatusOr<SceneManifest> manifest = ManifestFromProto(response->manifest());
    ASSERT_TRUE(manifest.ok()) << manifest.status();
    EXPECT_EQ(SceneIdOf(*manifest), id);
  }
}

TEST_F(TrackerServiceTest, GetSceneErrorsSayWhatToAskInstead) {
  v1::GetSceneRequest request;
  EXPECT_THAT(GetScene(request).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "set scene_id or name"));
  request.set_name("nope");
  EXPECT_THAT(GetScene(request).status(),
              StatusIs(absl::StatusCode::kNotFound, "no scene published with name 'nope'"));
  request.set_scene_id(std::string(64, 'b'));
  EXPECT_THAT(GetScene(request).status(), StatusIs(absl::StatusCode::kNotFound, "GetScene"));

  // Two scenes with one name: only the id tells them apart.
  PublishTiny();
  SceneManifest other = manifest_;
  other.images.pop_back();
  ASSERT_TRUE(Publish(ManifestToProto(other)).ok());
  request.set_name(manifest_.name);
  EXPECT_THAT(GetScene(request).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "2 scenes are named 'tiny'"));
}

TEST_F(TrackerServiceTest, AnnounceTellsTheLeaseAndIntervalAndChecksTheImages) {
  const std::string id = PublishTiny();
  const absl::StatusOr<v1::AnnounceResponse> response = Announce(id, "a", {ImageIdAt(0)});
  ASSERT_TRUE(response.ok()) << response.status();
  EXPECT_EQ(response->lease_ttl_ms(), 10'000u);
  EXPECT_EQ(response->announce_interval_ms(), 1500u);
  EXPECT_THAT(Announce(id, "a", {99}).status(), StatusIs(absl::StatusCode::kInvalidArgument,
                                                         "Announce: announce from a: image id 99"));
  const std::string unknown(64, 'e');
  EXPECT_THAT(Announce(unknown, "a", {}).status(),
              StatusIs(absl::StatusCode::kNotFound, "no scene published with id " + unknown));
}

TEST_F(TrackerServiceTest, LocateAnswersEveryImageAskedWithItsLiveHolders) {
  const std::string id = PublishTiny();
  ASSERT_TRUE(Announce(id, "o", {ImageIdAt(0), ImageIdAt(1)}, v1::ROLE_ORIGIN, 3).ok());
  ASSERT_TRUE(Announce(id, "v", {ImageIdAt(1)}, v1::ROLE_VIEWER).ok());
  const absl::StatusOr<v1::LocateResponse> response =
      Locate(id, {ImageIdAt(2), ImageIdAt(0), ImageIdAt(1)});
  ASSERT_TRUE(response.ok()) << response.status();
  // In the order asked, an image held by no one included.
  ASSERT_EQ(response->locations_size(), 3);
  EXPECT_EQ(response->locations(0).image_id(), ImageIdAt(2));
  EXPECT_EQ(response->locations(0).holders_size(), 0);
  ASSERT_EQ(response->locations(1).holders_size(), 1);
  const v1::Holder& origin = response->locations(1).holders(0);
  EXPECT_EQ(origin.peer_id(), "o");
  EXPECT_EQ(origin.address(), "o.local:7701");
  EXPECT_EQ(origin.role(), v1::ROLE_ORIGIN);
  EXPECT_EQ(origin.load(), 3u);
  EXPECT_EQ(origin.last_seen_unix_ms(), 1'000'000);
  ASSERT_EQ(response->locations(2).holders_size(), 2);
  std::vector<v1::Role> roles;
  for (const v1::Holder& holder : response->locations(2).holders()) roles.push_back(holder.role());
  EXPECT_THAT(roles, ::testing::UnorderedElementsAre(v1::ROLE_ORIGIN, v1::ROLE_VIEWER));

  EXPECT_THAT(Locate(std::string(64, 'e'), {ImageIdAt(0)}).status(),
              StatusIs(absl::StatusCode::kNotFound, "Locate"));
  EXPECT_THAT(Locate(id, {99}).status(), StatusIs(absl::StatusCode::kInvalidArgument, "99"));
}

TEST_F(TrackerServiceTest, LeaveDropsThePeerAtOnceAndListScenesCountsLivePeers) {
  const std::string id = PublishTiny();
  ASSERT_TRUE(Announce(id, "a", {ImageIdAt(0)}).ok());
  ASSERT_TRUE(Announce(id, "b", {ImageIdAt(0)}).ok());

  const absl::StatusOr<v1::ListScenesResponse> list =
      Call(&TrackerService::ListScenes, v1::ListScenesRequest());
  ASSERT_TRUE(list.ok()) << list.status();
  ASSERT_EQ(list->scenes_size(), 1);
  EXPECT_EQ(list->scenes(0).scene_id(), id);
  EXPECT_EQ(list->scenes(0).name(), "tiny");
  EXPECT_EQ(list->scenes(0).images(), 3u);
  EXPECT_EQ(list->scenes(0).live_peers(), 2u);

  v1::LeaveRequest leave;
  leave.set_scene_id(id);
  leave.set_peer_id("a");
  ASSERT_TRUE(Call(&TrackerService::Leave, leave).ok());
  const absl::StatusOr<v1::LocateResponse> located = Locate(id, {ImageIdAt(0)});
  ASSERT_TRUE(located.ok()) << located.status();
  ASSERT_EQ(located->locations(0).holders_size(), 1);
  EXPECT_EQ(located->locations(0).holders(0).peer_id(), "b");
}

TEST(TrackerRoles, RoundTripAndAnUnspecifiedRoleIsAPeer) {
  for (PeerRole role : {PeerRole::kOrigin, PeerRole::kPeer, PeerRole::kViewer}) {
    EXPECT_EQ(FromProto(ToProto(role)), role);
  }
  EXPECT_EQ(ToProto(PeerRole::kOrigin), v1::ROLE_ORIGIN);
  EXPECT_EQ(ToProto(PeerRole::kViewer), v1::ROLE_VIEWER);
  EXPECT_EQ(FromProto(v1::ROLE_UNSPECIFIED), PeerRole::kPeer);
}

// The service over a Redis store that went down: every rpc answers
// UNAVAILABLE naming the store (the tracker stays up and serves again once
// Redis is back).
TEST(TrackerServiceOnRedisTest, EveryRpcIsUnavailableWhileTheStoreIsDown) {
  if (testing::RedisServer::Binary().empty()) GTEST_SKIP() << "redis-server is not installed";
  testing::RedisServer redis;
  absl::StatusOr<std::unique_ptr<Directory>> directory = OpenDirectory(redis.store());
  ASSERT_TRUE(directory.ok()) << directory.status();
  TrackerService service(directory->get());
  const SceneManifest manifest = TinyManifest(2);
  v1::PublishSceneRequest publish;
  *publish.mutable_manifest() = ManifestToProto(manifest);
  v1::AnnounceRequest announce;
  announce.set_scene_id(SceneIdOf(manifest));
  announce.set_peer_id("p");
  announce.set_address("127.0.0.1:7701");
  v1::GetSceneRequest get;
  get.set_name(manifest.name);
  v1::LocateRequest locate;
  locate.set_scene_id(SceneIdOf(manifest));
  v1::LeaveRequest leave;
  leave.set_scene_id(SceneIdOf(manifest));
  leave.set_peer_id("p");
  v1::ListScenesRequest list;
  auto call_all = [&] {
    grpc::ServerContext c1, c2, c3, c4, c5, c6;
    v1::PublishSceneResponse r1;
    v1::AnnounceResponse r2;
    v1::GetSceneResponse r3;
    v1::LocateResponse r4;
    v1::ListScenesResponse r5;
    v1::LeaveResponse r6;
    return std::vector<grpc::Status>{
        service.PublishScene(&c1, &publish, &r1), service.Announce(&c2, &announce, &r2),
        service.GetScene(&c3, &get, &r3),         service.Locate(&c4, &locate, &r4),
        service.ListScenes(&c5, &list, &r5),      service.Leave(&c6, &leave, &r6)};
  };
  for (const grpc::Status& status : call_all()) EXPECT_TRUE(status.ok()) << status.error_message();
  redis.Stop();
  for (const grpc::Status& status : call_all()) {
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE);
    EXPECT_THAT(status.error_message(), ::testing::HasSubstr(redis.store()));
  }
  redis.Start();
  for (const grpc::Status& status : call_all()) EXPECT_TRUE(status.ok()) << status.error_message();
}

}  // namespace
}  // namespace ibr
