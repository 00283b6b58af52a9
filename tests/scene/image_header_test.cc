#include "scene/image_header.h"

#include <string>
#include <vector>

#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/sha256.h"
#include "scene/io/image_io.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

std::string Encoded(int width, int height, ImageEncoding encoding) {
  cv::Mat bgr(height, width, CV_8UC3, cv::Scalar(10, 20, 30));
  absl::StatusOr<std::string> bytes = EncodeImage(bgr, encoding);
  CHECK(bytes.ok());
  return *bytes;
}

TEST(ReadImageHeader, PngAndJpegSizesWithoutDecoding) {
  for (ImageEncoding encoding : {ImageEncoding::kPng, ImageEncoding::kJpeg}) {
    absl::StatusOr<ImageHeader> header = ReadImageHeader(Encoded(37, 21, encoding));
    ASSERT_TRUE(header.ok()) << header.status();
    EXPECT_EQ(header->encoding, encoding);
    EXPECT_EQ(header->width, 37);
    EXPECT_EQ(header->height, 21);
  }
}

TEST(ReadImageHeader, TruncatedOrForeignBytesAreRefused) {
  const std::string png = Encoded(8, 8, ImageEncoding::kPng);
  EXPECT_THAT(ReadImageHeader(png.substr(0, 20)).status(),
              StatusIs(absl::StatusCode::kDataLoss, "IHDR"));
  const std::string jpeg = Encoded(8, 8, ImageEncoding::kJpeg);
  EXPECT_THAT(ReadImageHeader(jpeg.substr(0, 4)).status(),
              StatusIs(absl::StatusCode::kDataLoss, "JPEG cut before its frame header"));
  EXPECT_THAT(ReadImageHeader("GIF89a...").status(),
              StatusIs(absl::StatusCode::kDataLoss, "neither a PNG nor a JPEG"));
  EXPECT_THAT(ReadImageHeader("").status(), StatusIs(absl::StatusCode::kDataLoss, "neither"));
}

// A PNG whose IHDR claims 60000x60000 pixels: the header is read and the
// decode refused before any pixel memory is taken.
TEST(DecodeImage, HugeHeaderIsRefusedBeforeDecoding) {
  std::string png = Encoded(8, 8, ImageEncoding::kPng);
  const unsigned char side[4] = {0x00, 0x00, 0xEA, 0x60};  // 60000, big-endian
  png.replace(16, 4, reinterpret_cast<const char*>(side), 4);
  png.replace(20, 4, reinterpret_cast<const char*>(side), 4);
  absl::StatusOr<ImageHeader> header = ReadImageHeader(png);
  ASSERT_TRUE(header.ok());
  EXPECT_EQ(header->width, 60000);
  EXPECT_THAT(DecodeImage(png, "huge.png").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "huge.png: 60000x60000 pixels"));
}

TEST(CheckImageBytes, HeaderMustAgreeWithTheEntryAndItsCamera) {
  SceneManifest manifest;
  manifest.cameras.push_back({CameraId(1), Intrinsics{10, 10, 4, 3, 8, 6}});
  ReferenceImage image;
  image.camera_id = CameraId(1);
  const auto entry_for = [&](const std::string& bytes, ImageEncoding encoding) {
    image.encoding = encoding;
    image.byte_size = bytes.size();
    image.sha256 = Sha256Hex(bytes);
    return image;
  };
  const std::string right = Encoded(8, 6, ImageEncoding::kPng);
  EXPECT_TRUE(CheckImageBytes(manifest, entry_for(right, ImageEncoding::kPng), right, "a").ok());
  EXPECT_THAT(CheckImageBytes(manifest, entry_for(right, ImageEncoding::kJpeg), right, "a"),
              StatusIs(absl::StatusCode::kInvalidArgument, "a.encoding: manifest says JPEG"));
  const std::string wrong = Encoded(6, 8, ImageEncoding::kPng);
  EXPECT_THAT(CheckImageBytes(manifest, entry_for(wrong, ImageEncoding::kPng), wrong, "b"),
              StatusIs(absl::StatusCode::kInvalidArgument, "b: image is 6x8 pixels"));
  ReferenceImage stale = entry_for(right, ImageEncoding::kPng);
  stale.sha256[0] = stale.sha256[0] == 'a' ? 'b' : 'a';
  EXPECT_THAT(CheckImageBytes(manifest, stale, right, "c"),
              StatusIs(absl::StatusCode::kDataLoss, "c.sha256: mismatch"));
}

// A depth map or mask file must have the layout its entry says, not only
// its size: a 16-bit grey PNG or an RGB one passes for neither.
TEST(CheckDepthMapBytes, TheLayoutMustBeTheEncodings) {
  SceneManifest manifest;
  manifest.cameras.push_back({CameraId(1), Intrinsics{10, 10, 4, 3, 8, 6}});
  ReferenceImage image;
  image.camera_id = CameraId(1);
  const auto png = [](int type) {
    std::vector<uchar> bytes;
    CHECK(cv::imencode(".png", cv::Mat(6, 8, type, cv::Scalar::all(7)), bytes));
    return std::string(bytes.begin(), bytes.end());
  };
  const auto with = [&](const std::string& bytes, DepthEncoding encoding) {
    image.depth = DepthMapFile{bytes.size(), Sha256Hex(bytes), "", encoding};
    image.mask = MaskFile{bytes.size(), Sha256Hex(bytes)};
    return image;
  };
  constexpr DepthEncoding kRgba = DepthEncoding::kInverse16Confidence8Provenance8;
  constexpr DepthEncoding kRgb = DepthEncoding::kInverse16Confidence8;
  const std::string rgba = png(CV_8UC4), rgb = png(CV_8UC3), grey = png(CV_8UC1),
                    grey16 = png(CV_16UC1);
  EXPECT_TRUE(CheckDepthMapBytes(manifest, with(rgba, kRgba), rgba, "a").ok());
  EXPECT_TRUE(CheckDepthMapBytes(manifest, with(rgb, kRgb), rgb, "a").ok());
  EXPECT_THAT(CheckDepthMapBytes(manifest, with(grey16, kRgba), grey16, "b"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "b.depth: the file is a PNG of colour type 0 at 16 bits, not 8-bit RGBA"));
  EXPECT_THAT(CheckDepthMapBytes(manifest, with(rgb, kRgba), rgb, "c"),
              StatusIs(absl::StatusCode::kInvalidArgument, "not 8-bit RGBA"));
  EXPECT_THAT(CheckDepthMapBytes(manifest, with(rgba, kRgb), rgba, "d"),
              StatusIs(absl::StatusCode::kInvalidArgument, "not 8-bit RGB"));
  EXPECT_TRUE(CheckMaskBytes(manifest, with(grey, kRgba), grey, "e").ok());
  EXPECT_THAT(CheckMaskBytes(manifest, with(grey16, kRgba), grey16, "f"),
              StatusIs(absl::StatusCode::kInvalidArgument, "f.mask: the file is a PNG of colour "
                                                           "type 0 at 16 bits, not 8-bit grey"));
  EXPECT_THAT(CheckMaskBytes(manifest, with(rgba, kRgba), rgba, "g"),
              StatusIs(absl::StatusCode::kInvalidArgument, "not 8-bit grey"));
}

}  // namespace
}  // namespace ibr
