#include "buffer/two_level_buffer.h"

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::IsEmpty;

constexpr auto kForbidden = absl::StatusCode::kFailedPrecondition;

// 10 images, 2 texture slots, 3 communication slots.
class TwoLevelBufferTest : public ::testing::Test {
 protected:
  TwoLevelBuffer buffer_{10, 2, 3};

  void Buffer(RefIndex image) {
    ASSERT_TRUE(buffer_.Require(image, 100).ok());
    ASSERT_TRUE(buffer_.Arrive(image, 100, 100, std::make_shared<RefIndex>(image)).ok());
  }
};

TEST_F(TwoLevelBufferTest, RequireTakesACommunicationSlot) {
  ASSERT_TRUE(buffer_.Require(RefIndex(4), 1000).ok());
  EXPECT_EQ(buffer_.state(RefIndex(4)), ImageState::kTransmission);
  EXPECT_EQ(buffer_.expected(RefIndex(4)), 1000u);
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 2);
  EXPECT_EQ(buffer_.FreeTextureSlots(), 2);
  EXPECT_THAT(buffer_.CommunicationImages(ImageState::kTransmission), ElementsAre(RefIndex(4)));
}

TEST_F(TwoLevelBufferTest, PartialArrivalKeepsTransmissionCompleteArrivalBuffers) {
  ASSERT_TRUE(buffer_.Require(RefIndex(4), 1000).ok());
  ASSERT_TRUE(buffer_.Arrive(RefIndex(4), 400, 1000).ok());
  EXPECT_EQ(buffer_.state(RefIndex(4)), ImageState::kTransmission);
  EXPECT_EQ(buffer_.received(RefIndex(4)), 400u);
  ASSERT_TRUE(buffer_.Arrive(RefIndex(4), 1000, 1000, std::make_shared<int>(7)).ok());
  EXPECT_EQ(buffer_.state(RefIndex(4)), ImageState::kBuffered);
  EXPECT_EQ(*std::static_pointer_cast<const int>(buffer_.payload(RefIndex(4))), 7);
  EXPECT_THAT(buffer_.Arrive(RefIndex(4), 1000, 1000), StatusIs(kForbidden, "Arrive image 4"));
}

TEST_F(TwoLevelBufferTest, ArrivalMayNotGoBackwardsOrPastTheSize) {
  ASSERT_TRUE(buffer_.Require(RefIndex(4), 1000).ok());
  ASSERT_TRUE(buffer_.Arrive(RefIndex(4), 400, 1000).ok());
  EXPECT_THAT(buffer_.Arrive(RefIndex(4), 300, 1000), StatusIs(kForbidden, "must grow"));
  EXPECT_THAT(buffer_.Arrive(RefIndex(4), 1001, 1000), StatusIs(kForbidden, "must grow"));
  EXPECT_EQ(buffer_.received(RefIndex(4)), 400u);
}

TEST_F(TwoLevelBufferTest, PromoteDemoteAndSwapMovePointersNotSlots) {
  Buffer(RefIndex(1));
  Buffer(RefIndex(2));
  Buffer(RefIndex(3));
  const int slot_of_1 = buffer_.slot(RefIndex(1));
  ASSERT_TRUE(buffer_.Promote(RefIndex(1)).ok());
  ASSERT_TRUE(buffer_.Promote(RefIndex(2)).ok());
  EXPECT_THAT(buffer_.TextureImages(), ElementsAre(RefIndex(1), RefIndex(2)));
  EXPECT_EQ(buffer_.slot(RefIndex(1)), slot_of_1);  // the image data did not move
  EXPECT_EQ(buffer_.state(RefIndex(1)), ImageState::kTexture);
  EXPECT_THAT(buffer_.Promote(RefIndex(3)), StatusIs(kForbidden, "no free texture slot"));
  ASSERT_TRUE(buffer_.Swap(RefIndex(3), RefIndex(1)).ok());
  EXPECT_EQ(buffer_.state(RefIndex(3)), ImageState::kTexture);
  EXPECT_EQ(buffer_.state(RefIndex(1)), ImageState::kBuffered);
  EXPECT_THAT(buffer_.TextureImages(), ElementsAre(RefIndex(3), RefIndex(2)));
  EXPECT_EQ(buffer_.slot(RefIndex(1)), slot_of_1);
  ASSERT_TRUE(buffer_.Demote(RefIndex(2)).ok());
  EXPECT_EQ(buffer_.state(RefIndex(2)), ImageState::kBuffered);
  EXPECT_EQ(buffer_.FreeTextureSlots(), 1);
}

TEST_F(TwoLevelBufferTest, RemoveAndCancelFreeTheSlot) {
  Buffer(RefIndex(1));
  ASSERT_TRUE(buffer_.Require(RefIndex(2)).ok());
  ASSERT_TRUE(buffer_.Require(RefIndex(3)).ok());
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 0);
  EXPECT_THAT(buffer_.Require(RefIndex(4)), StatusIs(kForbidden, "no free communication slot"));
  ASSERT_TRUE(buffer_.Remove(RefIndex(1)).ok());
  EXPECT_EQ(buffer_.state(RefIndex(1)), ImageState::kRemote);
  EXPECT_EQ(buffer_.slot(RefIndex(1)), -1);
  EXPECT_EQ(buffer_.payload(RefIndex(1)), nullptr);
  ASSERT_TRUE(buffer_.Cancel(RefIndex(2)).ok());  // active: no longer ideal
  ASSERT_TRUE(buffer_.Cancel(RefIndex(3)).ok());  // passive: the transfer failed
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 3);
  EXPECT_THAT(buffer_.CommunicationImages(ImageState::kTransmission), IsEmpty());
  ASSERT_TRUE(buffer_.Require(RefIndex(2)).ok());  // a cancelled image can be required again
}

TEST_F(TwoLevelBufferTest, DemoteNeedsAFreeCommunicationSlot) {
  Buffer(RefIndex(1));
  ASSERT_TRUE(buffer_.Promote(RefIndex(1)).ok());
  ASSERT_TRUE(buffer_.Require(RefIndex(2)).ok());
  ASSERT_TRUE(buffer_.Require(RefIndex(3)).ok());
  ASSERT_TRUE(buffer_.Require(RefIndex(4)).ok());
  EXPECT_THAT(buffer_.Demote(RefIndex(1)), StatusIs(kForbidden, "no free communication slot"));
  EXPECT_EQ(buffer_.state(RefIndex(1)), ImageState::kTexture);
}

// Every action from every state that Fig. 4.1 does not allow is refused and
// changes nothing.
TEST_F(TwoLevelBufferTest, ForbiddenTransitionsChangeNothing) {
  const RefIndex remote(0), buffered(1), texture(2), transmission(3);
  Buffer(buffered);
  Buffer(texture);
  ASSERT_TRUE(buffer_.Promote(texture).ok());
  ASSERT_TRUE(buffer_.Require(transmission).ok());
  const std::vector<std::pair<RefIndex, std::function<absl::Status()>>> forbidden = {
      {remote, [&] { return buffer_.Arrive(remote, 1, 1); }},
      {remote, [&] { return buffer_.Promote(remote); }},
      {remote, [&] { return buffer_.Demote(remote); }},
      {remote, [&] { return buffer_.Remove(remote); }},
      {remote, [&] { return buffer_.Cancel(remote); }},
      {transmission, [&] { return buffer_.Require(transmission); }},
      {transmission, [&] { return buffer_.Promote(transmission); }},
      {transmission, [&] { return buffer_.Demote(transmission); }},
      {transmission, [&] { return buffer_.Remove(transmission); }},
      {buffered, [&] { return buffer_.Require(buffered); }},
      {buffered, [&] { return buffer_.Arrive(buffered, 1, 1); }},
      {buffered, [&] { return buffer_.Demote(buffered); }},
      {buffered, [&] { return buffer_.Cancel(buffered); }},
      {texture, [&] { return buffer_.Require(texture); }},
      {texture, [&] { return buffer_.Arrive(texture, 1, 1); }},
      {texture, [&] { return buffer_.Promote(texture); }},
      {texture, [&] { return buffer_.Remove(texture); }},  // never removed directly
      {texture, [&] { return buffer_.Cancel(texture); }},
      {buffered, [&] { return buffer_.Swap(buffered, buffered); }},  // demotes a non-texture image
      {texture, [&] { return buffer_.Swap(texture, texture); }},  // promotes a non-buffered image
  };
  auto states = [&] {
    return std::vector<ImageState>{buffer_.state(remote), buffer_.state(buffered),
                                   buffer_.state(texture), buffer_.state(transmission)};
  };
  const std::vector<ImageState> before = states();
  for (const auto& [image, action] : forbidden) {
    EXPECT_THAT(action(), StatusIs(kForbidden, "image " + std::to_string(image.value())));
  }
  EXPECT_EQ(states(), before);
  EXPECT_THAT(buffer_.TextureImages(), ElementsAre(texture));
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 1);
}

}  // namespace
}  // namespace ibr
