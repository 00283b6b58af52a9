#include "scene/io/colmap.h"

#include <algorithm>
#include <cstring>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/fs.h"
#include "scene/io/image_io.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::EigenNear;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

// A small reconstruction: cameras looking at a cloud of points, with exact
// observations (COLMAP pixel convention, which is ours).
struct Fixture {
  ColmapModel model;
  std::map<CameraId, Intrinsics> pinhole;  // the cameras' pinhole part
};

Fixture MakeModel(ColmapCameraModel second_model = ColmapCameraModel::kPinhole) {
  Fixture f;
  f.model.cameras.push_back(
      {CameraId(1), ColmapCameraModel::kSimplePinhole, 64, 48, {50, 32.3, 23.7}});
  std::vector<double> params = {55, 52, 31.5, 24.5};
  if (second_model == ColmapCameraModel::kOpenCv) {
    params.insert(params.end(), {-0.12, 0.03, 0.002, -0.001});
  }
  f.model.cameras.push_back({CameraId(3), second_model, 64, 48, params});
  f.pinhole[CameraId(1)] = Intrinsics{50, 50, 32.3, 23.7, 64, 48};
  f.pinhole[CameraId(3)] = Intrinsics{55, 52, 31.5, 24.5, 64, 48};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int64_t id = 0; id < 40; ++id) {
    f.model.points3d[id + 100] = {Eigen::Vector3d(unit(rng), unit(rng), 5 + 2 * unit(rng))};
  }
  f.model.has_points3d = true;
  for (int i = 0; i < 4; ++i) {
    ColmapImage image;
    image.id = ImageId(static_cast<uint32_t>(10 + 2 * i));  // sparse ids, as COLMAP has
    image.camera_id = CameraId(i % 2 ? 3 : 1);
    image.name = "views/im" + std::to_string(i) + (i % 2 ? ".png" : ".jpg");
    image.cam_from_world.rotation =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d(0.2, 1, 0.1).normalized()));
    image.cam_from_world.translation = Eigen::Vector3d(-0.3 * i, 0.1, 0.05 * i);
    const ColmapCamera& camera = *f.model.FindCamera(image.camera_id);
    const Camera pinhole(f.pinhole[image.camera_id], image.cam_from_world);
    for (const auto& [id, point] : f.model.points3d) {
      const Eigen::Vector3d in_cam = image.cam_from_world * point.xyz;
      // Observations are where COLMAP's model (with its distortion) puts them.
      const Eigen::Vector2d distorted =
          ColmapDistortNormalized(camera, in_cam.hnormalized());
      const Intrinsics& k = f.pinhole[image.camera_id];
      image.points2d.push_back(
          {Eigen::Vector2d(k.fx * distorted.x() + k.cx, k.fy * distorted.y() + k.cy), id});
      EXPECT_TRUE(pinhole.ImgFromWorld(point.xyz).has_value());
    }
    image.points2d.push_back({Eigen::Vector2d(1, 2), kNoPoint3D});
    f.model.images.push_back(image);
  }
  return f;
}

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

TEST(ImportColmap, RoundTripColmapToSceneToColmap) {
  TempDir dir;
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
  ImportColmapOptions options = ImportOptions(dir);
  auto summary = ImportColmap(options);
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
  Fixture f = MakeModel();
  std::reverse(f.model.images.begin(), f.model.images.end());  // not in name order
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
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
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
  ASSERT_TRUE(ImportColmap(ImportOptions(dir)).ok());
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok());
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
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
  ASSERT_TRUE(ImportColmap(ImportOptions(dir)).ok());
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok());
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
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  fs::remove(dir / "sparse" / "points3D.txt");
  WriteImages(f.model, dir / "images");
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
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
  cv::imwrite((dir / "images" / "views/im1.png").string(), cv::Mat(10, 10, CV_8UC3));
  EXPECT_THAT(ImportColmap(ImportOptions(dir)).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "views/im1.png is 10x10 pixels but camera 3 in cameras.txt says 64x48"));
}

// A Gaussian dot at a known position of a distorted image must land, after
// import, where the pinhole camera projects the same ray: this catches a wrong
// distortion model, wrong coefficients or a wrong principal point. (A half-pixel
// slip of the principal point in both OpenCV matrices nearly cancels in this
// remap; the pixel convention is tested where it matters, in synth_test.)
TEST(ImportColmap, UndistortsOpenCvModelsOntoTheirPinholeCamera) {
  TempDir dir;
  Fixture f = MakeModel(ColmapCameraModel::kOpenCv);
  f.model.cameras[1].width = 160;
  f.model.cameras[1].height = 120;
  f.model.cameras[1].params = {120, 118, 80.5, 60.5, -0.25, 0.04, 0.003, -0.002};
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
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

// Malformed files: the error names the file and the line.
struct MalformedCase {
  std::string name;
  std::string file;
  std::string text;
  std::string expected;
};

class MalformedColmap : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedColmap, ErrorNamesTheLine) {
  TempDir dir;
  const std::string cameras = "# comment\n1 PINHOLE 64 48 50 50 32 24\n";
  const std::string images =
      "# IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME\n"
      "1 1 0 0 0 0 0 0 1 a.png\n"
      "10 20 -1\n";
  std::map<std::string, std::string> files = {{"cameras.txt", cameras},
                                              {"images.txt", images}};
  files[GetParam().file] = GetParam().text;
  for (const auto& [name, text] : files) {
    ASSERT_TRUE(WriteFileAtomic(dir / name, text).ok());
  }
  auto model = ReadColmapModel(dir.path());
  ASSERT_FALSE(model.ok());
  EXPECT_THAT(std::string(model.status().message()), HasSubstr(GetParam().expected));
}

INSTANTIATE_TEST_SUITE_P(
    Lines, MalformedColmap,
    ::testing::Values(
        MalformedCase{"CameraFieldCount", "cameras.txt", "1 PINHOLE 64 48 50 50 32\n",
                      "cameras.txt:1: PINHOLE takes 4 parameters, got 3"},
        MalformedCase{"CameraTooFewFields", "cameras.txt", "\n\n1 PINHOLE 64\n",
                      "cameras.txt:3: expected at least 4 fields"},
        MalformedCase{"UnknownModel", "cameras.txt", "1 FISHEYE_9 64 48 1 2 3\n",
                      "cameras.txt:1: unknown or unsupported camera model 'FISHEYE_9'"},
        MalformedCase{"NonNumericParam", "cameras.txt", "1 PINHOLE 64 48 50 abc 32 24\n",
                      "cameras.txt:1: field 6 (PARAMS) is not a finite number: 'abc'"},
        MalformedCase{"DuplicateCamera", "cameras.txt",
                      "1 PINHOLE 64 48 50 50 32 24\n1 PINHOLE 64 48 50 50 32 24\n",
                      "cameras.txt:2: duplicate CAMERA_ID 1"},
        MalformedCase{"ImageFieldCount", "images.txt", "1 1 0 0 0 0 0 1 a.png\n\n",
                      "images.txt:1: expected at least 10 fields"},
        MalformedCase{"NonNumericPose", "images.txt", "1 1 0 zero 0 0 0 0 1 a.png\n\n",
                      "images.txt:1: field 4 (QY) is not a finite number: 'zero'"},
        MalformedCase{"DuplicateImage", "images.txt",
                      "1 1 0 0 0 0 0 0 1 a.png\n\n1 1 0 0 0 0 0 0 1 b.png\n\n",
                      "images.txt:3: duplicate IMAGE_ID 1"},
        MalformedCase{"UnknownCameraId", "images.txt", "1 1 0 0 0 0 0 0 9 a.png\n\n",
                      "images.txt:1: CAMERA_ID 9 is not in cameras.txt"},
        MalformedCase{"NonUnitQuaternion", "images.txt", "1 2 0 0 0 0 0 0 1 a.png\n\n",
                      "images.txt:1: quaternion (QW QX QY QZ) has norm 2"},
        MalformedCase{"BrokenPoints2D", "images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1 2\n",
                      "images.txt:2: POINTS2D line must hold triples"},
        MalformedCase{"Points3DFieldCount", "points3D.txt", "5 1 2 3 255 0\n",
                      "points3D.txt:1: expected at least 8 fields"},
        MalformedCase{"DuplicatePoint", "points3D.txt",
                      "5 1 2 3 255 0 0 0.5\n5 1 2 3 255 0 0 0.5\n",
                      "points3D.txt:2: duplicate POINT3D_ID 5"}),
    [](const auto& info) { return info.param.name; });


// Every field of two models, exactly: the binary format keeps doubles bit for
// bit and the text format writes 17 significant digits, so both read back equal.
void ExpectSameModel(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    EXPECT_EQ(a.cameras[i].id, b.cameras[i].id);
    EXPECT_EQ(a.cameras[i].model, b.cameras[i].model);
    EXPECT_EQ(a.cameras[i].width, b.cameras[i].width);
    EXPECT_EQ(a.cameras[i].height, b.cameras[i].height);
    EXPECT_EQ(a.cameras[i].params, b.cameras[i].params);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) {
    const ColmapImage& x = a.images[i];
    const ColmapImage& y = b.images[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.camera_id, y.camera_id);
    EXPECT_EQ(x.cam_from_world.rotation.coeffs(), y.cam_from_world.rotation.coeffs());
    EXPECT_EQ(x.cam_from_world.translation, y.cam_from_world.translation);
    ASSERT_EQ(x.points2d.size(), y.points2d.size());
    for (size_t k = 0; k < x.points2d.size(); ++k) {
      EXPECT_EQ(x.points2d[k].xy, y.points2d[k].xy);
      EXPECT_EQ(x.points2d[k].point3d_id, y.points2d[k].point3d_id);
    }
  }
  ASSERT_EQ(a.points3d.size(), b.points3d.size());
  for (const auto& [id, point] : a.points3d) {
    ASSERT_TRUE(b.points3d.count(id)) << id;
    EXPECT_EQ(point.xyz, b.points3d.at(id).xyz);
  }
  EXPECT_EQ(a.has_points3d, b.has_points3d);
}

TEST(ReadColmapModel, BinaryReadsBackAsWritten) {
  TempDir dir;
  Fixture f = MakeModel(ColmapCameraModel::kOpenCv);
  ASSERT_TRUE(WriteColmapModel(dir / "bin", f.model, ColmapFormat::kBinary).ok());
  EXPECT_TRUE(fs::exists(dir / "bin" / "points3D.bin"));
  EXPECT_FALSE(fs::exists(dir / "bin" / "cameras.txt"));
  auto model = ReadColmapModel(dir / "bin");
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->format, ColmapFormat::kBinary);
  ExpectSameModel(f.model, *model);
}

TEST(ReadColmapModel, BinaryEqualsText) {
  TempDir dir;
  Fixture f = MakeModel(ColmapCameraModel::kOpenCv);
  ASSERT_TRUE(WriteColmapModel(dir / "txt", f.model, ColmapFormat::kText).ok());
  ASSERT_TRUE(WriteColmapModel(dir / "bin", f.model, ColmapFormat::kBinary).ok());
  auto text = ReadColmapModel(dir / "txt");
  auto binary = ReadColmapModel(dir / "bin");
  ASSERT_TRUE(text.ok()) << text.status();
  ASSERT_TRUE(binary.ok()) << binary.status();
  EXPECT_EQ(text->format, ColmapFormat::kText);
  ExpectSameModel(*text, *binary);
}

// COLMAP writes binary by default; a text copy beside it is the export.
TEST(ReadColmapModel, BinaryWinsWhenBothArePresent) {
  TempDir dir;
  Fixture f = MakeModel();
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

TEST(WriteColmapModel, TextRefusesNamesWithSpaces) {
  TempDir dir;
  Fixture f = MakeModel();
  f.model.images[0].name = "my photo.jpg";
  EXPECT_THAT(WriteColmapModel(dir.path(), f.model),
              StatusIs(absl::StatusCode::kInvalidArgument, "'my photo.jpg' has whitespace"));
  ASSERT_TRUE(WriteColmapModel(dir.path(), f.model, ColmapFormat::kBinary).ok());
  auto model = ReadColmapModel(dir.path());
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->images[0].name, "my photo.jpg");
}

// Every truncation of every file is an error naming the file: never a crash,
// never a model read from part of a file.
TEST(ReadColmapModel, EveryTruncatedBinaryFileIsAnError) {
  TempDir dir;
  Fixture f = MakeModel();
  f.model.images.resize(2);
  for (ColmapImage& image : f.model.images) image.points2d.resize(3);
  f.model.points3d.erase(f.model.points3d.upper_bound(102), f.model.points3d.end());
  ASSERT_TRUE(WriteColmapModel(dir / "good", f.model, ColmapFormat::kBinary).ok());
  for (const std::string file : {"cameras.bin", "images.bin", "points3D.bin"}) {
    const std::string bytes = *ReadFile(dir / "good" / file);
    for (size_t size = 0; size < bytes.size(); ++size) {
      fs::remove_all(dir / "cut");
      fs::copy(dir / "good", dir / "cut");
      ASSERT_TRUE(WriteFileAtomic(dir / "cut" / file, bytes.substr(0, size)).ok());
      auto model = ReadColmapModel(dir / "cut");
      ASSERT_FALSE(model.ok()) << file << " cut to " << size << " bytes";
      EXPECT_THAT(std::string(model.status().message()), HasSubstr((dir / "cut" / file).string()))
          << size;
    }
  }
}

// A malformed binary file: `patch` overwrites bytes at `offset` of `file`.
struct MalformedBinaryCase {
  std::string name;
  std::string file;
  size_t offset;
  std::string patch;  // empty: append `append`
  std::string append;
  std::string expected;
};

std::string Bytes(uint64_t value, size_t size) {
  std::string bytes(size, '\0');
  std::memcpy(bytes.data(), &value, size);
  return bytes;
}

class MalformedColmapBinary : public ::testing::TestWithParam<MalformedBinaryCase> {};

TEST_P(MalformedColmapBinary, ErrorNamesFileRecordAndField) {
  TempDir dir;
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir.path(), f.model, ColmapFormat::kBinary).ok());
  const MalformedBinaryCase& c = GetParam();
  std::string bytes = *ReadFile(dir / c.file);
  ASSERT_LE(c.offset + c.patch.size(), bytes.size());
  bytes.replace(c.offset, c.patch.size(), c.patch);
  bytes += c.append;
  ASSERT_TRUE(WriteFileAtomic(dir / c.file, bytes).ok());
  auto model = ReadColmapModel(dir.path());
  ASSERT_FALSE(model.ok());
  EXPECT_THAT(std::string(model.status().message()),
              HasSubstr((dir / c.file).string() + ": " + c.expected));
}

// cameras.bin: count u64 at 0; camera 0 at 8 (id, model_id at 12, width at 16,
// height at 24, 3 params); camera 1 at 56. images.bin: count at 0; image 0 at 8
// (id, qvec at 12, tvec at 44, camera_id at 68, name at 72, num_points2D at 86 for image 0). points3D.bin:
// count at 0; point 0 at 8 (id, xyz at 16, rgb at 40, error at 43, track at 51).
INSTANTIATE_TEST_SUITE_P(
    Fields, MalformedColmapBinary,
    ::testing::Values(
        MalformedBinaryCase{"UnknownModelId", "cameras.bin", 12, Bytes(99, 4), "",
                            "camera 0 of 2 (byte 8): field model_id: unknown or unsupported "
                            "camera model id 99"},
        MalformedBinaryCase{"CameraCountLargerThanFile", "cameras.bin", 0, Bytes(1u << 31, 8), "",
                            "field num_cameras: 2147483648 records of at least 24 bytes each do "
                            "not fit in the 104 bytes left"},
        MalformedBinaryCase{"HugeWidth", "cameras.bin", 16, Bytes(~0ull, 8), "",
                            "camera 0 of 2 (byte 8): image size"},
        MalformedBinaryCase{"NanParam", "cameras.bin", 32, Bytes(0x7ff8000000000000ull, 8), "",
                            "camera 0 of 2 (byte 8): field params[0]: not finite"},
        MalformedBinaryCase{"DuplicateCamera", "cameras.bin", 56, Bytes(1, 4), "",
                            "camera 1 of 2 (byte 56): duplicate CAMERA_ID 1"},
        MalformedBinaryCase{"TrailingBytes", "cameras.bin", 0, "", "xyz",
                            "3 bytes after the last record"},
        MalformedBinaryCase{"ImageCountLargerThanFile", "images.bin", 0, Bytes(1ull << 40, 8),
                            "", "field num_reg_images: 1099511627776 records"},
        MalformedBinaryCase{"NonUnitQuaternion", "images.bin", 12, Bytes(0x4000000000000000ull, 8),
                            "", "image 0 of 4 (byte 8): quaternion (QW QX QY QZ) has norm 2"},
        MalformedBinaryCase{"UnknownCamera", "images.bin", 68, Bytes(9, 4), "",
                            "image 0 of 4 (byte 8): CAMERA_ID 9 is not in cameras.bin"},
        MalformedBinaryCase{"PointCountLargerThanFile", "images.bin", 86, Bytes(1ull << 40, 8),
                            "", "image 0 of 4 (byte 8): field num_points2D: 1099511627776"},
        MalformedBinaryCase{"Points3DCountLargerThanFile", "points3D.bin", 0,
                            Bytes(~0ull, 8), "", "field num_points3D: 18446744073709551615"},
        MalformedBinaryCase{"TrackLengthLargerThanFile", "points3D.bin", 51, Bytes(1ull << 40, 8),
                            "", "point3D 0 of 40 (byte 8): field track_length: 1099511627776"}),
    [](const auto& info) { return info.param.name; });

// A workspace as COLMAP leaves it: W/images, W/sparse/0/*.bin.
TEST(FindColmapWorkspace, FindsTheModelAndImagesOfAWorkspace) {
  TempDir dir;
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "w" / "sparse" / "0", f.model, ColmapFormat::kBinary).ok());
  fs::create_directories(dir / "w" / "images");
  for (const fs::path& source : {dir / "w", dir / "w" / "sparse", dir / "w" / "sparse" / "0"}) {
    auto workspace = FindColmapWorkspace(source);
    ASSERT_TRUE(workspace.ok()) << workspace.status();
    EXPECT_EQ(fs::canonical(workspace->model_dir), fs::canonical(dir / "w" / "sparse" / "0"))
        << source;
    EXPECT_EQ(fs::canonical(workspace->images_dir), fs::canonical(dir / "w" / "images"))
        << source;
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
  Fixture f = MakeModel();
  ASSERT_TRUE(WriteColmapModel(dir / "sparse", f.model).ok());
  WriteImages(f.model, dir / "images");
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

TEST(ReadColmapModel, EmptyPoints2DLineIsAllowed) {
  TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "cameras.txt", "1 SIMPLE_PINHOLE 64 48 50 32 24\n").ok());
  ASSERT_TRUE(WriteFileAtomic(dir / "images.txt",
                              "1 1 0 0 0 0 0 0 1 a.png\n\n2 1 0 0 0 1 0 0 1 b.png\n\n")
                  .ok());
  auto model = ReadColmapModel(dir.path());
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_EQ(model->images.size(), 2u);
  EXPECT_EQ(model->images[1].name, "b.png");
  EXPECT_FALSE(model->has_points3d);
}

}  // namespace
}  // namespace ibr
