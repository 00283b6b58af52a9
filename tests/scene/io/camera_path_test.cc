#include "scene/io/camera_path.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/fs.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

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

}  // namespace
}  // namespace ibr
