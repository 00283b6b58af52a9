// Attacks on the tracker's state, through the Directory on each store with a
// fake clock (no sleeps): taking over another publisher's scene name, filling
// the scene table, keeping junk scenes alive, flooding announces. What must
// hold: a name belongs to its first publisher, each publisher has a quota of
// scenes, a scene with no live peer expires, announces are rate-limited per
// identity, each bound holds across trackers racing on one store, and no
// request's scene id reaches the store unless it is one.
#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <memory>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/identity.h"
#include "proto/rpc.h"
#include "tests/support/directory_stores.h"
#include "tests/support/test_support.h"
#include "tracker/directory.h"
#include "tracker/tracker_service.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

class TrackerStateTest : public testing::DirectoryStoreTest {
 protected:
  TrackerStateTest() : DirectoryStoreTest(Settings()) {}

  static DirectorySettings Settings() {
    DirectorySettings settings;
    settings.lease_ttl = absl::Seconds(10);
    settings.scene_ttl = absl::Minutes(1);
    settings.max_scenes = 8;
    settings.max_scenes_per_identity = 3;
    settings.announces_per_second = 5;
    return settings;
  }

  absl::StatusOr<std::string> Publish(const std::string& name, const std::string& bytes,
                                      const std::string& owner) {
    return directory_->Publish(name, bytes, {ImageId(1), ImageId(2)}, "", owner);
  }
  static Announcement Peer(const std::string& scene_id, const std::string& peer_id) {
    Announcement a;
    a.scene_id = scene_id;
    a.peer_id = peer_id;
    a.address = "127.0.0.1:7701";
    a.held = {ImageId(1), ImageId(2)};
    return a;
  }
};

TEST_P(TrackerStateTest, ANameBelongsToItsFirstPublisher) {
  auto honest = Publish("corridor", "honest-manifest", "origin");
  ASSERT_TRUE(honest.ok()) << honest.status();
  EXPECT_THAT(Publish("corridor", "forged-manifest", "evil").status(),
              StatusIs(absl::StatusCode::kPermissionDenied, "belongs to another publisher"));
  // Only one scene goes by the name; its owner may publish another version.
  EXPECT_EQ(directory_->ListScenes()->size(), 1u);
  EXPECT_TRUE(Publish("corridor", "honest-manifest-v2", "origin").ok());
  // The same bytes by anyone are the same scene: a no-op, not a takeover.
  EXPECT_EQ(*Publish("corridor", "honest-manifest", "evil"), *honest);
}

TEST_P(TrackerStateTest, APublishersQuotaLeavesRoomForOthers) {
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(Publish(absl::StrCat("junk-", k), absl::StrCat("junk-", k), "evil").ok());
  }
  EXPECT_THAT(Publish("junk-3", "junk-3", "evil").status(),
              StatusIs(absl::StatusCode::kResourceExhausted, "quota of 3 scenes"));
  EXPECT_TRUE(Publish("corridor", "honest-manifest", "origin").ok());
}

TEST_P(TrackerStateTest, ScenesWithNoLivePeerExpireAfterTheTtl) {
  const std::string junk = *Publish("junk", "junk", "evil");
  const std::string kept = *Publish("corridor", "honest-manifest", "origin");
  now_ += absl::Seconds(50);
  ASSERT_TRUE(directory_->Announce(Peer(kept, "origin"), "origin").ok());
  now_ += absl::Seconds(20);  // junk: 70 s with no peer; corridor's lease ended 10 s ago
  EXPECT_THAT(directory_->GetManifest(junk).status(), StatusIs(absl::StatusCode::kNotFound, ""));
  EXPECT_TRUE(directory_->GetManifest(kept).ok());
  ASSERT_EQ(directory_->ListScenes()->size(), 1u);
  EXPECT_EQ((*directory_->ListScenes())[0].scene_id, kept);
  // The expired scene's quota is free again; its name too.
  EXPECT_TRUE(Publish("junk", "other-junk", "someone-else").ok());
  now_ += absl::Seconds(61);  // the corridor's last lease ended 71 s ago
  EXPECT_THAT(directory_->Announce(Peer(kept, "origin"), "origin"),
              StatusIs(absl::StatusCode::kNotFound, "no scene published"));
}

TEST_P(TrackerStateTest, AnnouncesAreRateLimitedPerIdentity) {
  const std::string id = *Publish("corridor", "honest-manifest", "origin");
  // A burst of twice the rate, then RESOURCE_EXHAUSTED.
  int accepted = 0;
  absl::Status last;
  for (int k = 0; k < 20; ++k) {
    last = directory_->Announce(Peer(id, "mallory"), "mallory");
    if (!last.ok()) break;
    ++accepted;
  }
  EXPECT_EQ(accepted, 10);
  EXPECT_THAT(last, StatusIs(absl::StatusCode::kResourceExhausted, "announces a second"));
  // Another identity is not affected; mallory's bucket refills with time.
  EXPECT_TRUE(directory_->Announce(Peer(id, "peer-0"), "peer-0").ok());
  now_ += absl::Seconds(1);
  EXPECT_TRUE(directory_->Announce(Peer(id, "mallory"), "mallory").ok());
}

// The quotas hold across trackers on one store taking them at once: one
// identity's burst is 10 announces in all, not 10 per tracker.
TEST_P(TrackerStateTest, TheAnnounceRateHoldsAcrossRacingTrackers) {
  const std::string id = *Publish("corridor", "honest-manifest", "origin");
  std::array<int, 2> accepted = {0, 0};
  RaceTwoTrackers([&](int side, Directory* tracker) {
    for (int k = 0; k < 20; ++k)
      accepted[side] += tracker->Announce(Peer(id, "mallory"), "mallory").ok();
  });
  EXPECT_EQ(accepted[0] + accepted[1], 10);
}

// A publisher's scene quota (3) holds across racing trackers too.
TEST_P(TrackerStateTest, APublishersQuotaHoldsAcrossRacingTrackers) {
  std::array<int, 2> accepted = {0, 0};
  RaceTwoTrackers([&](int side, Directory* tracker) {
    for (int k = 0; k < 4; ++k) {
      const std::string name = absl::StrCat("junk-", side, "-", k);
      accepted[side] += tracker->Publish(name, name, {ImageId(1)}, "", "evil").ok();
    }
  });
  EXPECT_EQ(accepted[0] + accepted[1], 3);
}

// Scene ids are part of the store's keys: an id that names another scene's
// records ("ID:leases", "ID:images"), or is no SHA-256 at all, is refused by
// every rpc before the store sees it, and the scene's own records are intact.
TEST_P(TrackerStateTest, ASceneIdThatNamesAnotherScenesRecordsIsRefused) {
  TrackerService service(directory_);
  const std::string id = *Publish("corridor", "honest-manifest", "origin");
  ASSERT_TRUE(directory_->Announce(Peer(id, "peer-0"), "peer-0").ok());
  for (const std::string& bad : {id + ":leases", id + ":images", id.substr(0, 63) + "A",
                                 std::string("../") + id, std::string()}) {
    SCOPED_TRACE(bad);
    v1::AnnounceRequest announce;
    announce.set_scene_id(bad);
    announce.set_peer_id("mallory");
    announce.set_address("127.0.0.1:7702");
    announce.add_held_image_ids(1);
    v1::AnnounceResponse announced;
    grpc::ServerContext announcing;
    EXPECT_THAT(FromGrpc(service.Announce(&announcing, &announce, &announced)),
                StatusIs(absl::StatusCode::kInvalidArgument, "is not a scene id"));
    v1::GetSceneRequest get;
    get.set_scene_id(bad);
    v1::GetSceneResponse got;
    grpc::ServerContext getting;
    EXPECT_THAT(FromGrpc(service.GetScene(&getting, &get, &got)),
                StatusIs(absl::StatusCode::kInvalidArgument, "is not a scene id"));
    v1::LocateRequest locate;
    locate.set_scene_id(bad);
    locate.add_image_ids(1);
    v1::LocateResponse located;
    grpc::ServerContext locating;
    EXPECT_THAT(FromGrpc(service.Locate(&locating, &locate, &located)),
                StatusIs(absl::StatusCode::kInvalidArgument, "is not a scene id"));
    v1::LeaveRequest leave;
    leave.set_scene_id(bad);
    leave.set_peer_id("peer-0");
    v1::LeaveResponse left;
    grpc::ServerContext leaving;
    EXPECT_THAT(FromGrpc(service.Leave(&leaving, &leave, &left)),
                StatusIs(absl::StatusCode::kInvalidArgument, "is not a scene id"));
  }
  auto holders = directory_->Locate(id, {ImageId(1), ImageId(2)});
  ASSERT_TRUE(holders.ok()) << holders.status();
  ASSERT_EQ((*holders)[ImageId(1)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(1)][0].peer_id, "peer-0");
  EXPECT_EQ(directory_->ListScenes()->size(), 1u);
}

INSTANTIATE_TEST_SUITE_P(Stores, TrackerStateTest, testing::AllStores(), testing::StoreName);

// A Redis with a password (requirepass): the tracker gets in with the right
// one, from IBR_REDIS_PASSWORD or the URL, and no error shows the password.
TEST(RedisPassword, TheTrackerAuthenticatesAndNoMessageShowsThePassword) {
  if (testing::RedisServer::Binary().empty()) GTEST_SKIP() << "redis-server is not installed";
  testing::RedisServer redis("s3cret-pw");
  EXPECT_THAT(OpenDirectory(redis.store()).status(),
              StatusIs(absl::StatusCode::kUnavailable, "NOAUTH"));
  setenv("IBR_REDIS_PASSWORD", "wrong-pw", 1);
  const absl::Status wrong = OpenDirectory(redis.store()).status();
  EXPECT_THAT(wrong, StatusIs(absl::StatusCode::kUnavailable, "AUTH: WRONGPASS"));
  EXPECT_THAT(wrong.message(), ::testing::Not(::testing::HasSubstr("wrong-pw")));
  setenv("IBR_REDIS_PASSWORD", "s3cret-pw", 1);
  absl::StatusOr<std::unique_ptr<Directory>> right = OpenDirectory(redis.store());
  unsetenv("IBR_REDIS_PASSWORD");
  ASSERT_TRUE(right.ok()) << right.status();
  // From a file, as a Docker secret gives it (its newline dropped).
  testing::TempDir dir;
  const std::string secret = (dir.path() / "redis-password").string();
  ASSERT_TRUE(WriteFileAtomic(secret, "s3cret-pw\n").ok());
  setenv("IBR_REDIS_PASSWORD_FILE", secret.c_str(), 1);
  EXPECT_TRUE(OpenDirectory(redis.store()).ok());
  setenv("IBR_REDIS_PASSWORD_FILE", (dir.path() / "missing").c_str(), 1);
  EXPECT_THAT(OpenDirectory(redis.store()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "IBR_REDIS_PASSWORD_FILE"));
  unsetenv("IBR_REDIS_PASSWORD_FILE");
  EXPECT_TRUE((*right)->Publish("corridor", "honest-manifest", {ImageId(1)}, "", "origin").ok());
  // The URL's password: parsed, and shown as *** (nothing listens on port 1).
  const absl::Status url = OpenDirectory("redis://:s3cret-pw@127.0.0.1:1").status();
  EXPECT_THAT(url, StatusIs(absl::StatusCode::kUnavailable, "redis://***@127.0.0.1:1"));
  EXPECT_THAT(url.message(), ::testing::Not(::testing::HasSubstr("s3cret")));
  EXPECT_THAT(OpenDirectory("redis://s3cret-pw@127.0.0.1:1").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "redis://***@127.0.0.1:1"));
  EXPECT_EQ(ShownStore("redis://me:pw@host:6379/2"), "redis://***@host:6379/2");
}

// A Redis over TLS (rediss://): its certificate must chain to the CA the
// tracker has and name the host it dialled, and Redis takes the tracker's
// certificate; a Redis with another CA's certificate, or one for another
// name, is refused, as is rediss:// with no CA to check against.
TEST(RedisTls, TheTrackerTalksToRedisOverTlsAndChecksItsCertificate) {
  if (testing::RedisServer::Binary().empty()) GTEST_SKIP() << "redis-server is not installed";
  testing::TempDir dir;
  const std::filesystem::path ca = dir.path() / "ca", rogue = dir.path() / "rogue";
  ASSERT_TRUE(CreateSwarmCa(ca).ok());
  ASSERT_TRUE(CreateSwarmCa(rogue).ok());
  auto issue = [&](const std::string& name, const std::filesystem::path& by, bool loopback) {
    IssueOptions options;
    options.ca = by;
    options.name = name;
    options.loopback = loopback;
    options.out = dir.path() / name;
    CHECK(IssueIdentity(options).ok());
    return options.out;
  };
  const std::filesystem::path redis_id = issue("redis", ca, true);
  const std::filesystem::path tracker = issue("tracker", ca, true);
  const std::filesystem::path impostor = issue("impostor", rogue, true);
  const std::filesystem::path elsewhere = issue("elsewhere", ca, false);  // named for no loopback
  auto redis_with = [&](const std::filesystem::path& id) {
    return std::make_unique<testing::RedisServer>(
        "", testing::RedisServer::Tls{id / kNodeCertFile, id / kNodeKeyFile, ca / kCaCertFile});
  };
  DirectorySettings settings;
  settings.redis_tls = {*ReadFile(ca / kCaCertFile), *ReadFile(tracker / kNodeCertFile),
                        *ReadFile(tracker / kNodeKeyFile)};
  {
    auto redis = redis_with(redis_id);
    const std::string store = absl::StrCat("rediss://127.0.0.1:", redis->tls_port());
    absl::StatusOr<std::unique_ptr<Directory>> directory = OpenDirectory(store, settings);
    ASSERT_TRUE(directory.ok()) << directory.status();
    auto published = (*directory)->Publish("corridor", "manifest", {ImageId(1)}, "", "origin");
    ASSERT_TRUE(published.ok()) << published.status();
    // The same Redis, seen through its Unix socket without TLS, holds it.
    auto plain = OpenDirectory(redis->store());
    ASSERT_TRUE(plain.ok()) << plain.status();
    EXPECT_EQ(*(*plain)->GetManifest(*published), "manifest");
    // Without the tracker's certificate Redis closes the handshake.
    DirectorySettings anonymous = settings;
    anonymous.redis_tls.cert_pem.clear();
    anonymous.redis_tls.key_pem.clear();
    EXPECT_THAT(OpenDirectory(store, anonymous).status(),
                StatusIs(absl::StatusCode::kUnavailable, store));
    // The CA from IBR_REDIS_CA_FILE replaces the swarm's: another CA's fails.
    setenv("IBR_REDIS_CA_FILE", (rogue / kCaCertFile).c_str(), 1);
    const absl::Status other_ca = OpenDirectory(store, settings).status();
    unsetenv("IBR_REDIS_CA_FILE");
    EXPECT_THAT(other_ca, StatusIs(absl::StatusCode::kUnavailable, "Redis's certificate"));
    EXPECT_THAT(OpenDirectory(store, DirectorySettings()).status(),
                StatusIs(absl::StatusCode::kInvalidArgument, "rediss:// needs the CA"));
  }
  for (const std::filesystem::path& wrong : {impostor, elsewhere}) {
    auto redis = redis_with(wrong);
    const absl::Status status =
        OpenDirectory(absl::StrCat("rediss://127.0.0.1:", redis->tls_port()), settings).status();
    EXPECT_THAT(status, StatusIs(absl::StatusCode::kUnavailable, "Redis's certificate")) << wrong;
  }
}

}  // namespace
}  // namespace ibr
