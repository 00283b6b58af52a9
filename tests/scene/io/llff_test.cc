#include "scene/io/llff.h"

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "scene/io/colmap.h"
#include "scene/io/npy.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::EigenNear;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

constexpr int kViews = 10;

// A forward-facing capture like the LLFF scenes: cameras on a rough grid, all
// looking down +z at points 4..6 in front, written as poses_bounds.npy with
// images of the rows' size in images/ and a quarter of it in images_4/.
struct Fixture {
  std::vector<Camera> cameras;  // at the rows' size
  std::vector<DepthRange> bounds;
  std::vector<Eigen::Vector3d> points;
};

std::string ImageName(int i) { return absl::StrFormat("IMG_%04d.JPG", i); }

Fixture MakeLlff(const fs::path& dir) {
  Fixture f;
  fs::create_directories(dir);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  const Intrinsics k{50, 50, 32, 24, 64, 48};
  NpyMatrix poses{kViews, kLlffColumns, {}};
  for (int i = 0; i < kViews; ++i) {
    Rigid3d cam_from_world;
    cam_from_world.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(
        0.05 * unit(rng), Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized()));
    const Eigen::Vector3d centre(0.2 * (i % 4) + 0.01 * unit(rng), 0.2 * (i / 4), 0.02 * unit(rng));
    cam_from_world.translation = -(cam_from_world.rotation * centre);
    f.cameras.emplace_back(k, cam_from_world);
    f.bounds.push_back({3.5 + 0.01 * i, 6.5 + 0.02 * i});
    const auto row = LlffRowFromCamera(f.cameras.back(), f.bounds.back());
    poses.values.insert(poses.values.end(), row.begin(), row.end());
  }
  for (int i = 0; i < 20; ++i)
    f.points.emplace_back(0.3 * unit(rng), 0.3 * unit(rng), 5 + unit(rng));
  EXPECT_TRUE(WriteNpyMatrix(dir / "poses_bounds.npy", poses).ok());
  for (const auto& [folder, scale] : {std::pair{"images", 1}, std::pair{"images_4", 4}}) {
    fs::create_directories(dir / folder);
    for (int i = 0; i < kViews; ++i) {
      cv::Mat bgr(48 / scale, 64 / scale, CV_8UC3);
      cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
      EXPECT_TRUE(cv::imwrite((dir / folder / ImageName(i)).string(), bgr));
    }
  }
  return f;
}

ImportLlffOptions Options(const TempDir& dir) {
  ImportLlffOptions options;
  options.source = dir / "llff";
  options.out = dir / "scene";
  return options;
}

TEST(ImportLlff, PosesAndPixelsAreTheOriginals) {
  TempDir dir;
  const Fixture f = MakeLlff(dir / "llff");
  auto summary = ImportLlff(Options(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->references, kViews);
  EXPECT_EQ(summary->images_dir, dir / "llff" / "images");
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->manifest.images.size(), static_cast<size_t>(kViews));
  EXPECT_EQ(scene->manifest.cameras.size(), 1u);
  for (int i = 0; i < kViews; ++i) {
    const ReferenceImage& image = scene->manifest.images[i];
    EXPECT_EQ(image.name, ImageName(i));
    EXPECT_EQ(image.encoding, ImageEncoding::kJpeg);
    const Camera camera = scene->manifest.CameraOf(image);
    const Rigid3d& want = f.cameras[i].cam_from_world();
    EXPECT_NEAR(camera.cam_from_world().rotation.angularDistance(want.rotation), 0, 1e-9);
    EXPECT_THAT(camera.cam_from_world().translation, EigenNear(want.translation, 1e-9));
    EXPECT_EQ(camera.intrinsics(), f.cameras[i].intrinsics());
    EXPECT_EQ(image.depth_range, f.bounds[i]);
    for (const Eigen::Vector3d& point : f.points) {
      auto got = camera.ImgFromWorld(point);
      auto expected = f.cameras[i].ImgFromWorld(point);
      ASSERT_TRUE(got && expected);
      EXPECT_LT((*got - *expected).norm(), 0.01);
    }
  }
  EXPECT_EQ(*ReadFile(dir / "scene" / "images" / ImageName(3)),
            *ReadFile(dir / "llff" / "images" / ImageName(3)));
}

// The axes, by hand: LLFF's [down, right, backwards] = world y, x, -z is our
// identity rotation, and a point 10 in front of the centre lands on the image
// centre.
TEST(LlffViewFromRow, ConvertsLlffAxesToOurs) {
  const double row[kLlffColumns] = {0,   1, 0,  1, 48,  //
                                    1,   0, 0,  2, 64,  //
                                    0,   0, -1, 3, 50,  //
                                    0.5, 20};
  auto view = LlffViewFromRow(row, 64, 48);
  ASSERT_TRUE(view.ok()) << view.status();
  EXPECT_NEAR(
      view->camera.cam_from_world().rotation.angularDistance(Eigen::Quaterniond::Identity()), 0,
      1e-15);
  EXPECT_THAT(view->camera.Center(), EigenNear(Eigen::Vector3d(1, 2, 3), 1e-15));
  auto centre = view->camera.ImgFromWorld(Eigen::Vector3d(1, 2, 13));
  ASSERT_TRUE(centre.has_value());
  EXPECT_THAT(*centre, EigenNear(Eigen::Vector2d(32, 24), 1e-12));
  // Right of the optical axis in the world (+x) is right in the image.
  EXPECT_GT(view->camera.ImgFromWorld(Eigen::Vector3d(2, 2, 13))->x(), 32);
  EXPECT_GT(view->camera.ImgFromWorld(Eigen::Vector3d(1, 3, 13))->y(), 24);
}

TEST(ImportLlff, DownsampledImagesScaleTheIntrinsics) {
  TempDir dir;
  const Fixture f = MakeLlff(dir / "llff");
  fs::remove_all(dir / "llff" / "images");
  auto summary = ImportLlff(Options(dir));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->images_dir, dir / "llff" / "images_4");
  EXPECT_DOUBLE_EQ(summary->scale, 0.25);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->manifest.cameras[0].intrinsics, (Intrinsics{12.5, 12.5, 8, 6, 16, 12}));
  for (int i = 0; i < kViews; ++i) {
    const Camera camera = scene->manifest.CameraOf(scene->manifest.images[i]);
    for (const Eigen::Vector3d& point : f.points) {
      EXPECT_LT((*camera.ImgFromWorld(point) - *f.cameras[i].ImgFromWorld(point) / 4).norm(), 0.01);
    }
  }
}

TEST(ImportLlff, StandardSplitHoldsOutEveryEighthImage) {
  TempDir dir;
  const Fixture f = MakeLlff(dir / "llff");
  ImportLlffOptions options = Options(dir);
  options.split = DatasetSplit::kStandard;
  auto summary = ImportLlff(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->references, 8);
  EXPECT_EQ(summary->targets, 2);
  auto scene = LoadScene(dir / "scene");
  ASSERT_TRUE(scene.ok()) << scene.status();
  for (const ReferenceImage& image : scene->manifest.images) {
    EXPECT_NE(image.name, ImageName(0));
    EXPECT_NE(image.name, ImageName(8));
  }
  auto targets = ReadColmapModel(dir / "scene" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  ASSERT_EQ(targets->images.size(), 2u);
  EXPECT_EQ(targets->images[1].name, ImageName(8));
  EXPECT_NEAR(targets->images[1].cam_from_world.rotation.angularDistance(
                  f.cameras[8].cam_from_world().rotation),
              0, 1e-9);
  EXPECT_THAT(targets->images[1].cam_from_world.translation,
              EigenNear(f.cameras[8].cam_from_world().translation, 1e-9));
  EXPECT_TRUE(fs::exists(dir / "scene" / "targets" / "images" / ImageName(8)));
}

// A .npy file of the given header, version and data.
std::string Npy(const std::string& dict, int version, size_t data_bytes) {
  std::string out = "\x93NUMPY";
  out.push_back(static_cast<char>(version));
  out.push_back('\0');
  const std::string header = dict + "\n";
  if (version == 1) {
    const uint16_t len = static_cast<uint16_t>(header.size());
    out.append(reinterpret_cast<const char*>(&len), 2);
  } else {
    const uint32_t len = static_cast<uint32_t>(header.size());
    out.append(reinterpret_cast<const char*>(&len), 4);
  }
  return out + header + std::string(data_bytes, '\0');
}

TEST(ReadNpyMatrix, ReadsEveryVersion) {
  TempDir dir;
  for (int version : {1, 2, 3}) {
    ASSERT_TRUE(WriteFileAtomic(dir / "a.npy",
                                Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 17), }",
                                    version, 2 * 17 * 8))
                    .ok());
    auto matrix = ReadNpyMatrix(dir / "a.npy", 17);
    ASSERT_TRUE(matrix.ok()) << matrix.status();
    EXPECT_EQ(matrix->rows, 2u);
  }
}

struct MalformedCase {
  std::string name;
  std::string npy;                              // empty: keep the fixture's
  std::function<void(const fs::path&)> damage;  // on the LLFF folder
  std::string expected;
};

void PrintTo(const MalformedCase& c, std::ostream* os) { *os << c.name; }

class MalformedLlff : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedLlff, ErrorNamesFileAndFieldAndWritesNothing) {
  TempDir dir;
  MakeLlff(dir / "llff");
  const MalformedCase& c = GetParam();
  if (!c.npy.empty()) {
    ASSERT_TRUE(WriteFileAtomic(dir / "llff" / "poses_bounds.npy", c.npy).ok());
  }
  if (c.damage) c.damage(dir / "llff");
  auto summary = ImportLlff(Options(dir));
  ASSERT_FALSE(summary.ok());
  EXPECT_THAT(std::string(summary.status().message()), HasSubstr("poses_bounds.npy"));
  EXPECT_THAT(std::string(summary.status().message()), HasSubstr(c.expected));
  EXPECT_FALSE(fs::exists(dir / "scene"));
}

// Rewrites one value of row `row` of the fixture's poses.
std::function<void(const fs::path&)> SetValue(size_t row, size_t col, double value) {
  return [=](const fs::path& dir) {
    auto poses = ReadNpyMatrix(dir / "poses_bounds.npy", kLlffColumns);
    ASSERT_TRUE(poses.ok());
    poses->values[row * kLlffColumns + col] = value;
    ASSERT_TRUE(WriteNpyMatrix(dir / "poses_bounds.npy", *poses).ok());
  };
}

INSTANTIATE_TEST_SUITE_P(
    Inputs, MalformedLlff,
    ::testing::Values(
        MalformedCase{
            "Float32",
            Npy("{'descr': '<f4', 'fortran_order': False, 'shape': (10, 17), }", 1, 10 * 17 * 4),
            {},
            "header field 'descr' is '<f4', expected '<f8'"},
        MalformedCase{
            "FortranOrder",
            Npy("{'descr': '<f8', 'fortran_order': True, 'shape': (10, 17), }", 1, 10 * 17 * 8),
            {},
            "header field 'fortran_order' is True"},
        MalformedCase{
            "WrongShape",
            Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (10, 15), }", 1, 10 * 15 * 8),
            {},
            "header field 'shape' is (10, 15), expected (N, 17)"},
        MalformedCase{
            "OneDimensional",
            Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (170,), }", 1, 170 * 8),
            {},
            "header field 'shape' is (170,)"},
        MalformedCase{
            "TruncatedData",
            Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (10, 17), }", 1, 9 * 17 * 8 + 5),
            {},
            "header field 'shape' says 10 rows, but the data is 1229 bytes"},
        MalformedCase{"HeaderLongerThanFile",
                      std::string("\x93NUMPY\x01\x00\xff\x7f{}", 12),
                      {},
                      "header length 32767 is more than the 2 bytes left"},
        MalformedCase{"Version4",
                      Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (10, 17), }", 4, 0),
                      {},
                      "format version 4.0 is not supported"},
        MalformedCase{"NotNpy", "PK\x03\x04 a zip", {}, "not a .npy file"},
        MalformedCase{"NonRigidRotation", "", SetValue(3, 0, 2.0),
                      "row 3 (IMG_0003.JPG): the rotation (columns 0-2, 5-7, 10-12) is not a "
                      "rotation"},
        MalformedCase{"NotFinite", "", SetValue(2, 8, std::nan("")),
                      "row 2 (IMG_0002.JPG): column 8 is not finite"},
        MalformedCase{"NearNotPositive", "", SetValue(5, 15, 0.0),
                      "row 5 (IMG_0005.JPG): bounds (columns 15, 16) are 0, "},
        MalformedCase{"WrongAspect", "", SetValue(1, 9, 100.0),
                      "row 1 (IMG_0001.JPG): hwf says 100x48 pixels, the image is 64x48"},
        MalformedCase{"ImageMissing", "",
                      [](const fs::path& dir) { fs::remove(dir / "images" / ImageName(4)); },
                      "has 10 rows but"},
        MalformedCase{"ImageNotAnImage", "",
                      [](const fs::path& dir) {
                        ASSERT_TRUE(WriteFileAtomic(dir / "images" / ImageName(6), "junk").ok());
                      },
                      "row 6 (IMG_0006.JPG)"}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace ibr
