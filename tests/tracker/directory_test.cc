#include "tracker/directory.h"

#include <glog/logging.h>
#include <gtest/gtest.h>

#include "common/sha256.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

class DirectoryTest : public ::testing::Test {
 protected:
  DirectoryTest() : directory_(Settings(), [this] { return now_; }) {}

  static DirectorySettings Settings() {
    DirectorySettings settings;
    settings.lease_ttl = absl::Seconds(10);
    settings.max_peers_per_scene = 3;
    return settings;
  }

  std::string PublishScene() {
    auto id = directory_.Publish("corridor", "manifest-bytes",
                                 {ImageId(1), ImageId(2), ImageId(3)});
    CHECK(id.ok()) << id.status();
    return *id;
  }

  Announcement Peer(const std::string& scene_id, const std::string& peer_id,
                    std::vector<ImageId> held) {
    return {scene_id, peer_id, peer_id + ".local:7701", PeerRole::kPeer, std::move(held), 0};
  }

  absl::Time now_ = absl::FromUnixSeconds(1000);
  Directory directory_;
};

TEST_F(DirectoryTest, SceneIdIsTheHashOfTheManifest) {
  const std::string id = PublishScene();
  EXPECT_EQ(id, Sha256Hex("manifest-bytes"));
  EXPECT_EQ(*directory_.GetManifest(id), "manifest-bytes");
  EXPECT_EQ(*directory_.Publish("corridor", "manifest-bytes", {ImageId(1)}), id);  // idempotent
  ASSERT_EQ(directory_.ListScenes().size(), 1u);
  EXPECT_EQ(directory_.ListScenes()[0].images, 3u);
}

TEST_F(DirectoryTest, ManifestConflictingWithItsIdIsRefused) {
  EXPECT_THAT(directory_.Publish("x", "other-bytes", {ImageId(1)}, Sha256Hex("manifest-bytes"))
                  .status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "does not match the manifest"));
}

TEST_F(DirectoryTest, LocateListsLiveHoldersOnly) {
  const std::string id = PublishScene();
  ASSERT_TRUE(directory_.Announce(Peer(id, "a", {ImageId(1), ImageId(2)})).ok());
  now_ += absl::Seconds(6);
  ASSERT_TRUE(directory_.Announce(Peer(id, "b", {ImageId(2)})).ok());
  auto holders = directory_.Locate(id, {ImageId(1), ImageId(2), ImageId(3)});
  ASSERT_TRUE(holders.ok());
  EXPECT_EQ((*holders)[ImageId(1)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(2)].size(), 2u);
  EXPECT_TRUE((*holders)[ImageId(3)].empty());
  // a's lease (10 s) runs out; b's does not.
  now_ += absl::Seconds(5);
  holders = directory_.Locate(id, {ImageId(1), ImageId(2)});
  ASSERT_TRUE(holders.ok());
  EXPECT_TRUE((*holders)[ImageId(1)].empty());
  ASSERT_EQ((*holders)[ImageId(2)].size(), 1u);
  EXPECT_EQ((*holders)[ImageId(2)][0].peer_id, "b");
}

TEST_F(DirectoryTest, LeaveIsImmediateAndAnnounceReplacesHoldings) {
  const std::string id = PublishScene();
  ASSERT_TRUE(directory_.Announce(Peer(id, "a", {ImageId(1)})).ok());
  ASSERT_TRUE(directory_.Announce(Peer(id, "a", {ImageId(3)})).ok());
  auto holders = directory_.Locate(id, {ImageId(1), ImageId(3)});
  EXPECT_TRUE((*holders)[ImageId(1)].empty());
  EXPECT_EQ((*holders)[ImageId(3)].size(), 1u);
  directory_.Leave(id, "a");
  holders = directory_.Locate(id, {ImageId(3)});
  EXPECT_TRUE((*holders)[ImageId(3)].empty());
}

TEST_F(DirectoryTest, BadAnnouncementsAreRefusedWithAMessage) {
  const std::string id = PublishScene();
  EXPECT_THAT(directory_.Announce(Peer(id, "a", {ImageId(9)})),
              StatusIs(absl::StatusCode::kInvalidArgument, "image id 9 is not in scene"));
  EXPECT_THAT(directory_.Announce(Peer("nope", "a", {})),
              StatusIs(absl::StatusCode::kNotFound, "no scene published with id nope"));
  EXPECT_THAT(directory_.Announce(Peer(id, "", {})),
              StatusIs(absl::StatusCode::kInvalidArgument, "peer_id is empty"));
  // Only host:port goes into the holder lists fetchers dial.
  for (const char* address : {"unix:/tmp/x", "not an address", "127.0.0.1:99999"}) {
    Announcement bad = Peer(id, "a", {});
    bad.address = address;
    EXPECT_THAT(directory_.Announce(bad),
                StatusIs(absl::StatusCode::kInvalidArgument, "announce from a: address '"))
        << address;
  }
  // Nothing from a request is echoed whole.
  EXPECT_THAT(std::string(directory_.Announce(Peer(std::string(1 << 20, 's'), "a", {}))
                              .message())
                  .size(),
              ::testing::Lt(200u));
  EXPECT_THAT(directory_.Locate(id, {ImageId(0)}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "image id 0"));
}

TEST_F(DirectoryTest, PeersPerSceneAreBoundedButExpiredLeasesMakeRoom) {
  const std::string id = PublishScene();
  for (const char* peer : {"a", "b", "c"})
    ASSERT_TRUE(directory_.Announce(Peer(id, peer, {})).ok());
  EXPECT_THAT(directory_.Announce(Peer(id, "d", {})),
              StatusIs(absl::StatusCode::kResourceExhausted, "limit of 3 live peers"));
  EXPECT_TRUE(directory_.Announce(Peer(id, "a", {ImageId(1)})).ok());  // renewal is fine
  now_ += absl::Seconds(11);
  EXPECT_TRUE(directory_.Announce(Peer(id, "d", {})).ok());
}

}  // namespace
}  // namespace ibr
