#include "render/foreground_mask.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "render/scene_depth.h"
#include "scene/io/depth_io.h"
#include "scene/io/mask_io.h"
#include "scene/io/synth.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::TempDir;

constexpr auto kNoSurface = static_cast<uchar>(DepthProvenance::kNoSurface);
constexpr auto kEstimated = static_cast<uchar>(DepthProvenance::kEstimated);

TEST(ApplyForegroundMask, MakesTheBackgroundNoSurfaceAndLeavesTheRest) {
  ReferenceDepth map;
  map.depth = cv::Mat(4, 6, CV_32FC1, cv::Scalar(2.0f));
  map.confidence = cv::Mat(4, 6, CV_32FC1, cv::Scalar(0.8f));
  map.confidence.at<float>(3, 5) = 0;
  cv::Mat mask(4, 6, CV_8UC1, cv::Scalar(kMaskForeground));
  mask.colRange(0, 2).setTo(kMaskBackground);
  ApplyForegroundMask(mask, map);
  ASSERT_EQ(map.provenance.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero((map.provenance == kNoSurface) != (mask == kMaskBackground)), 0);
  EXPECT_EQ(cv::countNonZero(map.depth.colRange(0, 2)), 0);
  EXPECT_EQ(cv::countNonZero(map.confidence.colRange(0, 2)), 0);
  EXPECT_EQ(map.provenance.at<uchar>(1, 3), kEstimated);
  EXPECT_FLOAT_EQ(map.depth.at<float>(1, 3), 2.0f);
  EXPECT_EQ(map.provenance.at<uchar>(3, 5), static_cast<uchar>(DepthProvenance::kNone));
  ReferenceDepth untouched = map;
  ApplyForegroundMask(cv::Mat(), untouched);
  EXPECT_EQ(cv::countNonZero(untouched.depth != map.depth), 0);
}

// `ibr scene depth` on a scene whose reference 3 has a mask: its background
// has no surface, exactly, and fusion and completion leave it so; what is
// inside the mask is as estimated without it; a changed mask makes the map
// stale, an unchanged one keeps it.
class SceneDepthWithMask : public ::testing::Test {
 protected:
  void SetUp() override {
    SynthOptions synth;
    synth.preset = "forward";
    synth.width = 64;
    synth.height = 48;
    synth.supersample = 1;
    synth.out = dir();
    ASSERT_TRUE(WriteSynthScene(synth).ok());
  }
  fs::path dir() const { return dir_.path() / "scene"; }
  void WriteMaskOf(size_t index, int background_columns) {
    auto scene = LoadScene(dir());
    ASSERT_TRUE(scene.ok()) << scene.status();
    cv::Mat mask(48, 64, CV_8UC1, cv::Scalar(kMaskForeground));
    mask.colRange(0, background_columns).setTo(kMaskBackground);
    ASSERT_TRUE(WriteMask(dir() / kMasksDirName, mask, scene->manifest.images[index]).ok());
    ASSERT_TRUE(WriteManifest(dir(), scene->manifest).ok());
  }
  DepthMap MapOf(size_t index) const {
    auto scene = LoadScene(dir());
    EXPECT_TRUE(scene.ok()) << scene.status();
    auto map = LoadDepthMap(*scene, scene->manifest.images[index]);
    EXPECT_TRUE(map.ok()) << map.status();
    return *map;
  }

  TempDir dir_;
};

TEST_F(SceneDepthWithMask, TheBackgroundHasNoSurfaceExactlyAndTheRestIsAsEstimated) {
  ASSERT_TRUE(ComputeSceneDepth(dir(), {}).ok());
  const DepthMap before = MapOf(3);
  WriteMaskOf(3, 20);
  // Every map anew, as the first time: a kept neighbour would take part in
  // the consistency check as shipped, not as estimated.
  SceneDepthOptions force;
  force.force = true;
  ASSERT_TRUE(ComputeSceneDepth(dir(), force).ok());
  const DepthMap after = MapOf(3);
  const cv::Mat no_surface = after.provenance == kNoSurface;
  EXPECT_EQ(cv::countNonZero(no_surface), 20 * 48);
  EXPECT_EQ(cv::countNonZero(no_surface.colRange(0, 20)), 20 * 48);
  EXPECT_EQ(cv::countNonZero(after.depth.colRange(0, 20)), 0);
  // Where the unmasked map had depth there, the mask is what took it away.
  EXPECT_GT(cv::countNonZero(before.depth.colRange(0, 20)), 0);
  // Inside the mask, what was estimated is still, with the same depth.
  const cv::Mat estimated = (before.provenance == kEstimated);
  const cv::Mat inside = estimated.colRange(20, 64);
  EXPECT_GT(cv::countNonZero(inside), 0);
  EXPECT_EQ(cv::countNonZero(inside & (after.provenance.colRange(20, 64) != kEstimated)), 0);
  EXPECT_EQ(cv::countNonZero(inside & (after.depth.colRange(20, 64) !=
                                       before.depth.colRange(20, 64))),
            0);
}

// PatchMatch's geometric refinement makes its maps anew: the mask still
// holds in what is shipped, and fusion and completion leave it alone.
TEST_F(SceneDepthWithMask, PatchMatchKeepsTheBackgroundFreeOfSurface) {
  WriteMaskOf(3, 20);
  SceneDepthOptions options;
  options.depth.estimator = DepthEstimator::kPatchMatch;
  ASSERT_TRUE(ComputeSceneDepth(dir(), options).ok());
  const DepthMap map = MapOf(3);
  EXPECT_EQ(cv::countNonZero(map.provenance == kNoSurface), 20 * 48);
  EXPECT_EQ(cv::countNonZero(map.depth.colRange(0, 20)), 0);
  EXPECT_GT(cv::countNonZero(map.depth.colRange(20, 64)), 0);
}

TEST_F(SceneDepthWithMask, AChangedMaskMakesTheMapStale) {
  WriteMaskOf(3, 20);
  ASSERT_TRUE(ComputeSceneDepth(dir(), {}).ok());
  auto kept = ComputeSceneDepth(dir(), {});
  ASSERT_TRUE(kept.ok()) << kept.status();
  EXPECT_EQ(kept->computed, 0);
  WriteMaskOf(3, 10);
  auto changed = ComputeSceneDepth(dir(), {});
  ASSERT_TRUE(changed.ok()) << changed.status();
  EXPECT_GE(changed->computed, 1);
  EXPECT_LT(changed->computed, 20);
  EXPECT_EQ(cv::countNonZero(MapOf(3).provenance == kNoSurface), 10 * 48);
}

}  // namespace
}  // namespace ibr
