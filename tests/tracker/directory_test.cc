#include "tracker/directory.h"

#include <glog/logging.h>
#include <gtest/gtest.h>

#include <array>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "tests/support/directory_stores.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

class DirectoryTest : public testing::DirectoryStoreTest {
 protected:
  DirectoryTest() : DirectoryStoreTest(Settings()) {}

  static DirectorySettings Settings() {
    DirectorySettings settings;
    settings.lease_ttl = absl::Seconds(10);
    settings.max_peers_per_scene = 3;
    return settings;
  }

  std::string PublishScene() {
    auto id =
        directory_->Publish("corridor", "manifest-bytes", {ImageId(1), ImageId(2), ImageId(3)});
    CHECK(id.ok()) << id.status();
    return *id;
  }

  Announcement Peer(const std::string& scene_id, const std::string& peer_id,
                    std::vector<ImageId> held) {
    return {scene_id, peer_id, peer_id + ".local:7701", PeerRole::kPeer, std::move(held), 0};
  }
};

TEST_P(DirectoryTest, SceneIdIsTheHashOfTheManifest) {
  const std::string id = PublishScene();
  EXPECT_EQ(id, Sha256Hex("manifest-bytes"));
  EXPECT_EQ(*directory_->GetManifest(id), "manifest-bytes");
  EXPECT_EQ(*directory_->Publish("corridor", "manifest-bytes", {ImageId(1)}), id);  // idempotent
  ASSERT_EQ(directory_->ListScenes()->size(), 1u);
  EXPECT_EQ((*directory_->ListScenes())[0].images, 3u);
}

TEST_P(DirectoryTest, ManifestConflictingWithItsIdIsRefused) {
  EXPECT_THAT(
      directory_->Publish("x", "other-bytes", {ImageId(1)}, Sha256Hex("manifest-bytes")).status(),
      StatusIs(absl::StatusCode::kFailedPrecondition, "does not match the manifest"));
}

TEST_P(DirectoryTest, LocateListsLiveHoldersOnly) {
  const std::string id = PublishScene();
  ASSERT_TRUE(directory_->Announce(Peer(id, "a", {ImageId(1), ImageId(2)})).ok());
  now_ += absl::Seconds(6);
  ASSERT_TRUE(directory_->Announce(Peer(id, "b", {ImageId(2)})).ok());
  auto holders = directory_->Locate(id, {ImageId(1), ImageId(2), ImageId(3)});
  ASSERT_TRUE(holders.ok());
  EXPECT_EQ((*holders)[ImageId(1)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(2)].size(), 2u);
  EXPECT_TRUE((*holders)[ImageId(3)].empty());
  // a's lease (10 s) runs out; b's does not.
  now_ += absl::Seconds(5);
  holders = directory_->Locate(id, {ImageId(1), ImageId(2)});
  ASSERT_TRUE(holders.ok());
  EXPECT_TRUE((*holders)[ImageId(1)].empty());
  ASSERT_EQ((*holders)[ImageId(2)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(2)][0].peer_id, "b");
}

TEST_P(DirectoryTest, LeaveIsImmediateAndAnnounceReplacesHoldings) {
  const std::string id = PublishScene();
  ASSERT_TRUE(directory_->Announce(Peer(id, "a", {ImageId(1)})).ok());
  ASSERT_TRUE(directory_->Announce(Peer(id, "a", {ImageId(3)})).ok());
  auto holders = directory_->Locate(id, {ImageId(1), ImageId(3)});
  EXPECT_TRUE((*holders)[ImageId(1)].empty());
  EXPECT_EQ((*holders)[ImageId(3)].size(), 1u);
  ASSERT_TRUE(directory_->Leave(id, "a").ok());
  holders = directory_->Locate(id, {ImageId(3)});
  EXPECT_TRUE((*holders)[ImageId(3)].empty());
}

// A renewal with the same holdings (the store may skip rewriting them) keeps
// the peer located, updates its address and load, and a later change of
// holdings still replaces them, also after the renewals have run for long.
TEST_P(DirectoryTest, RenewalsWithTheSameHoldingsKeepThePeerLocated) {
  const std::string id = PublishScene();
  Announcement a = Peer(id, "a", {ImageId(1), ImageId(2)});
  for (int i = 0; i < 5; ++i) {
    now_ += absl::Seconds(3);
    a.load = i;
    ASSERT_TRUE(directory_->Announce(a).ok());
  }
  a.address = "a.moved:7701";
  now_ += absl::Minutes(5);  // past the lease, not the scene: it comes back as a new lease
  ASSERT_TRUE(directory_->Announce(a).ok());
  for (int i = 0; i < 60; ++i) {  // 5 min of renewals: past the Redis store's GC refresh period
    now_ += absl::Seconds(5);
    ASSERT_TRUE(directory_->Announce(a).ok());
  }
  auto holders = directory_->Locate(id, {ImageId(1), ImageId(2), ImageId(3)});
  ASSERT_TRUE(holders.ok()) << holders.status();
  ASSERT_EQ((*holders)[ImageId(1)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(1)][0].address, "a.moved:7701");
  EXPECT_EQ((*holders)[ImageId(2)].size(), 1u);
  EXPECT_TRUE((*holders)[ImageId(3)].empty());
  a.held = {ImageId(2), ImageId(3)};
  ASSERT_TRUE(directory_->Announce(a).ok());
  holders = directory_->Locate(id, {ImageId(1), ImageId(2), ImageId(3)});
  EXPECT_TRUE((*holders)[ImageId(1)].empty());
  EXPECT_EQ((*holders)[ImageId(2)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(3)].size(), 1u);
}

TEST_P(DirectoryTest, BadAnnouncementsAreRefusedWithAMessage) {
  const std::string id = PublishScene();
  EXPECT_THAT(directory_->Announce(Peer(id, "a", {ImageId(9)})),
              StatusIs(absl::StatusCode::kInvalidArgument, "image id 9 is not in scene"));
  EXPECT_THAT(directory_->Announce(Peer("nope", "a", {})),
              StatusIs(absl::StatusCode::kNotFound, "no scene published with id nope"));
  EXPECT_THAT(directory_->Announce(Peer(id, "", {})),
              StatusIs(absl::StatusCode::kInvalidArgument, "peer_id is empty"));
  // Only host:port goes into the holder lists fetchers dial.
  for (const char* address : {"unix:/tmp/x", "not an address", "127.0.0.1:99999"}) {
    Announcement bad = Peer(id, "a", {});
    bad.address = address;
    EXPECT_THAT(directory_->Announce(bad),
                StatusIs(absl::StatusCode::kInvalidArgument, "announce from a: address '"))
        << address;
  }
  // Nothing from a request is echoed whole.
  EXPECT_THAT(
      std::string(directory_->Announce(Peer(std::string(1 << 20, 's'), "a", {})).message()).size(),
      ::testing::Lt(200u));
  EXPECT_THAT(directory_->Locate(id, {ImageId(0)}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "image id 0"));
}

TEST_P(DirectoryTest, PeersPerSceneAreBoundedButExpiredLeasesMakeRoom) {
  const std::string id = PublishScene();
  for (const char* peer : {"a", "b", "c"})
    ASSERT_TRUE(directory_->Announce(Peer(id, peer, {})).ok());
  EXPECT_THAT(directory_->Announce(Peer(id, "d", {})),
              StatusIs(absl::StatusCode::kResourceExhausted, "limit of 3 live peers"));
  EXPECT_TRUE(directory_->Announce(Peer(id, "a", {ImageId(1)})).ok());  // renewal is fine
  now_ += absl::Seconds(11);
  EXPECT_TRUE(directory_->Announce(Peer(id, "d", {})).ok());
}

// Two trackers on one store (for memory: one directory, trivially) see one
// world: what one is told, the other answers.
TEST_P(DirectoryTest, TwoTrackersOnOneStoreGiveTheSameAnswers) {
  Directory* other = OpenAnother();
  const std::string id = PublishScene();
  EXPECT_EQ(*other->GetManifest(id), "manifest-bytes");
  ASSERT_TRUE(directory_->Announce(Peer(id, "a", {ImageId(1), ImageId(2)})).ok());
  ASSERT_TRUE(other->Announce(Peer(id, "b", {ImageId(2)})).ok());
  for (Directory* tracker : {directory_, other}) {
    auto holders = tracker->Locate(id, {ImageId(1), ImageId(2)});
    ASSERT_TRUE(holders.ok()) << holders.status();
    ASSERT_EQ((*holders)[ImageId(2)].size(), 2u);
    EXPECT_EQ((*holders)[ImageId(2)][0].peer_id, "a");
    EXPECT_EQ((*holders)[ImageId(2)][0].address, "a.local:7701");
    EXPECT_EQ((*holders)[ImageId(2)][0].last_seen, now_);
    EXPECT_EQ((*holders)[ImageId(2)][1].peer_id, "b");
    ASSERT_EQ(tracker->ListScenes()->size(), 1u);
    EXPECT_EQ((*tracker->ListScenes())[0].live_peers, 2u);
  }
  ASSERT_TRUE(other->Leave(id, "a").ok());
  EXPECT_TRUE((*directory_->Locate(id, {ImageId(1)}))[ImageId(1)].empty());
  // The name is owned across trackers too.
  EXPECT_THAT(other->Publish("corridor", "forged", {ImageId(1)}, "", "evil").status(),
              StatusIs(absl::StatusCode::kPermissionDenied, "belongs to another publisher"));
}

// Publishing a name is atomic: two trackers racing to publish each name for
// different owners give it to exactly one of them.
TEST_P(DirectoryTest, ANameRacedByTwoOwnersHasExactlyOneWinner) {
  constexpr int kNames = 12;  // under the quota of 16 names per owner
  std::array<std::array<absl::StatusCode, kNames>, 2> codes;
  RaceTwoTrackers([&](int side, Directory* tracker) {
    for (int k = 0; k < kNames; ++k) {
      codes[side][k] = tracker
                           ->Publish(absl::StrCat("name-", k), absl::StrCat("bytes-", k, "-", side),
                                     {ImageId(1)}, "", absl::StrCat("owner-", side))
                           .status()
                           .code();
    }
  });
  for (int k = 0; k < kNames; ++k) {
    EXPECT_EQ((codes[0][k] == absl::StatusCode::kOk) + (codes[1][k] == absl::StatusCode::kOk), 1)
        << "name-" << k;
    for (const auto& side : codes) {
      EXPECT_THAT(side[k],
                  ::testing::AnyOf(absl::StatusCode::kOk, absl::StatusCode::kPermissionDenied));
    }
  }
  EXPECT_EQ(directory_->ListScenes()->size(), static_cast<size_t>(kNames));
}

// The live-peer bound holds when two trackers take the last slots at once.
TEST_P(DirectoryTest, PeersPerSceneBoundHoldsUnderRacingTrackers) {
  const std::string id = PublishScene();
  std::array<int, 2> accepted = {0, 0};
  RaceTwoTrackers([&](int side, Directory* tracker) {
    for (int k = 0; k < 10; ++k) {
      accepted[side] +=
          tracker->Announce(Peer(id, absl::StrCat("p", side, "-", k), {ImageId(1)})).ok();
    }
  });
  EXPECT_EQ(accepted[0] + accepted[1], 3);
  EXPECT_EQ((*directory_->Locate(id, {ImageId(1)}))[ImageId(1)].size(), 3u);
}

// Redis down: every call answers UNAVAILABLE naming the store, and the
// directory reconnects once it is back (empty: this Redis keeps nothing).
TEST(RedisDirectoryTest, AStoreThatIsDownIsUnavailableThenReconnects) {
  if (testing::RedisServer::Binary().empty()) GTEST_SKIP() << "redis-server is not installed";
  testing::RedisServer redis;
  auto directory = OpenDirectory(redis.store());
  ASSERT_TRUE(directory.ok()) << directory.status();
  ASSERT_TRUE((*directory)->Publish("corridor", "bytes", {ImageId(1)}).ok());
  redis.Stop();
  const std::string store = redis.store();
  EXPECT_THAT((*directory)->Publish("corridor", "bytes", {ImageId(1)}).status(),
              StatusIs(absl::StatusCode::kUnavailable, store));
  EXPECT_THAT((*directory)->ListScenes().status(), StatusIs(absl::StatusCode::kUnavailable, store));
  EXPECT_THAT((*directory)->Locate(Sha256Hex("bytes"), {ImageId(1)}).status(),
              StatusIs(absl::StatusCode::kUnavailable, store));
  EXPECT_THAT(OpenDirectory(store).status(), StatusIs(absl::StatusCode::kUnavailable, store));
  redis.Start();
  EXPECT_TRUE((*directory)->Publish("corridor", "bytes", {ImageId(1)}).ok());
  EXPECT_EQ(*(*directory)->GetManifest(Sha256Hex("bytes")), "bytes");
}

TEST(OpenDirectoryTest, BadStoresAreRefusedWithTheForms) {
  for (const char* store : {"redis", "redis://nohost", "redis://h:0", "redis://h:1/x",
                            "unix://relative.sock", "mysql://h:1"}) {
    EXPECT_THAT(OpenDirectory(store).status(),
                StatusIs(absl::StatusCode::kInvalidArgument, "store '"))
        << store;
  }
}

// The memory store with a state file: the scenes and their owners live on in
// it, the leases do not.
TEST(MemoryStateTest, ScenesAndOwnersComeBackFromTheStateFileLeasesDoNot) {
  testing::TempDir dir;
  DirectorySettings settings;
  settings.state_file = dir.path() / "tracker.state";
  std::string id;
  {
    auto first = OpenDirectory("memory", settings);
    ASSERT_TRUE(first.ok()) << first.status();
    id = *(*first)->Publish("corridor", "honest-manifest", {ImageId(1), ImageId(2)}, "", "origin");
    ASSERT_TRUE((*first)->Publish("junk", "junk", {ImageId(1)}, "", "evil").ok());
    Announcement a;
    a.scene_id = id;
    a.peer_id = "peer-0";
    a.address = "127.0.0.1:7701";
    a.held = {ImageId(1)};
    ASSERT_TRUE((*first)->Announce(a).ok());
  }
  auto second = OpenDirectory("memory", settings);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(*(*second)->GetManifest(id), "honest-manifest");
  EXPECT_EQ((*second)->ListScenes()->size(), 2u);
  EXPECT_THAT((*second)->Publish("corridor", "forged-manifest", {ImageId(1)}, "", "evil").status(),
              StatusIs(absl::StatusCode::kPermissionDenied, "corridor"));
  EXPECT_TRUE((*(*second)->Locate(id, {ImageId(1)}))[ImageId(1)].empty());

  // A file that is not one, or whose manifest is not its id's, is refused
  // naming it.
  ASSERT_TRUE(WriteFileAtomic(settings.state_file, "not a state").ok());
  EXPECT_THAT(OpenDirectory("memory", settings).status(),
              StatusIs(absl::StatusCode::kDataLoss, settings.state_file.string()));
  // A state file that cannot be written: the publish fails and keeps nothing.
  DirectorySettings unwritable;
  unwritable.state_file = dir.path() / "missing" / "tracker.state";
  auto third = OpenDirectory("memory", unwritable);
  ASSERT_TRUE(third.ok()) << third.status();
  EXPECT_FALSE((*third)->Publish("corridor", "honest-manifest", {ImageId(1)}, "", "origin").ok());
  EXPECT_TRUE((*third)->ListScenes()->empty());
  // Redis keeps its state itself.
  EXPECT_THAT(OpenDirectory("redis://h:1", settings).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "only the memory store"));
}

INSTANTIATE_TEST_SUITE_P(Stores, DirectoryTest, testing::AllStores(), testing::StoreName);

}  // namespace
}  // namespace ibr
