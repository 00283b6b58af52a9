#include "scene/io/colmap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "common/fs.h"
#include "common/status.h"
#include "scene/io/image_io.h"
#include "tests/scene/io/colmap_fixture.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::ColmapFixture;
using ::ibr::testing::EigenNear;
using ::ibr::testing::ExpectSameColmapModel;
using ::ibr::testing::MakeColmapFixture;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

ImportColmapOptions ImportOptions(const TempDir& dir) {
  ImportColmapOptions options;
  options.model_dir = dir / "sparse";
  options.images_dir = dir / "images";
  options.out = dir / "scene";
  return options;
}

void WriteImages(const ColmapModel& model, const fs::path& dir) {
  for (const ColmapImage& image : model.images) {
    const ColmapCamera& camera = *model.FindCamera(image.camera_id);
    cv::Mat bgr(camera.height, camera.width, CV_8UC3);
    cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
    fs::create_directories((dir / image.name).parent_path());
    ASSERT_TRUE(cv::imwrite((dir / image.name).string(), bgr));
  }
}

// `model` as a text model in DIR/sparse with random images in DIR/images, as
// ImportOptions expects them.
void WriteWorkspace(const TempDir& dir, const ColmapModel& model) {
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", model).ok());
  WriteImages(model, dir / "images");
}

// The scene ImportColmap(ImportOptions(dir)) makes of `model`'s workspace.
absl::StatusOr<Scene> ImportWorkspace(const TempDir& dir, const ColmapModel& model) {
  WriteWorkspace(dir, model);
  IBR_RETURN_IF_ERROR(ImportColmap(ImportOptions(dir)).status());
  return LoadScene(dir / "scene");
}

TEST(ImportColmap, ExportOfTheSceneGivesBackIdsNamesPosesAndCameras) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  WriteWorkspace(dir, f.model);
  auto summary = ImportColmap(ImportOptions(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->images, 4);
  EXPECT_EQ(summary->depth_from_points, 4);

  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->manifest.name, "scene");
  ASSERT_TRUE(WriteColmapModel(dir / "exported", ColmapModelFromManifest(scene->manifest)).ok());
  auto exported = ReadColmapModel(dir / "exported");
  ASSERT_TRUE(exported.ok()) << exported.status();
  ASSERT_EQ(exported->images.size(), f.model.images.size());
  for (size_t i = 0; i < f.model.images.size(); ++i) {
    const ColmapImage& a = f.model.images[i];
    const ColmapImage& b = exported->images[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.camera_id, b.camera_id);
    EXPECT_NEAR(a.cam_from_world.rotation.angularDistance(b.cam_from_world.rotation), 0, 1e-12);
    EXPECT_THAT(b.cam_from_world.translation, EigenNear(a.cam_from_world.translation, 1e-12));
    auto intrinsics = PinholeIntrinsics(*exported->FindCamera(b.camera_id));
    ASSERT_TRUE(intrinsics.ok());
    EXPECT_EQ(*intrinsics, f.pinhole[a.camera_id]);
  }
  // Pinhole images are copied byte for byte.
  EXPECT_EQ(*ReadFile(dir / "scene" / "images" / "views/im0.jpg"),
            *ReadFile(dir / "images" / "views/im0.jpg"));
  EXPECT_EQ(scene->manifest.images[0].encoding, ImageEncoding::kJpeg);
  EXPECT_EQ(scene->manifest.images[1].encoding, ImageEncoding::kPng);
}

// Every 8th image in name order from the first becomes a target, written as
// synth writes targets, with its pose and the original bytes.
TEST(ImportColmap, StandardSplitHoldsOutEveryEighthImageByName) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  std::reverse(f.model.images.begin(), f.model.images.end());  // not in name order
  WriteWorkspace(dir, f.model);
  ImportColmapOptions options = ImportOptions(dir);
  options.split = DatasetSplit::kStandard;
  auto summary = ImportColmap(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->images, 3);
  EXPECT_EQ(summary->targets, 1);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->manifest.images.size(), 3u);
  for (const ReferenceImage& image : scene->manifest.images) {
    EXPECT_NE(image.name, "views/im0.jpg");
  }
  auto targets = ReadColmapModel(dir / "scene" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  ASSERT_EQ(targets->images.size(), 1u);
  EXPECT_EQ(targets->images[0].name, "views/im0.jpg");
  const ColmapImage& original = f.model.images.back();
  EXPECT_THAT(targets->images[0].cam_from_world.translation,
              EigenNear(original.cam_from_world.translation, 1e-12));
  EXPECT_EQ(*ReadFile(dir / "scene" / "targets" / "images" / "views/im0.jpg"),
            *ReadFile(dir / "images" / "views/im0.jpg"));
}

TEST(ImportColmap, PointsReprojectOntoTheirObservations) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  auto scene = ImportWorkspace(dir, f.model);
  ASSERT_TRUE(scene.ok()) << scene.status();
  auto model = ReadColmapModel(dir / "sparse");  // as read back from text
  ASSERT_TRUE(model.ok());
  int checked = 0;
  for (const ColmapImage& image : model->images) {
    const Camera camera = scene->manifest.CameraOf(*scene->manifest.FindImage(image.id));
    for (const ColmapObservation& o : image.points2d) {
      if (o.point3d_id == kNoPoint3D) continue;
      auto projected = camera.ImgFromWorld(model->points3d.at(o.point3d_id).xyz);
      ASSERT_TRUE(projected.has_value());
      EXPECT_LT((*projected - o.xy).norm(), 0.01);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 160);
}

TEST(ImportColmap, DepthRangeCoversTheObservedPoints) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  auto scene = ImportWorkspace(dir, f.model);
  ASSERT_TRUE(scene.ok()) << scene.status();
  for (const ColmapImage& image : f.model.images) {
    const DepthRange& range = scene->manifest.FindImage(image.id)->depth_range;
    for (const auto& [id, point] : f.model.points3d) {
      const double z = (image.cam_from_world * point.xyz).z();
      EXPECT_GT(z, range.near);
      EXPECT_LT(z, range.far);
    }
    EXPECT_GT(range.near, 2.0);  // the points lie at depths 3..7
    EXPECT_LT(range.far, 10.0);
  }
}

TEST(ImportColmap, WithoutPointsNeedsAFallbackDepthRange) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  WriteWorkspace(dir, f.model);
  fs::remove(dir / "sparse" / "points3D.txt");
  ImportColmapOptions options = ImportOptions(dir);
  EXPECT_THAT(ImportColmap(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "ImportColmapOptions.fallback_depth_range is not set"));
  EXPECT_FALSE(fs::exists(dir / "scene"));  // nothing half-written
  options.fallback_depth_range = DepthRange{0.5, 20};
  auto summary = ImportColmap(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->depth_from_fallback, 4);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok());
  EXPECT_EQ(scene->manifest.images[0].depth_range, (DepthRange{0.5, 20}));
}

TEST(ImportColmap, InvalidFallbackDepthRangeIsNamed) {
  TempDir dir;
  ImportColmapOptions options = ImportOptions(dir);
  options.fallback_depth_range = DepthRange{2, 1};
  EXPECT_THAT(ImportColmap(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "ImportColmapOptions.fallback_depth_range 2,1: need 0 < near < far"));
}

TEST(ImportColmap, ImageSizeDisagreeingWithCameraIsNamed) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  WriteWorkspace(dir, f.model);
  cv::imwrite((dir / "images" / "views/im1.png").string(), cv::Mat(10, 10, CV_8UC3));
  EXPECT_THAT(ImportColmap(ImportOptions(dir)).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "views/im1.png is 10x10 pixels but camera 3 in cameras.txt says 64x48"));
}

// A Gaussian dot at a known position of a distorted image must land, after
// import, where the pinhole camera projects the same ray: this catches a wrong
// distortion model, wrong coefficients or a wrong principal point. (A half-pixel
// slip of the principal point in both OpenCV matrices nearly cancels in this
// remap; the pixel convention is tested where it matters, in ray_tracer_test.)
TEST(ImportColmap, UndistortsOpenCvModelsOntoTheirPinholeCamera) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture(ColmapCameraModel::kOpenCv);
  f.model.cameras[1].width = 160;
  f.model.cameras[1].height = 120;
  f.model.cameras[1].params = {120, 118, 80.5, 60.5, -0.25, 0.04, 0.003, -0.002};
  WriteWorkspace(dir, f.model);
  const ColmapCamera& camera = f.model.cameras[1];
  const Eigen::Vector2d ray(0.45, -0.3);  // normalized image coordinates
  const Eigen::Vector2d d = ColmapDistortNormalized(camera, ray);
  const Eigen::Vector2d dot_distorted(120 * d.x() + 80.5, 118 * d.y() + 60.5);
  const Eigen::Vector2d dot_pinhole(120 * ray.x() + 80.5, 118 * ray.y() + 60.5);
  cv::Mat image(120, 160, CV_8UC3);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      const double dist2 = (Eigen::Vector2d(c + 0.5, r + 0.5) - dot_distorted).squaredNorm();
      image.at<cv::Vec3b>(r, c) =
          cv::Vec3b::all(cv::saturate_cast<uint8_t>(250 * std::exp(-dist2 / 4)));
    }
  }
  for (const ColmapImage& im : f.model.images) {
    if (im.camera_id == camera.id) {
      ASSERT_TRUE(cv::imwrite((dir / "images" / im.name).string(), image));
    }
  }
  auto summary = ImportColmap(ImportOptions(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->undistorted, 2);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  const ReferenceImage& ref = scene->manifest.images[1];
  EXPECT_EQ(scene->manifest.FindCamera(ref.camera_id)->intrinsics,
            (Intrinsics{120, 118, 80.5, 60.5, 160, 120}));
  auto undistorted = LoadImage(*scene, ref);
  ASSERT_TRUE(undistorted.ok());
  double sum = 0;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (int r = 0; r < undistorted->rows; ++r) {
    for (int c = 0; c < undistorted->cols; ++c) {
      const double w = undistorted->at<cv::Vec3b>(r, c)[0];
      sum += w;
      centroid += w * Eigen::Vector2d(c + 0.5, r + 0.5);
    }
  }
  centroid /= sum;
  EXPECT_LT((centroid - dot_pinhole).norm(), 0.15)
      << "centroid " << centroid.transpose() << " expected " << dot_pinhole.transpose();
  EXPECT_GT((dot_distorted - dot_pinhole).norm(), 2.0);  // the test has teeth
}

TEST(PinholeIntrinsics, RefusesDistortedModels) {
  ColmapCamera camera{CameraId(2), ColmapCameraModel::kRadial, 10, 10, {5, 5, 5, 0.1, 0.01}};
  EXPECT_THAT(PinholeIntrinsics(camera).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "distorted model RADIAL"));
}

TEST(ReadColmapModel, TextAndBinaryOfOneModelReadTheSame) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture(ColmapCameraModel::kOpenCv);
  ASSERT_TRUE(WriteColmapModel(dir / "txt", f.model, ColmapFormat::kText).ok());
  ASSERT_TRUE(WriteColmapModel(dir / "bin", f.model, ColmapFormat::kBinary).ok());
  auto text = ReadColmapModel(dir / "txt");
  auto binary = ReadColmapModel(dir / "bin");
  ASSERT_TRUE(text.ok()) << text.status();
  ASSERT_TRUE(binary.ok()) << binary.status();
  EXPECT_EQ(text->format, ColmapFormat::kText);
  ExpectSameColmapModel(*text, *binary);
}

// COLMAP writes binary by default; a text copy beside it is the export.
TEST(ReadColmapModel, BinaryWinsWhenBothArePresent) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  ASSERT_TRUE(WriteColmapModel(dir.path(), f.model, ColmapFormat::kBinary).ok());
  f.model.images.resize(1);
  ASSERT_TRUE(WriteColmapModel(dir.path(), f.model, ColmapFormat::kText).ok());
  auto model = ReadColmapModel(dir.path());
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->format, ColmapFormat::kBinary);
  EXPECT_EQ(model->images.size(), 4u);
}

TEST(ReadColmapModel, NoModelSaysWhatWasLookedFor) {
  TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "cameras.bin", "").ok());  // images.bin missing
  EXPECT_THAT(ReadColmapModel(dir.path()).status(),
              StatusIs(absl::StatusCode::kNotFound,
                       "no COLMAP model (looked for cameras.bin and images.bin, or cameras.txt "
                       "and images.txt)"));
}

// A workspace as COLMAP leaves it: W/images, W/sparse/0/*.bin.
TEST(FindColmapWorkspace, FindsTheModelAndImagesOfAWorkspace) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  ASSERT_TRUE(WriteColmapModel(dir / "w" / "sparse" / "0", f.model, ColmapFormat::kBinary).ok());
  fs::create_directories(dir / "w" / "images");
  for (const fs::path& source : {dir / "w", dir / "w" / "sparse", dir / "w" / "sparse" / "0"}) {
    auto workspace = FindColmapWorkspace(source);
    ASSERT_TRUE(workspace.ok()) << workspace.status();
    EXPECT_EQ(fs::canonical(workspace->model_dir), fs::canonical(dir / "w" / "sparse" / "0"))
        << source;
    EXPECT_EQ(fs::canonical(workspace->images_dir), fs::canonical(dir / "w" / "images")) << source;
    EXPECT_EQ(workspace->format, ColmapFormat::kBinary);
  }
  // The undistorter's layout: W/sparse/*.txt beside W/images.
  ASSERT_TRUE(WriteColmapModel(dir / "u" / "sparse", f.model).ok());
  fs::create_directories(dir / "u" / "images");
  auto undistorted = FindColmapWorkspace(dir / "u");
  ASSERT_TRUE(undistorted.ok()) << undistorted.status();
  EXPECT_EQ(undistorted->model_dir, dir / "u" / "sparse");
  EXPECT_EQ(undistorted->format, ColmapFormat::kText);
}

TEST(FindColmapWorkspace, ListsWhatItLookedFor) {
  TempDir dir;
  fs::create_directories(dir / "sparse");
  auto workspace = FindColmapWorkspace(dir.path());
  EXPECT_THAT(workspace.status(),
              StatusIs(absl::StatusCode::kNotFound, (dir / "sparse" / "0").string()));
  EXPECT_THAT(workspace.status(), StatusIs(absl::StatusCode::kNotFound, "cameras.bin"));
  EXPECT_THAT(FindColmapWorkspace(dir / "nothing").status(),
              StatusIs(absl::StatusCode::kNotFound, "not a directory"));
}

// COLMAP's default output, found from the workspace: the same scene as the
// text import, and nothing written when the images are not found.
TEST(ImportColmap, BinaryWorkspaceImportsAsTheTextModel) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  WriteWorkspace(dir, f.model);
  ASSERT_TRUE(ImportColmap(ImportOptions(dir)).ok());

  ASSERT_TRUE(WriteColmapModel(dir / "w" / "sparse" / "0", f.model, ColmapFormat::kBinary).ok());
  ImportColmapOptions options;
  options.model_dir = dir / "w";
  options.out = dir / "from_bin";
  EXPECT_THAT(ImportColmap(options).status(),
              StatusIs(absl::StatusCode::kNotFound,
                       "ImportColmapOptions.images_dir is not set and no images folder was "
                       "found"));
  EXPECT_FALSE(fs::exists(dir / "from_bin"));
  fs::copy(dir / "images", dir / "w" / "images", fs::copy_options::recursive);
  auto summary = ImportColmap(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->format, ColmapFormat::kBinary);
  EXPECT_EQ(summary->model_dir, dir / "w" / "sparse" / "0");

  auto text = LoadScene(dir / "scene");
  auto binary = LoadScene(dir / "from_bin");
  ASSERT_TRUE(text.ok()) << text.status();
  ASSERT_TRUE(binary.ok()) << binary.status();
  ASSERT_EQ(text->manifest.images.size(), binary->manifest.images.size());
  for (size_t i = 0; i < text->manifest.images.size(); ++i) {
    const ReferenceImage& a = text->manifest.images[i];
    const ReferenceImage& b = binary->manifest.images[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_NEAR(a.cam_from_world.rotation.angularDistance(b.cam_from_world.rotation), 0, 1e-9);
    EXPECT_THAT(b.cam_from_world.translation, EigenNear(a.cam_from_world.translation, 1e-9));
    EXPECT_EQ(a.depth_range, b.depth_range);
    EXPECT_EQ(a.sha256, b.sha256);
  }
  EXPECT_EQ(text->manifest.cameras.size(), binary->manifest.cameras.size());
}

}  // namespace
}  // namespace ibr
