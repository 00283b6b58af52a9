#include "buffer/buffer_manager.h"

#include <glog/logging.h>
#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using ::testing::UnorderedElementsAre;

class FakeSource : public ImageSource {
 public:
  void Fetch(RefIndex image) override { fetched.push_back(image); }
  void CancelFetch(RefIndex image) override { cancelled.push_back(image); }
  std::vector<RefIndex> fetched, cancelled;
};

// A policy for the 8 images of most of these tests.
std::unique_ptr<ReplacementPolicy> Policy(const std::string& name, int num_images = 8) {
  auto policy = MakeReplacementPolicy(name, num_images);
  CHECK(policy.ok()) << policy.status();
  return *std::move(policy);
}

// Weights that make `best` and `second` the ideal pair among 8 images, the
// others falling off with distance from `best`.
Ranking Around(int best, int second) {
  std::vector<double> w(8);
  for (int i = 0; i < 8; ++i) w[i] = 1.0 / (1 + std::abs(i - best));
  w[best] = 10;
  w[second] = 9;
  return Ranking(w);
}

class BufferManagerTest : public ::testing::Test {
 protected:
  BufferManagerTest() {
    BufferManagerOptions options;
    options.texture_slots = 2;
    options.communication_slots = 2;
    manager_ = std::make_unique<BufferManager>(8, options, Policy("pq"), &source_);
  }
  void ArriveAll() {
    for (RefIndex image : std::exchange(source_.fetched, {})) manager_->OnArrived(image, nullptr);
  }

  FakeSource source_;
  std::unique_ptr<BufferManager> manager_;
  Viewpoint view_;
};

TEST_F(BufferManagerTest, RequiresTheIdealImagesAndPromotesThemOnArrival) {
  const ViewQuality first = manager_->OnViewpoint(view_, Around(3, 4), 0);
  EXPECT_FALSE(first.any);  // nothing to render yet
  EXPECT_THAT(source_.fetched, UnorderedElementsAre(RefIndex(3), RefIndex(4)));
  ArriveAll();
  EXPECT_THAT(manager_->buffer().TextureImages(), UnorderedElementsAre(RefIndex(3), RefIndex(4)));
  const ViewQuality second = manager_->OnViewpoint(view_, Around(3, 4), 1);
  EXPECT_TRUE(second.ideal);
  EXPECT_DOUBLE_EQ(second.mean_rank, 1.5);
  EXPECT_THAT(source_.fetched, IsEmpty());
  EXPECT_EQ(manager_->stats().requests, 2);
}

TEST(BufferManagerPrefetch, FetchesTheNextInRankAndKeepsItFromActiveCancel) {
  FakeSource source;
  BufferManagerOptions options;
  options.texture_slots = 2;
  options.communication_slots = 3;  // room for one image past the ideal pair
  options.prefetch = 1;
  BufferManager manager(8, options, Policy("pq"), &source);
  Viewpoint view;
  // Around(3, 4): 3 and 4 are ideal; 2 ranks third (weight 1/2, before 5's 1/3).
  manager.OnViewpoint(view, Around(3, 4), 0);
  EXPECT_THAT(source.fetched, ElementsAre(RefIndex(3), RefIndex(4), RefIndex(2)));
  // Still wanted at the next viewpoint: not cancelled while in transit.
  manager.OnViewpoint(view, Around(3, 4), 1);
  EXPECT_THAT(source.cancelled, IsEmpty());
  for (RefIndex image : std::exchange(source.fetched, {})) manager.OnArrived(image, nullptr);
  // Moving so that 2 becomes ideal: it is already here, the texture set is ideal at once.
  const ViewQuality quality = manager.OnViewpoint(view, Around(3, 2), 2);
  EXPECT_TRUE(quality.ideal);
  EXPECT_EQ(manager.stats().requests, 3);
}

TEST_F(BufferManagerTest, QualityIsMeasuredBeforeTheRequest) {
  manager_->OnViewpoint(view_, Around(3, 4), 0);
  ArriveAll();
  // Moving on: 4 is still here and best, 5 is missing; the texture set is
  // {4, 3}, ranks 1 and 3.
  const ViewQuality quality = manager_->OnViewpoint(view_, Around(4, 5), 1);
  EXPECT_FALSE(quality.ideal);
  EXPECT_DOUBLE_EQ(quality.mean_rank, 2.0);
  EXPECT_THAT(source_.fetched, ElementsAre(RefIndex(5)));
  ArriveAll();
  EXPECT_THAT(manager_->buffer().TextureImages(), UnorderedElementsAre(RefIndex(4), RefIndex(5)));
  EXPECT_EQ(manager_->buffer().state(RefIndex(3)), ImageState::kBuffered);  // demoted, kept
}

// With as many slots as images the worst rank is an ideal one: an empty slot
// must still keep the set from being ideal.
TEST(BufferManagerQuality, EmptySlotsCountAsTheWorstRankAndAreNeverIdeal) {
  FakeSource source;
  BufferManagerOptions options;
  options.texture_slots = 2;
  options.communication_slots = 2;
  BufferManager manager(2, options, Policy("pq", 2), &source);
  const ViewQuality empty = manager.OnViewpoint(Viewpoint(), Ranking({2.0, 1.0}), 0);
  EXPECT_FALSE(empty.any);
  EXPECT_DOUBLE_EQ(empty.mean_rank, 2.0);
  EXPECT_FALSE(empty.ideal);
  manager.OnArrived(RefIndex(0), nullptr);
  const ViewQuality half = manager.Quality();
  EXPECT_TRUE(half.any);
  EXPECT_DOUBLE_EQ(half.mean_rank, 1.5);  // rank 1, and 2 for the empty slot
  EXPECT_FALSE(half.ideal);
  manager.OnArrived(RefIndex(1), nullptr);
  EXPECT_TRUE(manager.Quality().ideal);
  EXPECT_DOUBLE_EQ(manager.Quality().mean_rank, 1.5);
}

TEST_F(BufferManagerTest, CancelsTransfersThatAreNoLongerIdeal) {
  manager_->OnViewpoint(view_, Around(3, 4), 0);
  manager_->OnProgress(RefIndex(3), 10, 100);
  EXPECT_EQ(manager_->buffer().received(RefIndex(3)), 10u);
  manager_->OnViewpoint(view_, Around(6, 7), 1);  // far away before anything arrived
  EXPECT_THAT(source_.cancelled, UnorderedElementsAre(RefIndex(3), RefIndex(4)));
  EXPECT_EQ(manager_->stats().active_cancels, 2);
  EXPECT_EQ(manager_->buffer().state(RefIndex(3)), ImageState::kRemote);
  // A late result of a withdrawn transfer is dropped.
  manager_->OnArrived(RefIndex(3), nullptr);
  EXPECT_EQ(manager_->buffer().state(RefIndex(3)), ImageState::kRemote);
}

TEST_F(BufferManagerTest, AFailedTransferIsRequiredAgainAtTheNextViewpoint) {
  manager_->OnViewpoint(view_, Around(3, 4), 0);
  manager_->OnFailed(RefIndex(3));
  EXPECT_EQ(manager_->stats().passive_cancels, 1);
  EXPECT_EQ(manager_->buffer().state(RefIndex(3)), ImageState::kRemote);
  source_.fetched.clear();
  manager_->OnViewpoint(view_, Around(3, 4), 1);
  EXPECT_THAT(source_.fetched, ElementsAre(RefIndex(3)));
  EXPECT_EQ(manager_->stats().requests, 3);
}

TEST_F(BufferManagerTest, MakesRoomWithThePolicy) {
  manager_->OnViewpoint(view_, Around(0, 1), 0);
  ArriveAll();
  manager_->OnViewpoint(view_, Around(2, 3), 1);
  ArriveAll();  // texture {2, 3}; 0 and 1 demoted into the communication buffer
  EXPECT_THAT(manager_->buffer().CommunicationImages(ImageState::kBuffered),
              UnorderedElementsAre(RefIndex(0), RefIndex(1)));
  manager_->OnViewpoint(view_, Around(3, 5), 2);  // 5 needs a slot: PQ removes 0, the lighter
  EXPECT_EQ(manager_->stats().removals, 1);
  EXPECT_EQ(manager_->buffer().state(RefIndex(0)), ImageState::kRemote);
  EXPECT_EQ(manager_->buffer().state(RefIndex(1)), ImageState::kBuffered);
  EXPECT_THAT(source_.fetched, ElementsAre(RefIndex(5)));
}

TEST(BufferManager, DefersWhenEveryCommunicationSlotIsATransfer) {
  FakeSource source;
  BufferManagerOptions options;
  options.texture_slots = 2;
  options.communication_slots = 1;
  BufferManager manager(8, options, Policy("lru"), &source);
  manager.OnViewpoint(Viewpoint(), Around(3, 4), 0);
  EXPECT_THAT(source.fetched, ElementsAre(RefIndex(3)));
  EXPECT_EQ(manager.stats().deferred, 1);
  manager.OnArrived(RefIndex(3), nullptr);  // promoted: its slot is free again
  manager.OnViewpoint(Viewpoint(), Around(3, 4), 1);
  EXPECT_THAT(source.fetched, ElementsAre(RefIndex(3), RefIndex(4)));
}

}  // namespace
}  // namespace ibr
