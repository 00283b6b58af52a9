#include "peer/image_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include "common/fs.h"
#include "common/sha256.h"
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
using ::testing::ElementsAre;
using ::testing::IsEmpty;

std::shared_ptr<const std::string> Shared(std::string bytes) {
  return std::make_shared<const std::string>(std::move(bytes));
}

class ImageStoreTest : public ::testing::Test {
 protected:
  fs::path ImagePath(int index) const {
    return dir_.path() / kImagesDirName / manifest_.images[index].name;
  }
  std::string FileBytes(int index) const { return ReadFile(ImagePath(index)).value(); }
  ImageId IdAt(int index) const { return manifest_.images[index].id; }

  TempDir dir_;
  SceneManifest manifest_ = WriteTinyScene(dir_.path(), 3);
};

TEST_F(ImageStoreTest, OpenHoldsEveryImageOfAScene) {
  auto store = ImageStore::Open(dir_.path(), /*require_all=*/true);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_EQ((*store)->scene_id(), SceneIdOf(manifest_));
  EXPECT_THAT((*store)->Held(), ElementsAre(IdAt(0), IdAt(1), IdAt(2)));
  EXPECT_EQ(*(*store)->Get(IdAt(1)), FileBytes(1));
}

TEST_F(ImageStoreTest, OpenOfAShardHoldsWhatIsThereUnlessAllAreRequired) {
  fs::remove(ImagePath(1));
  auto shard = ImageStore::Open(dir_.path(), /*require_all=*/false);
  ASSERT_TRUE(shard.ok()) << shard.status();
  EXPECT_THAT((*shard)->Held(), ElementsAre(IdAt(0), IdAt(2)));
  EXPECT_EQ((*shard)->Get(IdAt(1)), nullptr);
  EXPECT_THAT(ImageStore::Open(dir_.path(), /*require_all=*/true).status(),
              StatusIs(absl::StatusCode::kNotFound, manifest_.images[1].name));
}

TEST_F(ImageStoreTest, OpenRefusesAFileThatIsNotTheManifestsNamingIt) {
  std::string bytes = FileBytes(2);
  bytes[bytes.size() / 2] ^= 1;
  ASSERT_TRUE(WriteFileAtomic(ImagePath(2), bytes).ok());
  EXPECT_THAT(ImageStore::Open(dir_.path(), /*require_all=*/false).status(),
              StatusIs(absl::StatusCode::kDataLoss, ImagePath(2).string()));
}

TEST_F(ImageStoreTest, OpenRefusesAnImageWhoseHeaderDisagreesWithItsCamera) {
  // The manifest says 64 pixels wide; the PNGs are 32 (sizes and hashes agree).
  ReplaceInFile(dir_.path() / kManifestFileName, "\"width\": 32", "\"width\": 64");
  EXPECT_THAT(ImageStore::Open(dir_.path(), /*require_all=*/true).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "image is 32x24 pixels but its camera"));
}

TEST_F(ImageStoreTest, AddTakesTheManifestsBytesOnly) {
  ImageStore store(manifest_);
  EXPECT_THAT(store.Held(), IsEmpty());
  std::string bytes = FileBytes(0);
  ASSERT_TRUE(store.Add(IdAt(0), Shared(bytes)).ok());
  EXPECT_EQ(*store.Get(IdAt(0)), bytes);

  std::string flipped = bytes;
  flipped[flipped.size() / 2] ^= 1;
  EXPECT_THAT(store.Add(IdAt(0), Shared(flipped)),
              StatusIs(absl::StatusCode::kDataLoss, "images[0] (id 1, 'img_0.png').sha256"));
  EXPECT_THAT(store.Add(IdAt(0), Shared(bytes.substr(1))),
              StatusIs(absl::StatusCode::kDataLoss, "images[0] (id 1, 'img_0.png').byte_size"));
  EXPECT_THAT(store.Add(ImageId(99), Shared(bytes)),
              StatusIs(absl::StatusCode::kNotFound, "image id 99 is not in the manifest"));
  EXPECT_THAT(store.Held(), ElementsAre(IdAt(0)));
  EXPECT_EQ(*store.Get(IdAt(0)), bytes);  // a refused Add leaves the held copy
}

TEST_F(ImageStoreTest, AddChecksTheHeaderAgainstTheEntryAndItsCamera) {
  const std::string bytes = FileBytes(0);
  SceneManifest wrong_size = manifest_;
  wrong_size.cameras[0].intrinsics.height = 48;
  EXPECT_THAT(ImageStore(wrong_size).Add(IdAt(0), Shared(bytes)),
              StatusIs(absl::StatusCode::kInvalidArgument, "says 32x48"));
  SceneManifest wrong_format = manifest_;
  wrong_format.images[0].encoding = ImageEncoding::kJpeg;
  EXPECT_THAT(ImageStore(wrong_format).Add(IdAt(0), Shared(bytes)),
              StatusIs(absl::StatusCode::kInvalidArgument, "manifest says JPEG, the file is PNG"));

  // Bytes that hash right but are no image at all: a manifest made for them.
  SceneManifest not_an_image = manifest_;
  const std::string text(100, 't');
  not_an_image.images[0].byte_size = text.size();
  not_an_image.images[0].sha256 = Sha256Hex(text);
  EXPECT_THAT(ImageStore(not_an_image).Add(IdAt(0), Shared(text)),
              StatusIs(absl::StatusCode::kDataLoss, "neither a PNG nor a JPEG"));
}

TEST_F(ImageStoreTest, RemoveDropsAnImageAndHeldStaysAscending) {
  ImageStore store(manifest_);
  for (int index : {2, 0, 1}) ASSERT_TRUE(store.Add(IdAt(index), Shared(FileBytes(index))).ok());
  EXPECT_THAT(store.Held(), ElementsAre(IdAt(0), IdAt(1), IdAt(2)));
  store.Remove(IdAt(1));
  store.Remove(ImageId(99));  // not held: nothing happens
  EXPECT_THAT(store.Held(), ElementsAre(IdAt(0), IdAt(2)));
  EXPECT_EQ(store.Get(IdAt(1)), nullptr);
}

TEST_F(ImageStoreTest, HoldsDepthMapsAndLeavesOutABadOneWithItsImageServed) {
  const SceneManifest with_depth = WriteTinyDepthMaps(dir_.path(), manifest_);
  const fs::path bad = dir_.path() / kDepthDirName / DepthMapName(IdAt(1));
  std::string bytes = ReadFile(bad).value();
  bytes[bytes.size() / 2] ^= 1;
  ASSERT_TRUE(WriteFileAtomic(bad, bytes).ok());
  auto store = ImageStore::Open(dir_.path(), /*require_all=*/true);
  ASSERT_TRUE(store.ok()) << store.status();
  EXPECT_THAT((*store)->Held(), ElementsAre(IdAt(0), IdAt(1), IdAt(2)));
  EXPECT_THAT((*store)->HeldDepth(), ElementsAre(IdAt(0), IdAt(2)));
  EXPECT_EQ((*store)->GetDepth(IdAt(1)), nullptr);
  EXPECT_EQ(*(*store)->GetDepth(IdAt(2)),
            ReadFile(dir_.path() / kDepthDirName / DepthMapName(IdAt(2))).value());
  // Checked like images; refused when the manifest lists none.
  EXPECT_THAT((*store)->AddDepth(IdAt(1), Shared(bytes)),
              StatusIs(absl::StatusCode::kDataLoss, "(id 2, 'img_1.png').depth.sha256"));
  EXPECT_THAT(ImageStore(manifest_).AddDepth(IdAt(0), Shared(bytes)),
              StatusIs(absl::StatusCode::kNotFound, "lists no depth map"));
  (*store)->Remove(IdAt(2));
  EXPECT_THAT((*store)->HeldDepth(), ElementsAre(IdAt(0)));
  EXPECT_EQ(with_depth.images.size(), 3u);
}

}  // namespace
}  // namespace ibr
