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

TEST_F(WalkTest, OrbitLooksAtOnePointAndTheWalkStaysNearTheReferences) {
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
  auto random = MakeWalk(manifest_, "walk", 200, 7);
  ASSERT_TRUE(random.ok());
  const Eigen::Vector3d lo(-0.5, -0.5, -0.5), hi(2.5, 0.5, 0.5);
  for (const Rigid3d& pose : *random) {
    const Eigen::Vector3d c = ReferencePoseOf(pose).centre;
    EXPECT_TRUE((c.array() >= lo.array() - 1e-9).all() && (c.array() <= hi.array() + 1e-9).all())
        << c.transpose();
  }
  EXPECT_THAT(MakeWalk(manifest_, "random", 3, 1).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "unknown camera path 'random'"));
}

// Twelve references on a ring of radius 3, 1 above the point (5, 0, 2) they
// all look at, as a 360-degree capture is taken (y down).
SceneManifest RingCapture() {
  SceneManifest manifest;
  const Eigen::Vector3d target(5, 0, 2);
  for (int i = 0; i < 12; ++i) {
    const double a = 2 * M_PI * i / 12;
    const Eigen::Vector3d centre = target + Eigen::Vector3d(3 * std::cos(a), -1, 3 * std::sin(a));
    const Eigen::Vector3d z = (target - centre).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    Eigen::Matrix3d world_from_cam;
    world_from_cam << x, z.cross(x), z;
    ReferenceImage image;
    image.id = ImageId(i + 1);
    image.cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose());
    image.cam_from_world.translation = -(image.cam_from_world.rotation * centre);
    image.depth_range = {1, 6};
    manifest.images.push_back(image);
  }
  manifest.depth_range = {1, 6};
  return manifest;
}

TEST(Walk, OrbitCirclesThePointA360CaptureLooksAt) {
  const SceneManifest manifest = RingCapture();
  auto orbit = MakeWalk(manifest, "orbit", 36, 1);
  ASSERT_TRUE(orbit.ok());
  const Eigen::Vector3d target(5, 0, 2);
  EXPECT_TRUE(ReferencePoseOf(orbit->front())
                  .centre.isApprox(ReferencePoseOf(manifest.images[0].cam_from_world).centre))
      << "starts at the first reference";
  for (const Rigid3d& pose : *orbit) {
    const ReferencePose p = ReferencePoseOf(pose);
    EXPECT_GT(p.forward.dot((target - p.centre).normalized()), 0.9999) << p.centre.transpose();
    EXPECT_NEAR(p.centre.y(), -1, 1e-9);
    EXPECT_NEAR((p.centre - target).norm(), std::sqrt(10.0), 1e-9);
  }
}

TEST_F(WalkTest, InterpolatePassesThroughEveryReferenceSmoothly) {
  auto path = MakeWalk(manifest_, "interpolate", 81, 1);
  ASSERT_TRUE(path.ok());
  ASSERT_EQ(path->size(), 81u);
  const auto centre = [](const Rigid3d& p) { return ReferencePoseOf(p).centre; };
  EXPECT_TRUE(centre(path->front()).isApprox(centre(manifest_.images.front().cam_from_world)));
  EXPECT_TRUE(centre(path->back()).isApprox(centre(manifest_.images.back().cam_from_world)));
  // The tiny scene's references are evenly spaced on a line, facing alike:
  // the spline is the line, walked at an even pace (2 units in 80 steps),
  // meeting each reference on a frame.
  for (size_t f = 1; f < path->size(); ++f) {
    EXPECT_NEAR((centre((*path)[f]) - centre((*path)[f - 1])).norm(), 0.025, 1e-6) << f;
  }
  EXPECT_TRUE(centre((*path)[20]).isApprox(centre(manifest_.images[1].cam_from_world)));
}

TEST_F(WalkTest, SpiralCirclesTheMeanPoseLookingAtLlffsFocusDepth) {
  auto spiral = MakeWalk(manifest_, "spiral", 120, 1);
  ASSERT_TRUE(spiral.ok());
  // The tiny scene: centres on x in [0, 2] looking along +z, bounds 1 to 14:
  // focus 1 / (0.25 / 0.9 + 0.75 / 70) ahead of the mean centre (1, 0, 0);
  // radii the 90th percentile of |x - 1| (1) and 0 on y and z.
  const double focal = 1 / (0.25 / 0.9 + 0.75 / 70);
  const Eigen::Vector3d focus(1, 0, focal);
  double widest = 0;
  for (const Rigid3d& pose : *spiral) {
    const ReferencePose p = ReferencePoseOf(pose);
    EXPECT_GT(p.forward.dot((focus - p.centre).normalized()), 0.9999);
    EXPECT_NEAR(p.centre.y(), 0, 1e-9);
    EXPECT_NEAR(p.centre.z(), 0, 1e-9);
    widest = std::max(widest, std::abs(p.centre.x() - 1));
  }
  EXPECT_NEAR(widest, 1, 1e-9);
}

}  // namespace
}  // namespace ibr
