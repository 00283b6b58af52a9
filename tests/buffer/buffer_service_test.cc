// The parallel sub-tasks of thesis §4.3.1 (render, buffer management, fetch).
// Run under ThreadSanitizer by `make test` (build-tsan/).
#include "buffer/buffer_service.h"

#include <glog/logging.h>
#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <random>

#include "buffer/cache_simulation.h"

namespace ibr {
namespace {

using Bytes = std::vector<uint8_t>;

// A network on threads: each fetch sends 4 chunks with random delays, fails
// with a given probability, and stops promptly when cancelled. Payloads are
// filled with the image's index, so the renderer can check what it got.
class ThreadedFetcher : public Fetcher {
 public:
  explicit ThreadedFetcher(double failure_rate) : failure_rate_(failure_rate) {}
  ~ThreadedFetcher() override {
    std::vector<std::thread> threads;
    {
      std::lock_guard lock(mutex_);
      for (auto& [image, flag] : cancel_) *flag = true;
      threads = std::move(threads_);
    }
    for (auto& t : threads) t.join();
  }

  void set_failure_rate(double rate) { failure_rate_ = rate; }
  int cancels() const { return cancels_; }

  void Start(RefIndex image, std::shared_ptr<FetchSink> sink) override {
    auto cancelled = std::make_shared<std::atomic<bool>>(false);
    std::lock_guard lock(mutex_);
    cancel_[image] = cancelled;
    const uint64_t seed = ++fetches_;
    threads_.emplace_back([=, this] {
      std::mt19937 rng(static_cast<uint32_t>(seed));
      constexpr uint64_t kSize = 4096;
      for (uint64_t sent = 1024; sent <= kSize; sent += 1024) {
        std::this_thread::sleep_for(std::chrono::microseconds(rng() % 1500));
        if (*cancelled) return;
        if (sent < kSize) sink->OnProgress(image, sent, kSize);
      }
      if (std::uniform_real_distribution<double>(0, 1)(rng) < failure_rate_) {
        sink->OnFailed(image);
      } else {
        sink->OnArrived(image,
                        std::make_shared<const Bytes>(kSize, static_cast<uint8_t>(image.value())));
      }
    });
  }

  void Cancel(RefIndex image) override {
    ++cancels_;
    std::lock_guard lock(mutex_);
    auto it = cancel_.find(image);
    if (it != cancel_.end()) *it->second = true;
  }

 private:
  std::atomic<double> failure_rate_;
  std::atomic<int> cancels_{0};
  std::mutex mutex_;
  std::map<RefIndex, std::shared_ptr<std::atomic<bool>>> cancel_;
  std::vector<std::thread> threads_;
  uint64_t fetches_ = 0;
};

BufferServiceOptions Options() {
  BufferServiceOptions options;
  options.references = SimulationReferences({});
  options.weight = AngularWeight;
  options.buffer.texture_slots = 2;
  options.buffer.communication_slots = 6;
  return options;
}

// Rendering, viewpoint updates and fetches with failures all at once: the
// renderer always gets a consistent texture set, and once the viewer stops
// (and the network heals) the ideal set arrives.
TEST(BufferService, TextureSetsStayConsistentUnderParallelRenderingAndFailingFetches) {
  ThreadedFetcher fetcher(0.2);
  auto service = BufferService::Create(Options(), &fetcher);
  ASSERT_TRUE(service.ok()) << service.status();
  std::atomic<bool> done{false};
  std::atomic<int> frames{0}, bad_frames{0};
  std::thread render([&] {
    while (!done) {
      std::shared_ptr<const TextureSet> set = (*service)->Texture();
      ASSERT_EQ(set->images.size(), set->payloads.size());
      for (size_t i = 0; i < set->images.size(); ++i) {
        const auto& bytes = *std::static_pointer_cast<const Bytes>(set->payloads[i]);
        const bool right = bytes.size() == 4096 && bytes.front() == set->images[i].value() &&
                           bytes.back() == set->images[i].value();
        bad_frames += !right;
        for (size_t j = 0; j < i; ++j) bad_frames += set->images[j] == set->images[i];
      }
      (*service)->Rendered();
      ++frames;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  SimulationCase walk;
  walk.movement = Movement::kRandom;
  walk.steps = 400;
  walk.step_ratio = 1.0;
  const std::vector<Viewpoint> path = SimulationPath(walk, {});
  for (const Viewpoint& view : path) {
    (*service)->SetViewpoint(view);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  fetcher.set_failure_rate(0);
  bool ideal = false;
  for (int attempt = 0; attempt < 500 && !ideal; ++attempt) {  // at most ~10 s
    (*service)->SetViewpoint(path.back());
    (*service)->WaitIdle();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    (*service)->WaitIdle();
    ideal = (*service)->Texture()->ideal;
  }
  done = true;
  render.join();
  EXPECT_TRUE(ideal);
  EXPECT_GT(frames, 10);
  EXPECT_EQ(bad_frames, 0);
  // How many viewpoints coalesce and how many transfers fail or are withdrawn
  // depends on timing; the accounting does not.
  const BufferStats stats = (*service)->stats();
  EXPECT_GE(stats.arrivals, 2);
  EXPECT_GE(stats.requests, stats.arrivals + stats.passive_cancels + stats.active_cancels);
}

// A network that never answers.
class StalledFetcher : public Fetcher {
 public:
  void Start(RefIndex image, std::shared_ptr<FetchSink>) override { started.push_back(image); }
  void Cancel(RefIndex image) override { cancelled.push_back(image); }
  std::vector<RefIndex> started, cancelled;  // touched on the service thread only
};

TEST(BufferService, RenderingNeverWaitsAndMovingAwayCancels) {
  StalledFetcher fetcher;
  auto service = BufferService::Create(Options(), &fetcher);
  ASSERT_TRUE(service.ok()) << service.status();
  Viewpoint view;
  view.position = Eigen::Vector3d(10, 0, -1);
  (*service)->SetViewpoint(view);
  (*service)->WaitIdle();
  // Nothing has arrived, and nothing will: the renderer still gets its
  // (empty) set at once.
  EXPECT_TRUE((*service)->Texture()->images.empty());
  EXPECT_EQ(fetcher.started.size(), 2u);
  view.position = Eigen::Vector3d(40, 0, -1);
  (*service)->SetViewpoint(view);
  (*service)->WaitIdle();
  // The two transfers for x = 10 were withdrawn before the new ones began.
  ASSERT_EQ(fetcher.cancelled.size(), 2u);
  EXPECT_EQ(fetcher.cancelled,
            std::vector<RefIndex>(fetcher.started.begin(), fetcher.started.begin() + 2));
  EXPECT_EQ(fetcher.started.size(), 4u);
  EXPECT_EQ((*service)->stats().active_cancels, 2);
}

TEST(BufferService, RejectsBadOptions) {
  StalledFetcher fetcher;
  BufferServiceOptions options = Options();
  options.policy = "nope";
  EXPECT_FALSE(BufferService::Create(options, &fetcher).ok());
  options = Options();
  options.references.clear();
  EXPECT_FALSE(BufferService::Create(options, &fetcher).ok());
}

}  // namespace
}  // namespace ibr
