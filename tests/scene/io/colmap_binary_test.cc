#include "scene/io/colmap_binary.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "common/fs.h"
#include "tests/scene/io/colmap_fixture.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::ColmapFixture;
using ::ibr::testing::ExpectSameColmapModel;
using ::ibr::testing::MakeColmapFixture;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

TEST(ReadColmapBinary, ReadsBackWhatWriteColmapBinaryWrote) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture(ColmapCameraModel::kOpenCv);
  ASSERT_TRUE(WriteColmapBinary(dir.path(), f.model).ok());
  EXPECT_TRUE(fs::exists(dir / "points3D.bin"));
  EXPECT_FALSE(fs::exists(dir / "cameras.txt"));
  auto model = ReadColmapBinary(dir.path());
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->format, ColmapFormat::kBinary);
  ExpectSameColmapModel(f.model, *model);
}

// Every truncation of every file is an error naming the file: never a crash,
// never a model read from part of a file.
TEST(ReadColmapBinary, EveryTruncationOfEveryFileIsAnErrorNamingIt) {
  TempDir dir;
  ColmapFixture f = MakeColmapFixture();
  f.model.images.resize(2);
  for (ColmapImage& image : f.model.images) image.points2d.resize(3);
  f.model.points3d.erase(f.model.points3d.upper_bound(102), f.model.points3d.end());
  fs::create_directories(dir / "good");
  ASSERT_TRUE(WriteColmapBinary(dir / "good", f.model).ok());
  for (const std::string file : {"cameras.bin", "images.bin", "points3D.bin"}) {
    const std::string bytes = *ReadFile(dir / "good" / file);
    for (size_t size = 0; size < bytes.size(); ++size) {
      fs::remove_all(dir / "cut");
      fs::copy(dir / "good", dir / "cut");
      ASSERT_TRUE(WriteFileAtomic(dir / "cut" / file, bytes.substr(0, size)).ok());
      auto model = ReadColmapBinary(dir / "cut");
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
  ColmapFixture f = MakeColmapFixture();
  ASSERT_TRUE(WriteColmapBinary(dir.path(), f.model).ok());
  const MalformedBinaryCase& c = GetParam();
  std::string bytes = *ReadFile(dir / c.file);
  ASSERT_LE(c.offset + c.patch.size(), bytes.size());
  bytes.replace(c.offset, c.patch.size(), c.patch);
  bytes += c.append;
  ASSERT_TRUE(WriteFileAtomic(dir / c.file, bytes).ok());
  auto model = ReadColmapBinary(dir.path());
  ASSERT_FALSE(model.ok());
  EXPECT_THAT(std::string(model.status().message()),
              HasSubstr((dir / c.file).string() + ": " + c.expected));
}

// cameras.bin: count u64 at 0; camera 0 at 8 (id, model_id at 12, width at 16,
// height at 24, 3 params); camera 1 at 56. images.bin: count at 0; image 0 at 8
// (id, qvec at 12, tvec at 44, camera_id at 68, name at 72, num_points2D at 86 for image 0).
// points3D.bin: count at 0; point 0 at 8 (id, xyz at 16, rgb at 40, error at 43, track at 51).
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
        MalformedBinaryCase{"ImageCountLargerThanFile", "images.bin", 0, Bytes(1ull << 40, 8), "",
                            "field num_reg_images: 1099511627776 records"},
        MalformedBinaryCase{"NonUnitQuaternion", "images.bin", 12, Bytes(0x4000000000000000ull, 8),
                            "", "image 0 of 4 (byte 8): quaternion (QW QX QY QZ) has norm 2"},
        MalformedBinaryCase{"UnknownCamera", "images.bin", 68, Bytes(9, 4), "",
                            "image 0 of 4 (byte 8): CAMERA_ID 9 is not in cameras.bin"},
        MalformedBinaryCase{"PointCountLargerThanFile", "images.bin", 86, Bytes(1ull << 40, 8), "",
                            "image 0 of 4 (byte 8): field num_points2D: 1099511627776"},
        MalformedBinaryCase{"Points3DCountLargerThanFile", "points3D.bin", 0, Bytes(~0ull, 8), "",
                            "field num_points3D: 18446744073709551615"},
        MalformedBinaryCase{"TrackLengthLargerThanFile", "points3D.bin", 51, Bytes(1ull << 40, 8),
                            "", "point3D 0 of 40 (byte 8): field track_length: 1099511627776"}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace ibr
