#include "scene/io/nerf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "scene/io/colmap.h"
#include "scene/io/image_io.h"
#include "scene/io/mask_io.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::EigenNear;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;
using Json = nlohmann::json;

constexpr int kWidth = 40, kHeight = 30;
constexpr double kAngleX = 0.69;  // radians, as the Blender scenes give it

// Cameras on a ring around the origin looking at it (y down in ours), as a
// Blender scene: train/r_i.png (RGBA) for 4, test/r_i.png for 2, file paths
// without extension.
struct Fixture {
  std::vector<Camera> train, test;
  std::vector<Eigen::Vector3d> points;
};

Camera RingCamera(double angle) {
  const double f = 0.5 * kWidth / std::tan(0.5 * kAngleX);
  const Eigen::Vector3d centre(4 * std::cos(angle), 0.3, 4 * std::sin(angle));
  const Eigen::Vector3d forward = -centre.normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d(0, -1, 0)).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, forward;
  Rigid3d cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(world_from_cam.transpose());
  cam_from_world.translation = -(cam_from_world.rotation * centre);
  return Camera(Intrinsics{f, f, kWidth / 2.0, kHeight / 2.0, kWidth, kHeight}, cam_from_world);
}

Json Matrix(const Eigen::Matrix4d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

// An RGBA image: left half transparent, right half opaque red, one pixel half.
cv::Mat RgbaImage() {
  cv::Mat rgba(kHeight, kWidth, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  rgba(cv::Rect(kWidth / 2, 0, kWidth / 2, kHeight)).setTo(cv::Scalar(0, 0, 255, 255));
  rgba.at<cv::Vec4b>(0, 0) = cv::Vec4b(0, 200, 0, 128);
  return rgba;
}

Fixture MakeNerf(const fs::path& dir) {
  Fixture f;
  for (int i = 0; i < 6; ++i) (i < 4 ? f.train : f.test).push_back(RingCamera(0.4 * i));
  for (int i = 0; i < 10; ++i) f.points.emplace_back(0.1 * i - 0.5, 0.05 * i, 0.3 - 0.06 * i);
  for (const auto& [split, cameras] : {std::pair{"train", &f.train}, std::pair{"test", &f.test}}) {
    fs::create_directories(dir / split);
    Json file = {{"camera_angle_x", kAngleX}, {"frames", Json::array()}};
    for (size_t i = 0; i < cameras->size(); ++i) {
      const std::string stem = absl::StrCat("r_", i);
      EXPECT_TRUE(cv::imwrite((dir / split / (stem + ".png")).string(), RgbaImage()));
      file["frames"].push_back(
          {{"file_path", absl::StrCat("./", split, "/", stem)},
           {"rotation", 0.1},
           {"transform_matrix", Matrix(NerfTransformFromCamera((*cameras)[i]))}});
    }
    EXPECT_TRUE(
        WriteFileAtomic(dir / absl::StrCat("transforms_", split, ".json"), file.dump(2)).ok());
  }
  return f;
}

ImportNerfOptions Options(const TempDir& dir) {
  ImportNerfOptions options;
  options.source = dir / "nerf";
  options.out = dir / "scene";
  options.depth_range = DepthRange{2, 6};
  return options;
}

void ExpectSameCamera(const Camera& got, const Camera& want,
                      const std::vector<Eigen::Vector3d>& points) {
  EXPECT_NEAR(got.cam_from_world().rotation.angularDistance(want.cam_from_world().rotation), 0,
              1e-9);
  EXPECT_THAT(got.cam_from_world().translation, EigenNear(want.cam_from_world().translation, 1e-9));
  for (const Eigen::Vector3d& point : points) {
    auto a = got.ImgFromWorld(point);
    auto b = want.ImgFromWorld(point);
    ASSERT_TRUE(a && b);
    EXPECT_LT((*a - *b).norm(), 0.01);
  }
}

TEST(ImportNerf, PosesAndPixelsAreTheOriginals) {
  TempDir dir;
  const Fixture f = MakeNerf(dir / "nerf");
  auto summary = ImportNerf(Options(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->references, 6);
  EXPECT_EQ(summary->targets, 0);
  EXPECT_EQ(summary->composited, 6);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->manifest.images.size(), 6u);
  EXPECT_EQ(scene->manifest.images[0].name, "train/r_0.png");
  EXPECT_EQ(scene->manifest.images[4].name, "test/r_0.png");
  for (int i = 0; i < 6; ++i) {
    const Camera camera = scene->manifest.CameraOf(scene->manifest.images[i]);
    const Camera& want = i < 4 ? f.train[i] : f.test[i - 4];
    EXPECT_NEAR(camera.intrinsics().fx, want.intrinsics().fx, 1e-9);
    EXPECT_NEAR(camera.intrinsics().fy, want.intrinsics().fy, 1e-9);
    EXPECT_EQ(camera.intrinsics().cx, 20);
    ExpectSameCamera(camera, want, f.points);
    EXPECT_EQ(scene->manifest.images[i].depth_range, (DepthRange{2, 6}));
  }
}

// OpenGL axes by hand: the identity transform looks down world -z with world
// +y up in the image.
TEST(ImportNerf, ConvertsOpenGlAxesToOurs) {
  TempDir dir;
  fs::create_directories(dir / "nerf");
  ASSERT_TRUE(cv::imwrite((dir / "nerf" / "a.jpg").string(), cv::Mat(kHeight, kWidth, CV_8UC3)));
  Json file = {
      {"fl_x", 30},
      {"fl_y", 31},
      {"cx", 19.5},
      {"cy", 15.25},
      {"w", kWidth},
      {"h", kHeight},
      {"frames",
       {{{"file_path", "a.jpg"}, {"transform_matrix", Matrix(Eigen::Matrix4d::Identity())}}}}};
  ASSERT_TRUE(WriteFileAtomic(dir / "nerf" / "transforms.json", file.dump()).ok());
  auto summary = ImportNerf(Options(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->composited, 0);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  const Camera camera = scene->manifest.CameraOf(scene->manifest.images[0]);
  EXPECT_EQ(camera.intrinsics(), (Intrinsics{30, 31, 19.5, 15.25, kWidth, kHeight}));
  EXPECT_THAT(*camera.ImgFromWorld(Eigen::Vector3d(0, 0, -5)),
              EigenNear(Eigen::Vector2d(19.5, 15.25), 1e-12));
  EXPECT_GT(camera.ImgFromWorld(Eigen::Vector3d(1, 0, -5))->x(), 19.5);     // right is right
  EXPECT_LT(camera.ImgFromWorld(Eigen::Vector3d(0, 1, -5))->y(), 15.25);    // up is up
  EXPECT_FALSE(camera.ImgFromWorld(Eigen::Vector3d(0, 0, 5)).has_value());  // behind
  EXPECT_FALSE(scene->manifest.images[0].mask.has_value());  // no alpha, no mask
  // A 3-channel JPEG is copied byte for byte.
  EXPECT_EQ(*ReadFile(dir / "scene" / "images" / "a.jpg"), *ReadFile(dir / "nerf" / "a.jpg"));
}

TEST(ImportNerf, CompositesRgbaOntoTheBackground) {
  TempDir dir;
  MakeNerf(dir / "nerf");
  ImportNerfOptions options = Options(dir);
  options.background = {10, 20, 30};
  ASSERT_TRUE(ImportNerf(options).ok());
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  auto image = LoadImage(*scene, scene->manifest.images[0]);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->at<cv::Vec3b>(5, 5), cv::Vec3b(30, 20, 10));  // transparent: BGR of 10,20,30
  EXPECT_EQ(image->at<cv::Vec3b>(5, kWidth - 1), cv::Vec3b(0, 0, 255));  // opaque red
  EXPECT_EQ(image->at<cv::Vec3b>(0, 0), cv::Vec3b(15, 110, 5));          // half: 128/255
}

TEST(ImportNerf, KeepsRgbaAlphaAsTheForegroundMask) {
  TempDir dir;
  MakeNerf(dir / "nerf");
  ASSERT_TRUE(ImportNerf(Options(dir)).ok());
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_TRUE(scene->warnings.empty());
  EXPECT_EQ(scene->mask_present.size(), 6u);
  const ReferenceImage& image = scene->manifest.images[0];
  ASSERT_TRUE(image.mask.has_value());
  EXPECT_EQ(scene->MaskPath(image), dir / "scene" / "masks" / "1.png");
  auto bytes = ReadFile(scene->MaskPath(image));
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(image.mask->byte_size, bytes->size());
  EXPECT_EQ(image.mask->sha256, Sha256Hex(*bytes));
  auto mask = LoadMask(*scene, image);
  ASSERT_TRUE(mask.ok()) << mask.status();
  EXPECT_EQ(mask->at<uchar>(5, 5), kMaskBackground);           // transparent
  EXPECT_EQ(mask->at<uchar>(5, kWidth - 1), kMaskForeground);  // opaque
  EXPECT_EQ(mask->at<uchar>(0, 0), kMaskForeground);           // alpha 128: half opaque
  EXPECT_EQ(cv::countNonZero(*mask), kWidth * kHeight / 2 + 1);
  // The image is composited all the same, for scoring.
  auto composited = LoadImage(*scene, image);
  ASSERT_TRUE(composited.ok()) << composited.status();
  EXPECT_EQ(composited->at<cv::Vec3b>(5, 5), cv::Vec3b(255, 255, 255));
}

TEST(ImportNerf, StandardSplitMakesTheTestFramesTargets) {
  TempDir dir;
  const Fixture f = MakeNerf(dir / "nerf");
  ImportNerfOptions options = Options(dir);
  options.split = DatasetSplit::kStandard;
  auto summary = ImportNerf(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->references, 4);
  EXPECT_EQ(summary->targets, 2);
  auto targets = ReadColmapModel(dir / "scene" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  auto cameras = ColmapPinholeCameras(*targets);
  ASSERT_TRUE(cameras.ok());
  ASSERT_EQ(cameras->size(), 2u);
  EXPECT_EQ((*cameras)[1].first, "test/r_1.png");
  ExpectSameCamera((*cameras)[1].second, f.test[1], f.points);
  EXPECT_TRUE(fs::exists(dir / "scene" / "targets" / "images" / "test/r_1.png"));
}

// Distortion is undistorted as the COLMAP import undistorts an OPENCV camera:
// the same pixels, the same pinhole camera.
TEST(ImportNerf, UndistortsAsTheColmapImport) {
  TempDir dir;
  cv::Mat bgr(kHeight, kWidth, CV_8UC3);
  cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
  fs::create_directories(dir / "nerf");
  ASSERT_TRUE(cv::imwrite((dir / "nerf" / "a.png").string(), bgr));
  Json file = {{"fl_x", 30},
               {"fl_y", 29},
               {"cx", 20.5},
               {"cy", 14.5},
               {"k1", -0.2},
               {"k2", 0.05},
               {"p1", 0.002},
               {"p2", -0.001},
               {"frames",
                {{{"file_path", "a"}, {"transform_matrix", Matrix(Eigen::Matrix4d::Identity())}}}}};
  ASSERT_TRUE(WriteFileAtomic(dir / "nerf" / "transforms.json", file.dump()).ok());
  auto summary = ImportNerf(Options(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->undistorted, 1);

  ColmapModel model;
  model.cameras.push_back({CameraId(1),
                           ColmapCameraModel::kOpenCv,
                           kWidth,
                           kHeight,
                           {30, 29, 20.5, 14.5, -0.2, 0.05, 0.002, -0.001}});
  model.images.push_back({ImageId(1), Rigid3d(), CameraId(1), "a.png", {}});
  ASSERT_TRUE(WriteColmapModel(dir / "colmap", model).ok());
  ImportColmapOptions colmap;
  colmap.model_dir = dir / "colmap";
  colmap.images_dir = dir / "nerf";
  colmap.out = dir / "from_colmap";
  colmap.fallback_depth_range = DepthRange{2, 6};
  ASSERT_TRUE(ImportColmap(colmap).ok());

  auto nerf_scene = LoadScene(dir / "scene");
  auto colmap_scene = LoadScene(dir / "from_colmap");
  ASSERT_TRUE(nerf_scene.ok() && colmap_scene.ok());
  EXPECT_EQ(nerf_scene->manifest.cameras[0].intrinsics,
            colmap_scene->manifest.cameras[0].intrinsics);
  auto a = LoadImage(*nerf_scene, nerf_scene->manifest.images[0]);
  auto b = LoadImage(*colmap_scene, colmap_scene->manifest.images[0]);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(cv::norm(*a, *b, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(*a, bgr, cv::NORM_INF), 0);  // it did remap
}

struct MalformedCase {
  std::string name;
  std::function<void(const fs::path&, ImportNerfOptions&)> damage;
  std::string expected;
};

void PrintTo(const MalformedCase& c, std::ostream* os) { *os << c.name; }

// Edits frame `i` of transforms_train.json.
std::function<void(const fs::path&, ImportNerfOptions&)> EditFrame(
    int i, const std::function<void(Json&)>& edit) {
  return [=](const fs::path& dir, ImportNerfOptions&) {
    Json file = Json::parse(*ReadFile(dir / "transforms_train.json"));
    edit(file["frames"][i]);
    ASSERT_TRUE(WriteFileAtomic(dir / "transforms_train.json", file.dump()).ok());
  };
}

// Every frame looking down world -z from a grid of centres: a forward-facing
// set, whose optical axes meet nowhere.
void ParallelCameras(const fs::path& dir) {
  for (const char* split : {"train", "test"}) {
    const fs::path path = dir / absl::StrCat("transforms_", split, ".json");
    Json file = Json::parse(*ReadFile(path));
    for (size_t i = 0; i < file["frames"].size(); ++i) {
      Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
      m(0, 3) = 0.2 * i;
      m(1, 3) = 0.1 * (i % 2);
      file["frames"][i]["transform_matrix"] = Matrix(m);
    }
    ASSERT_TRUE(WriteFileAtomic(path, file.dump()).ok());
  }
}

// Without a range given: an object capture's from where its cameras converge,
// else the file's near and far, else its aabb_scale box.
TEST(ImportNerf, DerivesTheDepthRange) {
  TempDir dir;
  MakeNerf(dir / "nerf");
  ImportNerfOptions options = Options(dir);
  options.depth_range.reset();
  auto summary = ImportNerf(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  const double d = std::sqrt(16 + 0.09);  // every ring camera's depth of the origin
  EXPECT_NEAR(summary->depth_range.near, 0.5 * d, 1e-9);
  EXPECT_NEAR(summary->depth_range.far, 1.5 * d, 1e-9);
  EXPECT_EQ(summary->depth_range_from, "the point the cameras converge on");
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_NEAR(scene->manifest.images[3].depth_range.far, 1.5 * d, 1e-9);

  ParallelCameras(dir / "nerf");
  Json file = Json::parse(*ReadFile(dir / "nerf" / "transforms_train.json"));
  file["near"] = 0.7;
  file["far"] = 9.0;
  ASSERT_TRUE(WriteFileAtomic(dir / "nerf" / "transforms_train.json", file.dump()).ok());
  options.force = true;
  summary = ImportNerf(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->depth_range, (DepthRange{0.7, 9.0}));
  EXPECT_EQ(summary->depth_range_from, "the near and far keys");

  // instant-ngp's box: side 2 in its space = 2 / 0.33 in ours, about the
  // origin; every camera looks down -z from z = 0, so the far corners are at
  // depth 1 / 0.33.
  file.erase("near");
  file.erase("far");
  file["aabb_scale"] = 2;
  ASSERT_TRUE(WriteFileAtomic(dir / "nerf" / "transforms_train.json", file.dump()).ok());
  summary = ImportNerf(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_NEAR(summary->depth_range.far, 1 / 0.33, 1e-9);
  EXPECT_NEAR(summary->depth_range.near, summary->depth_range.far / 1000, 1e-12);
}

class MalformedNerf : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedNerf, ErrorNamesFileFrameAndKeyAndWritesNothing) {
  TempDir dir;
  MakeNerf(dir / "nerf");
  ImportNerfOptions options = Options(dir);
  GetParam().damage(dir / "nerf", options);
  auto summary = ImportNerf(options);
  ASSERT_FALSE(summary.ok());
  EXPECT_THAT(std::string(summary.status().message()), HasSubstr(GetParam().expected));
  EXPECT_FALSE(fs::exists(dir / "scene"));
}

INSTANTIATE_TEST_SUITE_P(
    Inputs, MalformedNerf,
    ::testing::Values(
        MalformedCase{"NoTransformMatrix",
                      EditFrame(2, [](Json& frame) { frame.erase("transform_matrix"); }),
                      "transforms_train.json: frames[2]: no transform_matrix"},
        MalformedCase{"NonRigid",
                      EditFrame(1, [](Json& frame) { frame["transform_matrix"][0][0] = 3.0; }),
                      "transforms_train.json: frames[1]: transform_matrix is not rigid"},
        MalformedCase{"NotANumber",
                      EditFrame(1, [](Json& frame) { frame["transform_matrix"][2][3] = "x"; }),
                      "frames[1]: transform_matrix[2][3] is not a finite number"},
        MalformedCase{
            "ImageMissing",
            [](const fs::path& dir, ImportNerfOptions&) { fs::remove(dir / "train" / "r_3.png"); },
            "transforms_train.json: frames[3]: file_path './train/r_3': no image"},
        MalformedCase{"WrongSize", EditFrame(0, [](Json& frame) { frame["w"] = 64; }),
                      "is 40x30 pixels but w, h say 64x30"},
        MalformedCase{"NoFocal",
                      [](const fs::path& dir, ImportNerfOptions&) {
                        Json file = Json::parse(*ReadFile(dir / "transforms_test.json"));
                        file.erase("camera_angle_x");
                        ASSERT_TRUE(
                            WriteFileAtomic(dir / "transforms_test.json", file.dump()).ok());
                      },
                      "transforms_test.json: frames[0]: no focal length"},
        MalformedCase{"NotJson",
                      [](const fs::path& dir, ImportNerfOptions&) {
                        ASSERT_TRUE(
                            WriteFileAtomic(dir / "transforms_train.json", "{\"frames\": [").ok());
                      },
                      "transforms_train.json: not JSON"},
        MalformedCase{"FisheyeTerm", EditFrame(0, [](Json& frame) { frame["k3"] = 0.1; }),
                      "frames[0]: k3 is 0.1: only k1 k2 p1 p2 distortion is undistorted"},
        MalformedCase{"NoTestSplit",
                      [](const fs::path& dir, ImportNerfOptions&) {
                        fs::remove(dir / "transforms_test.json");
                      },
                      "transforms_test.json is missing"},
        MalformedCase{"NoDepthRange",
                      [](const fs::path& dir, ImportNerfOptions& options) {
                        options.depth_range.reset();
                        ParallelCameras(dir);
                      },
                      "ImportNerfOptions.depth_range is not set, and"},
        MalformedCase{"HalfBounds",
                      [](const fs::path& dir, ImportNerfOptions& options) {
                        options.depth_range.reset();
                        Json file = Json::parse(*ReadFile(dir / "transforms_train.json"));
                        file["near"] = 1.0;
                        ASSERT_TRUE(
                            WriteFileAtomic(dir / "transforms_train.json", file.dump()).ok());
                      },
                      "transforms_train.json: near and far must come together"}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace ibr
