// Image bombs: a scene image whose PNG header claims 60000x60000 pixels (a
// file of a few KB, its SHA-256 recomputed into the manifest), and a real
// 16384x16384 PNG. What must hold: the size is read from the header and
// checked against the camera before any decode, so neither is decoded; every
// decode returns a status instead of aborting on an OpenCV error; the
// commands that show a scene leave the image out with a warning, and the
// honest images still load.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <string>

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

using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;
using ::testing::HasSubstr;

void PutBigEndian(std::string& bytes, size_t at, uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>(value >> (24 - 8 * i));
}

// `png` with IHDR's size replaced and its CRC recomputed, as an attacker does.
std::string WithIhdrSize(std::string png, uint32_t width, uint32_t height) {
  PutBigEndian(png, 16, width);
  PutBigEndian(png, 20, height);
  PutBigEndian(
      png, 29,
      static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(png.data() + 12), 17)));
  return png;
}

class ImageBombTest : public ::testing::Test {
 protected:
  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), 4);
    ReferenceImage& image = manifest_.images[kBomb];
    const std::filesystem::path path = dir_.path() / kImagesDirName / image.name;
    absl::StatusOr<std::string> bytes = ReadFile(path);
    ASSERT_TRUE(bytes.ok());
    bomb_ = WithIhdrSize(*bytes, 60000, 60000);
    ASSERT_TRUE(WriteFileAtomic(path, bomb_).ok());
    image.byte_size = bomb_.size();
    image.sha256 = Sha256Hex(bomb_);
    ASSERT_TRUE(WriteManifest(dir_.path(), manifest_).ok());
  }

  static constexpr size_t kBomb = 1;
  TempDir dir_;
  SceneManifest manifest_;
  std::string bomb_;
};

TEST_F(ImageBombTest, TheHeaderIsCheckedAgainstTheCameraBeforeAnyDecode) {
  EXPECT_THAT(
      CheckImageBytes(manifest_, manifest_.images[kBomb], bomb_, "bomb.png"),
      StatusIs(absl::StatusCode::kInvalidArgument, "image is 60000x60000 pixels but its camera 1"));
  EXPECT_THAT(DecodeImage(bomb_, "bomb.png").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "bomb.png: 60000x60000 pixels"));
}

TEST_F(ImageBombTest, LoadingTheSceneStrictlyNamesTheFile) {
  EXPECT_THAT(LoadScene(dir_.path()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, manifest_.images[kBomb].name));
}

TEST_F(ImageBombTest, TheOtherImagesStillLoadAndDecode) {
  LoadSceneOptions options;
  options.skip_unusable_images = true;
  absl::StatusOr<Scene> scene = LoadScene(dir_.path(), options);
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->present.size(), manifest_.images.size() - 1);
  ASSERT_EQ(scene->warnings.size(), 1u);
  EXPECT_THAT(scene->warnings[0], HasSubstr("60000x60000"));
  EXPECT_THAT(scene->warnings[0], HasSubstr(manifest_.images[kBomb].name));
  for (ImageId id : scene->present) {
    EXPECT_NE(id, manifest_.images[kBomb].id);
    absl::StatusOr<cv::Mat> image = LoadImage(*scene, *scene->manifest.FindImage(id));
    ASSERT_TRUE(image.ok()) << image.status();
    EXPECT_EQ(image->cols, 32);
  }
}

TEST_F(ImageBombTest, SceneInfoWarnsInsteadOfAborting) {
  const auto info = RunCommand(IbrBinary() + " scene info " + dir_.path().string());
  EXPECT_EQ(info.exit_code, 0) << info.output;
  EXPECT_THAT(info.output, HasSubstr("images: 4 (3 present"));
  EXPECT_THAT(info.output, HasSubstr("warning: "));
  EXPECT_THAT(info.output, HasSubstr("60000x60000"));
}

TEST_F(ImageBombTest, APeerDoesNotServeIt) {
  EXPECT_THAT(ImageStore::Open(dir_.path(), /*require_all=*/false).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, manifest_.images[kBomb].name));
  ImageStore store(manifest_);
  EXPECT_THAT(store.Add(manifest_.images[kBomb].id, std::make_shared<const std::string>(bomb_)),
              StatusIs(absl::StatusCode::kInvalidArgument, "60000x60000"));
  EXPECT_EQ(store.Get(manifest_.images[kBomb].id), nullptr);
}

// A 16384x16384 PNG (768 MiB of pixels once decoded): refused from its header
// whatever the camera says, and no manifest may give a camera that size.
TEST(ImageBomb, A16kImageIsRefusedBeforeItsDecode) {
  absl::StatusOr<std::string> png =
      EncodeImage(cv::Mat(4, 4, CV_8UC3, cv::Scalar(1, 2, 3)), ImageEncoding::kPng);
  ASSERT_TRUE(png.ok());
  EXPECT_THAT(
      DecodeImage(WithIhdrSize(*png, 16384, 16384), "16k.png").status(),
      StatusIs(absl::StatusCode::kInvalidArgument, "16k.png: 16384x16384 pixels, more than the"));
  TempDir dir;
  SceneManifest manifest = WriteTinyScene(dir.path(), 1);
  ASSERT_TRUE(ValidateManifest(manifest).ok());
  manifest.cameras[0].intrinsics.width = 16384;
  manifest.cameras[0].intrinsics.height = 16384;
  EXPECT_THAT(ValidateManifest(manifest),
              StatusIs(absl::StatusCode::kInvalidArgument, "16384x16384 pixels, more than"));
}

}  // namespace
}  // namespace ibr
