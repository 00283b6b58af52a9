#include "scene/io/colmap_model.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

TEST(FindColmapCameraModel, KnowsCOLMAPsNamesAndModelIds) {
  const ColmapCameraModelInfo* opencv = FindColmapCameraModel("OPENCV");
  ASSERT_NE(opencv, nullptr);
  EXPECT_EQ(opencv->model, ColmapCameraModel::kOpenCv);
  EXPECT_EQ(opencv->id, 4);
  EXPECT_EQ(opencv->num_params, 8u);
  EXPECT_TRUE(opencv->distorted);
  const ColmapCameraModelInfo* pinhole = FindColmapCameraModel(int32_t{1});
  ASSERT_NE(pinhole, nullptr);
  EXPECT_STREQ(pinhole->name, "PINHOLE");
  EXPECT_FALSE(pinhole->distorted);
  EXPECT_EQ(&ColmapCameraModelInfoOf(ColmapCameraModel::kPinhole), pinhole);
  EXPECT_EQ(FindColmapCameraModel("FISHEYE"), nullptr);
  EXPECT_EQ(FindColmapCameraModel(int32_t{99}), nullptr);
}

TEST(ColmapModel, FileNameFollowsTheFormatReadFrom) {
  ColmapModel model;
  EXPECT_EQ(model.FileName("images"), "images.txt");
  model.format = ColmapFormat::kBinary;
  EXPECT_EQ(model.FileName("images"), "images.bin");
}

TEST(CheckColmapImage, NormalizesTheQuaternionAndRefusesARepeatedName) {
  ColmapModel model;
  ASSERT_TRUE(
      AddColmapCamera({CameraId(1), ColmapCameraModel::kSimplePinhole, 8, 8, {4, 4, 4}}, model)
          .ok());
  std::set<ImageId> ids;
  std::set<std::string> names;
  ColmapImage image{ImageId(1), {}, CameraId(1), "a.png", {}};
  image.cam_from_world.rotation = Eigen::Quaterniond(1.0005, 0, 0, 0);
  ASSERT_TRUE(CheckColmapImage(image, model, ids, names).ok());
  EXPECT_DOUBLE_EQ(image.cam_from_world.rotation.norm(), 1.0);
  ColmapImage again{ImageId(2), {}, CameraId(1), "a.png", {}};
  EXPECT_THAT(CheckColmapImage(again, model, ids, names),
              StatusIs(absl::StatusCode::kInvalidArgument, "duplicate NAME a.png"));
}

TEST(AddColmapCamera, RefusesANonPositiveFocalLength) {
  ColmapModel model;
  EXPECT_THAT(
      AddColmapCamera({CameraId(1), ColmapCameraModel::kPinhole, 8, 8, {4, 0, 4, 4}}, model),
      StatusIs(absl::StatusCode::kInvalidArgument, "focal length must be positive"));
  EXPECT_TRUE(model.cameras.empty());
}

}  // namespace
}  // namespace ibr
