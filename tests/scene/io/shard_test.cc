#include "scene/io/shard.h"

#include <set>

#include <gtest/gtest.h>

#include "common/fs.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyDepthMaps;
using ::ibr::testing::WriteTinyScene;

ShardOptions Options(const fs::path& scene, int peers, int replication, const fs::path& out) {
  ShardOptions options;
  options.scene = scene;
  options.peers = peers;
  options.replication = replication;
  options.out = out;
  return options;
}

TEST(PlanShards, EveryImageOnExactlyReplicationShards) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyScene(dir.path(), 7);
  const auto shards = PlanShards(manifest, 3, 2);
  ASSERT_EQ(shards.size(), 3u);
  std::map<ImageId, int> copies;
  for (const auto& shard : shards) {
    EXPECT_GE(shard.size(), 4u);  // 7 * 2 / 3, rounded either way
    EXPECT_LE(shard.size(), 5u);
    for (ImageId id : shard) ++copies[id];
  }
  ASSERT_EQ(copies.size(), 7u);
  for (const auto& [id, n] : copies) EXPECT_EQ(n, 2) << id;
}

TEST(WriteShards, WritesLoadableShardsWithTheFullManifest) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyScene(dir / "scene", 5);
  ShardOptions options = Options(dir / "scene", 2, 1, dir / "shards");
  auto shards = WriteShards(options);
  ASSERT_TRUE(shards.ok()) << shards.status();
  std::set<ImageId> union_of_shards;
  for (int k = 0; k < 2; ++k) {
    LoadSceneOptions load;
    load.require_all_images = false;
    auto shard = LoadScene(dir / "shards" / ("shard-" + std::to_string(k)), load);
    ASSERT_TRUE(shard.ok()) << shard.status();
    EXPECT_EQ(SceneIdOf(shard->manifest), SceneIdOf(manifest));
    EXPECT_EQ(shard->present, (*shards)[k]);
    union_of_shards.insert(shard->present.begin(), shard->present.end());
  }
  EXPECT_EQ(union_of_shards.size(), 5u);
}

TEST(WriteShards, CarriesEachImagesDepthMapWithIt) {
  TempDir dir;
  WriteTinyDepthMaps(dir / "scene", WriteTinyScene(dir / "scene", 4));
  auto shards = WriteShards(Options(dir / "scene", 2, 1, dir / "shards"));
  ASSERT_TRUE(shards.ok()) << shards.status();
  for (int k = 0; k < 2; ++k) {
    LoadSceneOptions load;
    load.require_all_images = false;
    auto shard = LoadScene(dir / "shards" / ("shard-" + std::to_string(k)), load);
    ASSERT_TRUE(shard.ok()) << shard.status();
    EXPECT_EQ(shard->depth_present, (*shards)[k]);
    EXPECT_TRUE(shard->warnings.empty());
  }
}

TEST(WriteShards, RejectsBadCounts) {
  TempDir dir;
  WriteTinyScene(dir / "scene", 2);
  EXPECT_THAT(WriteShards(Options(dir / "scene", 2, 3, dir / "out")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "ShardOptions.replication 3"));
  EXPECT_THAT(WriteShards(Options(dir / "scene", 0, 1, dir / "out")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "ShardOptions.peers 0"));
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace ibr
