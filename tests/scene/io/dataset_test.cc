#include "scene/io/dataset.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "common/fs.h"
#include "common/sha256.h"
#include "scene/io/image_io.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

constexpr int kSize = 8;  // pixels, both ways

DatasetSceneOptions Into(const fs::path& out) {
  DatasetSceneOptions options;
  options.out = out;
  return options;
}

std::string Png(int grey) {
  return *EncodeImage(cv::Mat(kSize, kSize, CV_8UC3, cv::Scalar::all(grey)), ImageEncoding::kPng);
}

// A view of `kSize` pixels whose image is `bytes`, with focal length `f`.
DatasetView View(const std::string& name, double f, std::string bytes) {
  DatasetView view;
  view.name = name;
  view.label = "view " + name;
  view.bytes = std::move(bytes);
  view.intrinsics = Intrinsics{f, f, kSize / 2.0, kSize / 2.0, kSize, kSize};
  view.depth_range = {1, 10};
  return view;
}

TEST(WriteDatasetScene, ViewsWithEqualIntrinsicsShareACameraAndIdsFollowTheirOrder) {
  TempDir dir;
  const std::vector<DatasetView> views = {View("a.png", 10, Png(1)), View("b.png", 12, Png(2)),
                                          View("c.png", 10, Png(3))};
  auto summary = WriteDatasetScene(views, Into(dir / "out"));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->references, 3);
  auto scene = LoadScene(dir / "out");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->manifest.name, "out");
  ASSERT_EQ(scene->manifest.cameras.size(), 2u);
  const std::vector<ReferenceImage>& images = scene->manifest.images;
  ASSERT_EQ(images.size(), 3u);
  for (uint32_t i = 0; i < 3; ++i) EXPECT_EQ(images[i].id, ImageId(i + 1));
  EXPECT_EQ(images[0].camera_id, CameraId(1));
  EXPECT_EQ(images[1].camera_id, CameraId(2));
  EXPECT_EQ(images[2].camera_id, CameraId(1));
  EXPECT_EQ(*ReadFile(dir / "out" / "images" / "b.png"), Png(2));
  EXPECT_EQ(images[1].sha256, Sha256Hex(Png(2)));
}

// As an import of a model keeps the model's: unused cameras and sparse ids too.
TEST(WriteDatasetScene, KeepsTheCamerasAndIdsItIsGiven) {
  TempDir dir;
  DatasetSceneOptions options = Into(dir / "out");
  const Intrinsics k{10, 10, kSize / 2.0, kSize / 2.0, kSize, kSize};
  options.cameras = {{CameraId(7), k}, {CameraId(3), k}};
  std::vector<DatasetView> views = {View("a.png", 10, Png(1)), View("b.png", 10, Png(2))};
  views[0].id = ImageId(12);
  views[0].camera_id = CameraId(3);
  views[1].id = ImageId(40);
  views[1].camera_id = CameraId(7);
  auto summary = WriteDatasetScene(views, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  auto scene = LoadScene(dir / "out");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->manifest.cameras.size(), 2u);
  EXPECT_EQ(scene->manifest.cameras[0].id, CameraId(7));
  EXPECT_EQ(scene->manifest.cameras[1].id, CameraId(3));
  ASSERT_EQ(scene->manifest.images.size(), 2u);
  EXPECT_EQ(scene->manifest.images[0].id, ImageId(12));
  EXPECT_EQ(scene->manifest.images[0].camera_id, CameraId(3));
  EXPECT_EQ(scene->manifest.images[1].id, ImageId(40));
}

TEST(WriteDatasetScene, RefusesACameraIdNotAmongTheGivenCameras) {
  TempDir dir;
  std::vector<DatasetView> views = {View("a.png", 10, Png(1))};
  views[0].camera_id = CameraId(5);
  EXPECT_THAT(WriteDatasetScene(views, Into(dir / "out")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "view a.png: camera 5 is not one of DatasetSceneOptions.cameras"));
  EXPECT_FALSE(fs::exists(dir / "out"));
}

// The loader's errors are its own (they name what failed) and leave nothing.
TEST(WriteDatasetScene, LoadMakesTheImageAndItsErrorsPassAsTheyAre) {
  TempDir dir;
  std::vector<DatasetView> views = {View("a.png", 10, ""), View("b.png", 10, "")};
  views[0].load = [] { return absl::StatusOr<std::string>(Png(9)); };
  views[1].load = [] { return absl::StatusOr<std::string>(absl::DataLossError("b: broken")); };
  EXPECT_EQ(WriteDatasetScene(views, Into(dir / "out")).status(), absl::DataLossError("b: broken"));
  EXPECT_FALSE(fs::exists(dir / "out"));
  views.pop_back();
  ASSERT_TRUE(WriteDatasetScene(views, Into(dir / "out")).ok());
  EXPECT_EQ(*ReadFile(dir / "out" / "images" / "a.png"), Png(9));
}

TEST(WriteDatasetScene, ImageOfAnotherSizeThanItsIntrinsicsIsNamed) {
  TempDir dir;
  std::vector<DatasetView> views = {View("a.png", 10, Png(1))};
  views[0].intrinsics.width = kSize + 1;
  EXPECT_THAT(WriteDatasetScene(views, Into(dir / "out")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "is 8x8 pixels, expected 9x8"));
}

TEST(WriteDatasetScene, TargetsGoUnderTargetsAndAllTargetsIsRefused) {
  TempDir dir;
  std::vector<DatasetView> views = {View("a.png", 10, Png(1)), View("b.png", 10, Png(2))};
  views[1].target = true;
  auto summary = WriteDatasetScene(views, Into(dir / "out"));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->references, 1);
  EXPECT_EQ(summary->targets, 1);
  EXPECT_TRUE(fs::exists(dir / "out" / "targets" / "images" / "b.png"));
  EXPECT_TRUE(fs::exists(dir / "out" / "targets" / "sparse" / "images.txt"));
  views[0].target = true;
  EXPECT_THAT(WriteDatasetScene(views, Into(dir / "all")).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "all 2 views are targets"));
  EXPECT_FALSE(fs::exists(dir / "all"));
}

TEST(DetectDataset, NamesEveryFormatLookedFor) {
  TempDir dir;
  EXPECT_THAT(DetectDataset(dir.path()).status(),
              StatusIs(absl::StatusCode::kNotFound,
                       "looked for poses_bounds.npy (LLFF), transforms.json or "
                       "transforms_train.json (NeRF), and a COLMAP model"));
  ASSERT_TRUE(WriteFileAtomic(dir / "transforms.json", "{}").ok());
  auto detected = DetectDataset(dir.path());
  ASSERT_TRUE(detected.ok()) << detected.status();
  EXPECT_EQ(detected->format, DatasetFormat::kNerf);
}

}  // namespace
}  // namespace ibr
