#include "scene/scene.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/fs.h"
#include "common/sha256.h"
#include "scene/io/depth_io.h"
#include "scene/io/image_io.h"
#include "scene/io/mask_io.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::ReplaceInFile;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyDepthMaps;
using ::ibr::testing::WriteTinyScene;
using ::testing::HasSubstr;

TEST(LoadScene, RoundTripsTheManifest) {
  TempDir dir;
  const SceneManifest written = WriteTinyScene(dir.path(), 3);
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  const SceneManifest& read = scene->manifest;
  EXPECT_EQ(read.name, "tiny");
  ASSERT_EQ(read.images.size(), 3u);
  EXPECT_EQ(read.images[2].name, written.images[2].name);
  EXPECT_EQ(read.images[2].sha256, written.images[2].sha256);
  EXPECT_EQ(read.images[2].depth_range, written.images[2].depth_range);
  EXPECT_TRUE(read.images[2].cam_from_world.translation.isApprox(
      written.images[2].cam_from_world.translation));
  EXPECT_EQ(read.cameras[0].intrinsics, written.cameras[0].intrinsics);
  EXPECT_EQ(scene->present.size(), 3u);
  EXPECT_EQ(SceneIdOf(read), SceneIdOf(written));
  auto image = LoadImage(*scene, read.images[1]);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->cols, 32);
}

TEST(SceneIdOf, ChangesWithAnyField) {
  TempDir dir;
  SceneManifest manifest = WriteTinyScene(dir.path(), 2);
  const std::string id = SceneIdOf(manifest);
  EXPECT_EQ(id.size(), 64u);
  manifest.images[1].depth_range.far += 1e-9;
  EXPECT_NE(SceneIdOf(manifest), id);
}

// Each bad manifest field gives an error that names the file and the field.
struct BadManifestCase {
  std::string name;
  std::string from;  // text in scene.json of the tiny scene
  std::string to;
  std::string expected;  // in the message
};

class BadManifest : public ::testing::TestWithParam<BadManifestCase> {};

TEST_P(BadManifest, ErrorNamesFileAndField) {
  TempDir dir;
  WriteTinyScene(dir.path(), 2);
  ReplaceInFile(dir / "scene.json", GetParam().from, GetParam().to);
  auto scene = LoadScene(dir.path());
  ASSERT_FALSE(scene.ok());
  EXPECT_THAT(std::string(scene.status().message()), HasSubstr("scene.json"));
  EXPECT_THAT(std::string(scene.status().message()), HasSubstr(GetParam().expected));
}

INSTANTIATE_TEST_SUITE_P(
    Fields, BadManifest,
    ::testing::Values(
        BadManifestCase{"NonUnitQuaternion", "\"qw\": 1", "\"qw\": 1.5",
                        "images[0] (id 1, 'img_0.png').pose.qw/qx/qy/qz: quaternion norm"},
        BadManifestCase{"NonFiniteQuaternion", "\"qw\": 1", "\"qw\": \"NaN\"", "not finite"},
        BadManifestCase{"ZeroFocal", "\"fx\": 30", "\"fx\": 0", "cameras[0] (id 1).intrinsics.fx"},
        BadManifestCase{"NegativeFocal", "\"fy\": 30", "\"fy\": -30",
                        "focal length must be positive"},
        BadManifestCase{"ZeroWidth", "\"width\": 32", "\"width\": 0", "intrinsics.width/height"},
        BadManifestCase{"BadDepthRange", "\"near\": 1", "\"near\": 20",
                        "images[0] (id 1, 'img_0.png').depth_range"},
        BadManifestCase{"UnknownCamera", "\"camera_id\": 1", "\"camera_id\": 7",
                        ".camera_id: no camera with id 7"},
        BadManifestCase{"DuplicateName", "img_1.png", "img_0.png", "duplicate name"},
        BadManifestCase{"EscapingName", "img_1.png", "../img_1.png",
                        ".name: name must not contain"},
        BadManifestCase{"UnknownField", "\"name\": \"tiny\"", "\"nmae\": \"tiny\"", "nmae"},
        BadManifestCase{"NotJson", "{", "[", "not a valid ibr.v1.SceneManifest"}),
    [](const auto& info) { return info.param.name; });

TEST(LoadScene, MissingImageNamesTheFile) {
  TempDir dir;
  WriteTinyScene(dir.path(), 2);
  fs::remove(dir / "images" / "img_1.png");
  EXPECT_THAT(LoadScene(dir.path()).status(),
              StatusIs(absl::StatusCode::kNotFound, "images/img_1.png"));
  // A shard holds only some images: allowed when asked.
  LoadSceneOptions shard;
  shard.require_all_images = false;
  auto scene = LoadScene(dir.path(), shard);
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->present, std::vector<ImageId>{ImageId(1)});
}

TEST(LoadScene, ShaMismatchNamesTheFileAndField) {
  TempDir dir;
  WriteTinyScene(dir.path(), 2);
  auto bytes = ReadFile(dir / "images" / "img_0.png");
  ASSERT_TRUE(bytes.ok());
  (*bytes)[bytes->size() / 2] ^= 0x55;
  ASSERT_TRUE(WriteFileAtomic(dir / "images" / "img_0.png", *bytes).ok());
  EXPECT_THAT(LoadScene(dir.path()).status(), StatusIs(absl::StatusCode::kDataLoss, "img_0.png')"));
  EXPECT_THAT(LoadScene(dir.path()).status(),
              StatusIs(absl::StatusCode::kDataLoss, ".sha256: mismatch"));
}

TEST(LoadScene, UnreadableImageNamesTheFile) {
  TempDir dir;
  SceneManifest manifest = WriteTinyScene(dir.path(), 2);
  // A file whose size and hash match the manifest but that is no image.
  const std::string garbage(100, 'g');
  ASSERT_TRUE(WriteFileAtomic(dir / "images" / "img_1.png", garbage).ok());
  manifest.images[1].byte_size = garbage.size();
  manifest.images[1].sha256 = Sha256Hex(garbage);
  ASSERT_TRUE(WriteManifest(dir.path(), manifest).ok());
  EXPECT_THAT(LoadScene(dir.path()).status(), StatusIs(absl::StatusCode::kDataLoss, "img_1.png')"));
  // Loading checks the header without decoding; decoding says why too.
  EXPECT_THAT(LoadScene(dir.path()).status(),
              StatusIs(absl::StatusCode::kDataLoss, "neither a PNG nor a JPEG"));
  EXPECT_THAT(DecodeImage(garbage, "img_1.png").status(),
              StatusIs(absl::StatusCode::kDataLoss, "img_1.png: neither a PNG nor a JPEG"));
}

TEST(LoadScene, PixelSizeDisagreeingWithCameraIsNamed) {
  TempDir dir;
  SceneManifest manifest = WriteTinyScene(dir.path(), 2);
  cv::Mat small(10, 12, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(WriteReferenceImage(dir / "images", small, manifest.images[0]).ok());
  ASSERT_TRUE(WriteManifest(dir.path(), manifest).ok());
  EXPECT_THAT(LoadScene(dir.path()).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "image is 12x10 pixels but its camera 1 (cameras.intrinsics.width/height) "
                       "says 32x24"));
}

TEST(LoadScene, DirectoryWithoutAManifestIsNotFound) {
  TempDir dir;
  EXPECT_THAT(LoadScene(dir.path()).status(),
              StatusIs(absl::StatusCode::kNotFound, "is " + dir.path().string() + " a scene"));
}

TEST(WriteManifest, RefusesAnInvalidManifestAndKeepsTheOldFile) {
  TempDir dir;
  SceneManifest manifest = WriteTinyScene(dir.path(), 2);
  const auto before = ReadFile(dir / "scene.json");
  manifest.cameras[0].intrinsics.fx = -1;
  EXPECT_THAT(WriteManifest(dir.path(), manifest),
              StatusIs(absl::StatusCode::kInvalidArgument, "refusing to write"));
  EXPECT_EQ(*ReadFile(dir / "scene.json"), *before);
}

TEST(LoadScene, ReadsAndChecksDepthMaps) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyDepthMaps(dir.path(), WriteTinyScene(dir.path(), 2));
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_TRUE(scene->manifest.images[1].depth.has_value());
  EXPECT_EQ(*scene->manifest.images[1].depth, *manifest.images[1].depth);
  EXPECT_EQ(scene->depth_present, (std::vector<ImageId>{ImageId(1), ImageId(2)}));
  EXPECT_TRUE(scene->warnings.empty());
  auto map = LoadDepthMap(*scene, scene->manifest.images[0]);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_NEAR(map->depth.at<float>(3, 4), 2.0f, 1e-3);
  EXPECT_NEAR(map->confidence.at<float>(3, 4), 0.5f, 0.5 / 255 + 1e-6);
  // The maps are part of the scene's identity.
  SceneManifest without = manifest;
  without.images[1].depth.reset();
  EXPECT_NE(SceneIdOf(without), SceneIdOf(manifest));
}

TEST(LoadScene, MissingOrCorruptDepthMapIsAWarningNotAnError) {
  TempDir dir;
  WriteTinyDepthMaps(dir.path(), WriteTinyScene(dir.path(), 3));
  fs::remove(dir / "depth" / "1.png");
  auto bytes = ReadFile(dir / "depth" / "2.png");
  ASSERT_TRUE(bytes.ok());
  (*bytes)[bytes->size() / 2] ^= 0x55;
  ASSERT_TRUE(WriteFileAtomic(dir / "depth" / "2.png", *bytes).ok());
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->present.size(), 3u);
  EXPECT_EQ(scene->depth_present, std::vector<ImageId>{ImageId(3)});
  ASSERT_EQ(scene->warnings.size(), 2u);
  EXPECT_THAT(scene->warnings[0], HasSubstr("depth/1.png"));
  EXPECT_THAT(scene->warnings[0], HasSubstr("missing"));
  EXPECT_THAT(scene->warnings[1], HasSubstr("depth/2.png"));
  EXPECT_THAT(scene->warnings[1], HasSubstr(".depth.sha256: mismatch"));
  EXPECT_THAT(ReadDepthMapFile(*scene, scene->manifest.images[1]).status(),
              StatusIs(absl::StatusCode::kDataLoss, ".depth.sha256"));
}

// Writes a mask (the left half background) for every image of a tiny scene
// and rewrites its manifest.
SceneManifest WriteTinyMasks(const fs::path& dir, SceneManifest manifest) {
  for (ReferenceImage& image : manifest.images) {
    const Intrinsics& k = manifest.FindCamera(image.camera_id)->intrinsics;
    cv::Mat mask(k.height, k.width, CV_8UC1, cv::Scalar(kMaskForeground));
    mask.colRange(0, k.width / 2).setTo(kMaskBackground);
    EXPECT_TRUE(WriteMask(dir / kMasksDirName, mask, image).ok());
  }
  EXPECT_TRUE(WriteManifest(dir, manifest).ok());
  return manifest;
}

TEST(LoadScene, ReadsAndChecksMasks) {
  TempDir dir;
  const SceneManifest manifest = WriteTinyMasks(dir.path(), WriteTinyScene(dir.path(), 2));
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_TRUE(scene->manifest.images[1].mask.has_value());
  EXPECT_EQ(*scene->manifest.images[1].mask, *manifest.images[1].mask);
  EXPECT_EQ(scene->mask_present, (std::vector<ImageId>{ImageId(1), ImageId(2)}));
  EXPECT_TRUE(scene->warnings.empty());
  EXPECT_EQ(scene->MaskPath(scene->manifest.images[1]), dir / "masks" / "2.png");
  auto mask = LoadMask(*scene, scene->manifest.images[0]);
  ASSERT_TRUE(mask.ok()) << mask.status();
  EXPECT_EQ(mask->at<uchar>(3, 2), kMaskBackground);
  EXPECT_EQ(mask->at<uchar>(3, 30), kMaskForeground);
  // Masks are part of the scene's identity, and survive the JSON.
  SceneManifest without = manifest;
  without.images[1].mask.reset();
  EXPECT_NE(SceneIdOf(without), SceneIdOf(manifest));
  EXPECT_EQ(SceneIdOf(scene->manifest), SceneIdOf(manifest));
}

TEST(LoadScene, MissingOrCorruptMaskIsAWarningNotAnError) {
  TempDir dir;
  WriteTinyMasks(dir.path(), WriteTinyScene(dir.path(), 3));
  fs::remove(dir / "masks" / "1.png");
  auto bytes = ReadFile(dir / "masks" / "2.png");
  ASSERT_TRUE(bytes.ok());
  (*bytes)[bytes->size() / 2] ^= 0x55;
  ASSERT_TRUE(WriteFileAtomic(dir / "masks" / "2.png", *bytes).ok());
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(scene->present.size(), 3u);
  EXPECT_EQ(scene->mask_present, std::vector<ImageId>{ImageId(3)});
  ASSERT_EQ(scene->warnings.size(), 2u);
  EXPECT_THAT(scene->warnings[0], HasSubstr("masks/1.png"));
  EXPECT_THAT(scene->warnings[0], HasSubstr("missing"));
  EXPECT_THAT(scene->warnings[1], HasSubstr("masks/2.png"));
  EXPECT_THAT(scene->warnings[1], HasSubstr(".mask.sha256: mismatch"));
  EXPECT_THAT(ReadMaskFile(*scene, scene->manifest.images[1]).status(),
              StatusIs(absl::StatusCode::kDataLoss, ".mask.sha256"));
}

INSTANTIATE_TEST_SUITE_P(
    MaskFields, BadManifest,
    ::testing::Values(BadManifestCase{"MaskSha", "\"name\": \"img_0.png\",",
                                      "\"name\": \"img_0.png\", \"mask\": {\"byte_size\": 5, "
                                      "\"sha256\": \"ab\"},",
                                      "images[0] (id 1, 'img_0.png').mask.sha256: must be 64"},
                      BadManifestCase{"MaskSize", "\"name\": \"img_0.png\",",
                                      "\"name\": \"img_0.png\", \"mask\": {\"sha256\": "
                                      "\"" + std::string(64, 'a') + "\"},",
                                      "images[0] (id 1, 'img_0.png').mask.byte_size: must be"}),
    [](const auto& info) { return info.param.name; });

INSTANTIATE_TEST_SUITE_P(
    DepthFields, BadManifest,
    ::testing::Values(BadManifestCase{"DepthEncoding", "\"name\": \"img_0.png\",",
                                      "\"name\": \"img_0.png\", \"depth\": {\"encoding\": "
                                      "\"DEPTH_ENCODING_UNSPECIFIED\"},",
                                      "(id 1, 'img_0.png').depth.encoding: must be"},
                      BadManifestCase{"DepthSha", "\"name\": \"img_0.png\",",
                                      "\"name\": \"img_0.png\", \"depth\": {\"encoding\": "
                                      "\"DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8\", "
                                      "\"byte_size\": 5, \"sha256\": \"ab\"},",
                                      "images[0] (id 1, 'img_0.png').depth.sha256: must be 64"}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace ibr
