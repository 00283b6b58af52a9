#include "viewer/disk_fetcher.h"

#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/synchronization/notification.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

using ::ibr::testing::TempDir;

// What a fetcher reported, image by image.
class Reports : public FetchSink {
 public:
  explicit Reports(int expected) : expected_(expected) {}
  void OnProgress(RefIndex, uint64_t, uint64_t) override {}
  void OnArrived(RefIndex image, ImagePayload payload) override {
    Add(image, payload != nullptr ? "arrived" : "arrived empty");
  }
  void OnFailed(RefIndex image) override { Add(image, "failed"); }
  absl::Notification all;
  std::vector<std::string> ByImage(int images) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out(images, "none");
    for (const auto& [image, what] : reports_) out[image.value()] = what;
    return out;
  }

 private:
  void Add(RefIndex image, std::string what) {
    std::lock_guard<std::mutex> lock(mutex_);
    reports_.emplace_back(image, std::move(what));
    if (static_cast<int>(reports_.size()) == expected_) all.Notify();
  }
  std::mutex mutex_;
  int expected_;
  std::vector<std::pair<RefIndex, std::string>> reports_;
};

TEST(DiskFetcher, ReadsImagesWithTheirDepthMapsAndFailsWhatIsMissing) {
  TempDir dir;
  const SceneManifest manifest =
      ::ibr::testing::WriteTinyDepthMaps(dir.path(), ::ibr::testing::WriteTinyScene(dir.path(), 3));
  LoadSceneOptions load;
  load.verify_images = false;
  auto scene = LoadScene(dir.path(), load);
  ASSERT_TRUE(scene.ok()) << scene.status();
  std::filesystem::remove(scene->ImagePath(manifest.images[2]));
  std::mutex mutex;
  std::vector<std::pair<ImageId, bool>> made;  // image, with its depth map
  DiskFetcher fetcher(*scene, [&](ImageId id, FetchedImage fetched) {
    std::lock_guard<std::mutex> lock(mutex);
    made.emplace_back(id, fetched.depth != nullptr);
    return ImagePayload(std::make_shared<int>(1));
  });
  auto reports = std::make_shared<Reports>(3);
  for (int i = 0; i < 3; ++i) fetcher.Start(RefIndex(i), reports);
  ASSERT_TRUE(reports->all.WaitForNotificationWithTimeout(absl::Seconds(10)));
  EXPECT_EQ(reports->ByImage(3), (std::vector<std::string>{"arrived", "arrived", "failed"}));
  EXPECT_EQ(made.size(), 2u);
  for (const auto& [id, with_depth] : made) EXPECT_TRUE(with_depth) << id;
  const FetcherStats stats = fetcher.stats();
  EXPECT_EQ(stats.images, 3);
  EXPECT_EQ(stats.arrived, 2);
  EXPECT_EQ(stats.depth_arrived, 2);
  EXPECT_EQ(stats.failed, 1);
  ASSERT_EQ(stats.sources.size(), 1u);
  EXPECT_EQ(stats.sources[0].peer_id, "disk");
  EXPECT_GT(stats.sources[0].bytes, 0u);
  EXPECT_EQ(stats.bytes, stats.sources[0].bytes);
}

TEST(DiskFetcher, ACancelledFetchIsNotReported) {
  TempDir dir;
  ::ibr::testing::WriteTinyScene(dir.path(), 2);
  auto scene = LoadScene(dir.path());
  ASSERT_TRUE(scene.ok()) << scene.status();
  absl::Notification release;
  auto reports = std::make_shared<Reports>(1);
  {
    // One worker, held in the payload of image 0 until image 1, queued
    // behind it, is cancelled.
    DiskFetcher fetcher(
        *scene,
        [&](ImageId, FetchedImage) {
          release.WaitForNotification();
          return ImagePayload(std::make_shared<int>(1));
        },
        /*workers=*/1);
    fetcher.Start(RefIndex(0), reports);
    fetcher.Start(RefIndex(1), reports);
    fetcher.Cancel(RefIndex(1));
    release.Notify();
    ASSERT_TRUE(reports->all.WaitForNotificationWithTimeout(absl::Seconds(10)));
    EXPECT_EQ(fetcher.stats().cancels, 1);
  }  // joins the worker: nothing else can come
  EXPECT_EQ(reports->ByImage(2), (std::vector<std::string>{"arrived", "none"}));
}

}  // namespace
}  // namespace ibr
