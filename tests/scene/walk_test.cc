#include "scene/walk.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scene/ranking.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;

class WalkTest : public ::testing::Test {
 protected:
  WalkTest() : manifest_(WriteTinyScene(dir_.path(), 5)) {}
  TempDir dir_;
  SceneManifest manifest_;
};

TEST_F(WalkTest, SeedWalkRunsFromTheFirstReferenceToTheLast) {
  auto walk = MakeWalk(manifest_, "seed", 9, 1);
  ASSERT_TRUE(walk.ok());
  ASSERT_EQ(walk->size(), 9u);
  const auto centre = [](const Rigid3d& p) { return ReferencePoseOf(p).centre; };
  EXPECT_TRUE(centre(walk->front()).isApprox(centre(manifest_.images.front().cam_from_world)));
  EXPECT_TRUE(centre(walk->back()).isApprox(centre(manifest_.images.back().cam_from_world)));
  // Frame 2 of 9 over 4 segments is reference 1 exactly.
  EXPECT_TRUE(centre((*walk)[2]).isApprox(centre(manifest_.images[1].cam_from_world)));
}

TEST_F(WalkTest, OrbitLooksAtOnePointAndRandomStaysNearTheReferences) {
  auto orbit = MakeWalk(manifest_, "orbit", 12, 1);
  ASSERT_TRUE(orbit.ok());
  const double focus = std::sqrt(manifest_.depth_range.near * manifest_.depth_range.far);
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  for (const auto& image : manifest_.images) {
    const ReferencePose p = ReferencePoseOf(image.cam_from_world);
    target += (p.centre + focus * p.forward) / manifest_.images.size();
  }
  for (const Rigid3d& pose : *orbit) {
    const ReferencePose p = ReferencePoseOf(pose);
    EXPECT_GT(p.forward.dot((target - p.centre).normalized()), 0.9999);
  }
  // The tiny scene's centres lie on x in [0, 2], 0.5 apart: the random walk
  // keeps within their bounding box grown by one baseline.
  auto random = MakeWalk(manifest_, "random", 200, 7);
  ASSERT_TRUE(random.ok());
  const Eigen::Vector3d lo(-0.5, -0.5, -0.5), hi(2.5, 0.5, 0.5);
  for (const Rigid3d& pose : *random) {
    const Eigen::Vector3d c = ReferencePoseOf(pose).centre;
    EXPECT_TRUE((c.array() >= lo.array() - 1e-9).all() && (c.array() <= hi.array() + 1e-9).all())
        << c.transpose();
  }
  EXPECT_THAT(MakeWalk(manifest_, "spiral", 3, 1).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "unknown walk 'spiral'"));
}

}  // namespace
}  // namespace ibr
