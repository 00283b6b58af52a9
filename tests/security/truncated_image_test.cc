// Damaged images behind a fixed-up manifest: a truncated PNG, and other
// structural damage, whose SHA-256 and byte size were rewritten into the
// manifest so that hash and size match. What must hold: a peer checks the
// structure of what it loads, once at start and without an image codec
// (ibrd links none): PNG chunks, CRCs, the image data inflating to its size,
// IEND last; JPEG segments and EOI. The damaged file is refused naming it;
// an honest scene is served whole.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "common/fs.h"
#include "common/sha256.h"
#include "peer/image_store.h"
#include "scene/image_header.h"
#include "scene/io/image_io.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyDepthMaps;
using ::ibr::testing::WriteTinyScene;
using ::testing::HasSubstr;

class TruncatedImageTest : public ::testing::Test {
 protected:
  void SetUp() override { manifest_ = WriteTinyScene(dir_.path(), 3); }

  // Replaces image `index`'s file and fixes its manifest entry up to match.
  void Forge(size_t index, const std::string& bytes) {
    ReferenceImage& image = manifest_.images[index];
    ASSERT_TRUE(WriteFileAtomic(dir_.path() / kImagesDirName / image.name, bytes).ok());
    image.byte_size = bytes.size();
    image.sha256 = Sha256Hex(bytes);
    ASSERT_TRUE(WriteManifest(dir_.path(), manifest_).ok());
  }
  std::string Bytes(size_t index) {
    return *ReadFile(dir_.path() / kImagesDirName / manifest_.images[index].name);
  }

  TempDir dir_;
  SceneManifest manifest_;
};

TEST_F(TruncatedImageTest, APeerRefusesATruncatedPngWhoseHashWasFixedUp) {
  const std::string whole = Bytes(1);
  Forge(1, whole.substr(0, whole.size() * 2 / 3));
  const std::string path = (dir_.path() / kImagesDirName / manifest_.images[1].name).string();
  EXPECT_THAT(ImageStore::Open(dir_.path(), /*require_all=*/false).status(),
              StatusIs(absl::StatusCode::kDataLoss, path));
  EXPECT_THAT(ImageStore::Open(dir_.path(), /*require_all=*/false).status(),
              StatusIs(absl::StatusCode::kDataLoss, "PNG cut"));
  // `ibr peer` stops before it listens, naming the file.
  const auto peer = RunCommand(IbrBinary() + " peer --scene " + dir_.path().string() +
                               " --tracker 127.0.0.1:1 --listen 127.0.0.1:0");
  EXPECT_NE(peer.exit_code, 0);
  EXPECT_THAT(peer.output, HasSubstr(path));
  EXPECT_THAT(peer.output, HasSubstr("PNG cut"));
}

TEST_F(TruncatedImageTest, EveryKindOfStructuralDamageIsRefused) {
  const std::string png = Bytes(0);
  std::string flipped = png;
  flipped[png.size() / 2] ^= 0x10;  // inside IDAT: its CRC fails
  EXPECT_THAT(CheckImageStructure(flipped), StatusIs(absl::StatusCode::kDataLoss, "CRC"));
  EXPECT_THAT(CheckImageStructure(png + "trailing"),
              StatusIs(absl::StatusCode::kDataLoss, "8 bytes after the IEND chunk"));
  EXPECT_THAT(CheckImageStructure(png.substr(0, png.size() - 12)),
              StatusIs(absl::StatusCode::kDataLoss, "no IEND chunk"));
  EXPECT_THAT(CheckImageStructure(png.substr(0, 33) + png.substr(png.size() - 12)),
              StatusIs(absl::StatusCode::kDataLoss, "no IDAT"));
  cv::Mat noise(96, 128, CV_8UC3);
  cv::randu(noise, 0, 255);
  absl::StatusOr<std::string> jpeg = EncodeImage(noise, ImageEncoding::kJpeg);
  ASSERT_TRUE(jpeg.ok());
  EXPECT_TRUE(CheckImageStructure(*jpeg).ok());
  EXPECT_THAT(CheckImageStructure(jpeg->substr(0, jpeg->size() - 40)),
              StatusIs(absl::StatusCode::kDataLoss, "EOI"));
  EXPECT_THAT(CheckImageStructure(jpeg->substr(0, 100)),
              StatusIs(absl::StatusCode::kDataLoss, "JPEG cut"));
}

// Image data whose zlib stream is whole and CRCs right, but one row short:
// only the inflate sees it.
TEST_F(TruncatedImageTest, ImageDataOfTheWrongSizeIsRefused) {
  absl::StatusOr<std::string> small =
      EncodeImage(cv::Mat(23, 32, CV_8UC3, cv::Scalar(1, 2, 3)), ImageEncoding::kPng);
  ASSERT_TRUE(small.ok());
  std::string lying = *small;
  lying[23] = 24;  // IHDR height 23 -> 24
  const uint32_t crc =
      static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(lying.data() + 12), 17));
  for (int i = 0; i < 4; ++i) lying[29 + i] = static_cast<char>(crc >> (24 - 8 * i));
  EXPECT_THAT(CheckImageStructure(lying),
              StatusIs(absl::StatusCode::kDataLoss, "its IHDR size implies"));
}

TEST_F(TruncatedImageTest, HonestFilesOfEveryKindPass) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3}) {
    cv::Mat pixels(17, 29, type);
    cv::randu(pixels, 0, 255);
    std::vector<uchar> png;
    ASSERT_TRUE(cv::imencode(".png", pixels, png));
    EXPECT_TRUE(CheckImageStructure(std::string(png.begin(), png.end())).ok()) << type;
  }
  manifest_ = WriteTinyDepthMaps(dir_.path(), manifest_);
  absl::StatusOr<Scene> scene = LoadScene(dir_.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_TRUE(scene->warnings.empty());
  EXPECT_EQ(scene->depth_present.size(), 3u);
  absl::StatusOr<std::unique_ptr<ImageStore>> store = ImageStore::Open(dir_.path(), true);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->Held().size(), 3u);
  EXPECT_EQ((*store)->HeldDepth().size(), 3u);
}

}  // namespace
}  // namespace ibr
