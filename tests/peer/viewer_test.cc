#include "peer/viewer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/fs.h"
#include "render/ranking.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;

TEST(CameraPath, WritesAndReadsBackTheSamePoses) {
  TempDir dir;
  Rigid3d a, b;
  a.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  a.translation = Eigen::Vector3d(0.1, -2, 3e-9);
  b.translation = Eigen::Vector3d(5, 6, 7);
  ASSERT_TRUE(WriteCameraPath(dir / "path.txt", {a, b}).ok());
  auto poses = ReadCameraPath(dir / "path.txt");
  ASSERT_TRUE(poses.ok()) << poses.status();
  ASSERT_EQ(poses->size(), 2u);
  EXPECT_TRUE((*poses)[0].rotation.isApprox(a.rotation, 1e-15));
  EXPECT_EQ((*poses)[0].translation, a.translation);
  EXPECT_EQ((*poses)[1].translation, b.translation);
}

TEST(CameraPath, BadLinesAreNamedWithTheirNumber) {
  TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "short.txt", "# header\n1 0 0 0 1 2\n").ok());
  EXPECT_THAT(ReadCameraPath(dir / "short.txt").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "short.txt:2: expected 7 numbers"));
  ASSERT_TRUE(WriteFileAtomic(dir / "nan.txt", "1 0 0 0 1 nan 3\n").ok());
  EXPECT_THAT(ReadCameraPath(dir / "nan.txt").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "nan.txt:1: field 6"));
  ASSERT_TRUE(WriteFileAtomic(dir / "norm.txt", "2 0 0 0 1 2 3\n").ok());
  EXPECT_THAT(ReadCameraPath(dir / "norm.txt").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "norm is 2"));
  ASSERT_TRUE(WriteFileAtomic(dir / "empty.txt", "# nothing\n\n").ok());
  EXPECT_THAT(ReadCameraPath(dir / "empty.txt").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no pose"));
}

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
  auto random = MakeWalk(manifest_, "random", 200, 7);
  ASSERT_TRUE(random.ok());
  for (const Rigid3d& pose : *random) {
    const Eigen::Vector3d c = ReferencePoseOf(pose).centre;
    EXPECT_TRUE(std::isfinite(c.norm()));
    EXPECT_LT(c.norm(), 100.0);
  }
  EXPECT_THAT(MakeWalk(manifest_, "spiral", 3, 1).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "unknown walk 'spiral'"));
}

}  // namespace
}  // namespace ibr
