#include "scene/io/colmap_text.h"

#include <gtest/gtest.h>

#include <map>
#include <string>

#include "common/fs.h"
#include "scene/io/colmap_binary.h"
#include "tests/scene/io/colmap_fixture.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::ColmapFixture;
using ::ibr::testing::MakeColmapFixture;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

// Malformed files: the error names the file and the line.
struct MalformedCase {
  std::string name;
  std::string file;
  std::string text;
  std::string expected;
};

class MalformedColmapText : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedColmapText, ErrorNamesTheFileAndLine) {
  TempDir dir;
  const std::string cameras = "# comment\n1 PINHOLE 64 48 50 50 32 24\n";
  const std::string images =
      "# IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME\n"
      "1 1 0 0 0 0 0 0 1 a.png\n"
      "10 20 -1\n";
  std::map<std::string, std::string> files = {{"cameras.txt", cameras}, {"images.txt", images}};
  files[GetParam().file] = GetParam().text;
  for (const auto& [name, text] : files) {
    ASSERT_TRUE(WriteFileAtomic(dir / name, text).ok());
  }
  auto model = ReadColmapText(dir.path());
  ASSERT_FALSE(model.ok());
  EXPECT_THAT(std::string(model.status().message()), HasSubstr(GetParam().expected));
}

INSTANTIATE_TEST_SUITE_P(
    Lines, MalformedColmapText,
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

// The binary format holds such a name.
TEST(WriteColmapText, RefusesNamesWithWhitespace) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  f.model.images[0].name = "my photo.jpg";
  EXPECT_THAT(WriteColmapText(dir.path(), f.model),
              StatusIs(absl::StatusCode::kInvalidArgument, "'my photo.jpg' has whitespace"));
  ASSERT_TRUE(WriteColmapBinary(dir.path(), f.model).ok());
  auto model = ReadColmapBinary(dir.path());
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->images[0].name, "my photo.jpg");
}

TEST(ReadColmapText, EmptyPoints2DLineIsAllowed) {
  TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "cameras.txt", "1 SIMPLE_PINHOLE 64 48 50 32 24\n").ok());
  ASSERT_TRUE(
      WriteFileAtomic(dir / "images.txt", "1 1 0 0 0 0 0 0 1 a.png\n\n2 1 0 0 0 1 0 0 1 b.png\n\n")
          .ok());
  auto model = ReadColmapText(dir.path());
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_EQ(model->images.size(), 2u);
  EXPECT_EQ(model->images[1].name, "b.png");
  EXPECT_FALSE(model->has_points3d);
}

}  // namespace
}  // namespace ibr
