#include "render/scene_depth.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "common/fs.h"
#include "scene/io/depth_io.h"
#include "scene/io/synth.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

class SceneDepthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SynthOptions synth;
    synth.preset = "forward";
    synth.width = 64;
    synth.height = 48;
    synth.supersample = 1;
    synth.out = dir_.path() / "scene";
    ASSERT_TRUE(WriteSynthScene(synth).ok());
  }
  fs::path scene_dir() const { return dir_.path() / "scene"; }
  SceneManifest Manifest() const {
    auto scene = LoadScene(scene_dir());
    EXPECT_TRUE(scene.ok()) << scene.status();
    return scene->manifest;
  }

  TempDir dir_;
};

TEST_F(SceneDepthTest, WritesEveryMapOnceAndKeepsThemWhenCurrent) {
  int calls = 0;
  SceneDepthOptions options;
  options.progress = [&](int done, int total) {
    ++calls;
    EXPECT_LE(done, total);
  };
  auto first = ComputeSceneDepth(scene_dir(), options);
  ASSERT_TRUE(first.ok()) << first.status();
  const SceneManifest manifest = Manifest();
  const int n = static_cast<int>(manifest.images.size());
  EXPECT_EQ(first->computed, n);
  EXPECT_EQ(calls, n);
  EXPECT_GT(first->confident, 0.2);
  for (const ReferenceImage& image : manifest.images) {
    ASSERT_TRUE(image.depth.has_value()) << image.name;
    EXPECT_TRUE(fs::exists(scene_dir() / "depth" / DepthMapName(image.id)));
  }
  auto again = ComputeSceneDepth(scene_dir(), options);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->computed, 0);
  EXPECT_EQ(again->kept, n);
  EXPECT_EQ(SceneIdOf(Manifest()), SceneIdOf(manifest));
}

TEST_F(SceneDepthTest, IsDeterministicWhateverTheThreads) {
  SceneDepthOptions options;
  options.jobs = 1;
  ASSERT_TRUE(ComputeSceneDepth(scene_dir(), options).ok());
  const std::string one = SceneIdOf(Manifest());
  options.jobs = 2;
  options.force = true;
  auto forced = ComputeSceneDepth(scene_dir(), options);
  ASSERT_TRUE(forced.ok()) << forced.status();
  EXPECT_EQ(forced->kept, 0);
  EXPECT_EQ(SceneIdOf(Manifest()), one);
}

TEST_F(SceneDepthTest, RecomputesOnlyMissingCorruptAndStaleMaps) {
  ASSERT_TRUE(ComputeSceneDepth(scene_dir(), {}).ok());
  SceneManifest manifest = Manifest();
  const int n = static_cast<int>(manifest.images.size());
  fs::remove(scene_dir() / "depth" / DepthMapName(manifest.images[0].id));
  ASSERT_TRUE(
      WriteFileAtomic(scene_dir() / "depth" / DepthMapName(manifest.images[1].id), "x").ok());
  auto repaired = ComputeSceneDepth(scene_dir(), {});
  ASSERT_TRUE(repaired.ok()) << repaired.status();
  EXPECT_EQ(repaired->computed, 2);
  EXPECT_EQ(repaired->kept, n - 2);
  // A changed image makes its own map and those it was a neighbour of stale.
  manifest = Manifest();
  manifest.images[5].cam_from_world.translation.x() += 0.01;
  ASSERT_TRUE(WriteManifest(scene_dir(), manifest).ok());
  auto moved = ComputeSceneDepth(scene_dir(), {});
  ASSERT_TRUE(moved.ok()) << moved.status();
  EXPECT_GE(moved->computed, 2);
  EXPECT_LT(moved->computed, n);
  EXPECT_EQ(moved->computed + moved->kept, n);
}

TEST_F(SceneDepthTest, ShippedMapsAreConfidentOnlyWhereTheyHaveDepth) {
  ASSERT_TRUE(ComputeSceneDepth(scene_dir(), {}).ok());
  auto scene = LoadScene(scene_dir());
  ASSERT_TRUE(scene.ok());
  auto map = LoadDepthMap(*scene, scene->manifest.images[3]);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(cv::countNonZero((map->depth > 0) != (map->confidence > 0)), 0);
  EXPECT_GT(cv::countNonZero(map->depth > 0), 0);
}

TEST_F(SceneDepthTest, RefusesBadOptionsByName) {
  SceneDepthOptions options;
  options.jobs = -1;
  EXPECT_THAT(ComputeSceneDepth(scene_dir(), options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "SceneDepthOptions.jobs"));
  options.jobs = 0;
  options.depth.neighbours = 0;
  EXPECT_THAT(ComputeSceneDepth(scene_dir(), options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "neighbours"));
  EXPECT_THAT(ComputeSceneDepth(dir_.path() / "nothing", {}).status(),
              StatusIs(absl::StatusCode::kNotFound, "scene.json"));
}

}  // namespace
}  // namespace ibr
