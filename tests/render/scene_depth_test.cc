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

TEST_F(SceneDepthTest, SummarisesEveryComputedMapAsShipped) {
  auto report = ComputeSceneDepth(scene_dir(), {});
  ASSERT_TRUE(report.ok()) << report.status();
  auto scene = LoadScene(scene_dir());
  ASSERT_TRUE(scene.ok());
  ASSERT_EQ(report->maps.size(), scene->manifest.images.size());
  for (size_t i = 0; i < report->maps.size(); ++i) {
    const ReferenceDepthSummary& m = report->maps[i];
    const ReferenceImage& image = scene->manifest.images[i];
    EXPECT_EQ(m.id, image.id);
    EXPECT_EQ(m.name, image.name);
    auto map = LoadDepthMap(*scene, image);
    ASSERT_TRUE(map.ok()) << map.status();
    EXPECT_DOUBLE_EQ(m.dense, cv::countNonZero(map->depth > 0) / static_cast<double>(map->depth.total()));
    EXPECT_NEAR(m.estimated + m.fused + m.completed, m.dense, 1e-9);
    EXPECT_GT(m.neighbours, 0);
    // A ray-traced scene is calibrated exactly: a fraction of a pixel.
    EXPECT_GE(m.reprojection_px, 0);
    EXPECT_LT(m.reprojection_px, 1.0);
    EXPECT_EQ(m.warning.empty(), m.dense >= kMinDenseShare) << m.warning;
  }
  // Nothing computed, nothing summarised.
  auto again = ComputeSceneDepth(scene_dir(), {});
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->maps.empty());
}

TEST(SparseDepthCause, NamesWhatWasMeasuredWrong) {
  ReferenceDepthSummary s;
  s.neighbours = 1;
  s.reprojection_px = 0.2;
  s.textured = 0.9;
  EXPECT_THAT(SparseDepthCause(s), ::testing::HasSubstr("only 1 neighbour that sees it"));
  s.neighbours = 4;
  s.reprojection_px = 3.2;
  EXPECT_THAT(SparseDepthCause(s), ::testing::HasSubstr("calibration: its depth and its neighbours' disagree by 3.2 px"));
  s.reprojection_px = 0.2;
  s.textured = 0.25;
  EXPECT_THAT(SparseDepthCause(s), ::testing::HasSubstr("little texture: 75% of its pixels"));
  s.textured = 0.9;
  EXPECT_THAT(SparseDepthCause(s), ::testing::HasSubstr("neighbours disagree"));
}

TEST_F(SceneDepthTest, EstimatesAtMaxSizeAndShipsFullSizeMaps) {
  SceneDepthOptions options;
  options.max_size = 32;
  auto small = ComputeSceneDepth(scene_dir(), options);
  ASSERT_TRUE(small.ok()) << small.status();
  auto scene = LoadScene(scene_dir());
  ASSERT_TRUE(scene.ok());
  const std::string small_id = SceneIdOf(scene->manifest);
  auto map = LoadDepthMap(*scene, scene->manifest.images[2]);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(map->depth.cols, 64);
  EXPECT_EQ(map->depth.rows, 48);
  // Estimated on a 32x24 grid: every depth repeats in 2x2 blocks.
  const cv::Mat& d = map->depth;
  int blocks = 0, uniform = 0;
  for (int r = 0; r + 1 < d.rows; r += 2) {
    for (int c = 0; c + 1 < d.cols; c += 2) {
      ++blocks;
      const float v = d.at<float>(r, c);
      uniform += d.at<float>(r, c + 1) == v && d.at<float>(r + 1, c) == v &&
                 d.at<float>(r + 1, c + 1) == v;
    }
  }
  EXPECT_GT(uniform, 0.9 * blocks);
  // Another size is another input: every map is recomputed.
  options.max_size = 0;
  auto full = ComputeSceneDepth(scene_dir(), options);
  ASSERT_TRUE(full.ok());
  EXPECT_EQ(full->kept, 0);
  EXPECT_NE(SceneIdOf(Manifest()), small_id);
  options.max_size = 8;
  EXPECT_THAT(ComputeSceneDepth(scene_dir(), options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "SceneDepthOptions.max_size"));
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
