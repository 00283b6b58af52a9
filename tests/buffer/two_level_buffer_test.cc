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

  void Buffer(int image) {
    ASSERT_TRUE(buffer_.Require(image, 100).ok());
    ASSERT_TRUE(buffer_.Arrive(image, 100, 100, std::make_shared<int>(image)).ok());
  }
};

TEST_F(TwoLevelBufferTest, RequireTakesACommunicationSlot) {
  ASSERT_TRUE(buffer_.Require(4, 1000).ok());
  EXPECT_EQ(buffer_.state(4), ImageState::kTransmission);
  EXPECT_EQ(buffer_.expected(4), 1000u);
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 2);
  EXPECT_EQ(buffer_.FreeTextureSlots(), 2);
  EXPECT_THAT(buffer_.CommunicationImages(ImageState::kTransmission), ElementsAre(4));
}

TEST_F(TwoLevelBufferTest, PartialArrivalKeepsTransmissionCompleteArrivalBuffers) {
  ASSERT_TRUE(buffer_.Require(4, 1000).ok());
  ASSERT_TRUE(buffer_.Arrive(4, 400, 1000).ok());
  EXPECT_EQ(buffer_.state(4), ImageState::kTransmission);
  EXPECT_EQ(buffer_.received(4), 400u);
  ASSERT_TRUE(buffer_.Arrive(4, 1000, 1000, std::make_shared<int>(7)).ok());
  EXPECT_EQ(buffer_.state(4), ImageState::kBuffered);
  EXPECT_EQ(*std::static_pointer_cast<const int>(buffer_.payload(4)), 7);
  EXPECT_THAT(buffer_.Arrive(4, 1000, 1000), StatusIs(kForbidden, "Arrive image 4"));
}

TEST_F(TwoLevelBufferTest, ArrivalMayNotGoBackwardsOrPastTheSize) {
  ASSERT_TRUE(buffer_.Require(4, 1000).ok());
  ASSERT_TRUE(buffer_.Arrive(4, 400, 1000).ok());
  EXPECT_THAT(buffer_.Arrive(4, 300, 1000), StatusIs(kForbidden, "must grow"));
  EXPECT_THAT(buffer_.Arrive(4, 1001, 1000), StatusIs(kForbidden, "must grow"));
  EXPECT_EQ(buffer_.received(4), 400u);
}

TEST_F(TwoLevelBufferTest, PromoteDemoteAndSwapMovePointersNotSlots) {
  Buffer(1);
  Buffer(2);
  Buffer(3);
  const int slot_of_1 = buffer_.slot(1);
  ASSERT_TRUE(buffer_.Promote(1).ok());
  ASSERT_TRUE(buffer_.Promote(2).ok());
  EXPECT_THAT(buffer_.TextureImages(), ElementsAre(1, 2));
  EXPECT_EQ(buffer_.slot(1), slot_of_1);  // the image data did not move
  EXPECT_EQ(buffer_.state(1), ImageState::kTexture);
  EXPECT_THAT(buffer_.Promote(3), StatusIs(kForbidden, "no free texture slot"));
  ASSERT_TRUE(buffer_.Swap(3, 1).ok());
  EXPECT_EQ(buffer_.state(3), ImageState::kTexture);
  EXPECT_EQ(buffer_.state(1), ImageState::kBuffered);
  EXPECT_THAT(buffer_.TextureImages(), ElementsAre(3, 2));
  EXPECT_EQ(buffer_.slot(1), slot_of_1);
  ASSERT_TRUE(buffer_.Demote(2).ok());
  EXPECT_EQ(buffer_.state(2), ImageState::kBuffered);
  EXPECT_EQ(buffer_.FreeTextureSlots(), 1);
}

TEST_F(TwoLevelBufferTest, RemoveAndCancelFreeTheSlot) {
  Buffer(1);
  ASSERT_TRUE(buffer_.Require(2).ok());
  ASSERT_TRUE(buffer_.Require(3).ok());
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 0);
  EXPECT_THAT(buffer_.Require(4), StatusIs(kForbidden, "no free communication slot"));
  ASSERT_TRUE(buffer_.Remove(1).ok());
  EXPECT_EQ(buffer_.state(1), ImageState::kRemote);
  EXPECT_EQ(buffer_.slot(1), -1);
  EXPECT_EQ(buffer_.payload(1), nullptr);
  ASSERT_TRUE(buffer_.Cancel(2).ok());  // active: no longer ideal
  ASSERT_TRUE(buffer_.Cancel(3).ok());  // passive: the transfer failed
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 3);
  EXPECT_THAT(buffer_.CommunicationImages(ImageState::kTransmission), IsEmpty());
  ASSERT_TRUE(buffer_.Require(2).ok());  // a cancelled image can be required again
}

TEST_F(TwoLevelBufferTest, DemoteNeedsAFreeCommunicationSlot) {
  Buffer(1);
  ASSERT_TRUE(buffer_.Promote(1).ok());
  ASSERT_TRUE(buffer_.Require(2).ok());
  ASSERT_TRUE(buffer_.Require(3).ok());
  ASSERT_TRUE(buffer_.Require(4).ok());
  EXPECT_THAT(buffer_.Demote(1), StatusIs(kForbidden, "no free communication slot"));
  EXPECT_EQ(buffer_.state(1), ImageState::kTexture);
}

// Every action from every state that Fig. 4.1 does not allow is refused and
// changes nothing.
TEST_F(TwoLevelBufferTest, ForbiddenTransitionsChangeNothing) {
  Buffer(1);                         // Buffered
  Buffer(2);
  ASSERT_TRUE(buffer_.Promote(2).ok());  // Texture
  ASSERT_TRUE(buffer_.Require(3).ok());  // Transmission
  // 0 stays Remote.
  struct Case {
    int image;
    const char* action;
  };
  const std::vector<std::pair<int, std::function<absl::Status()>>> forbidden = {
      {0, [&] { return buffer_.Arrive(0, 1, 1); }},
      {0, [&] { return buffer_.Promote(0); }},
      {0, [&] { return buffer_.Demote(0); }},
      {0, [&] { return buffer_.Remove(0); }},
      {0, [&] { return buffer_.Cancel(0); }},
      {3, [&] { return buffer_.Require(3); }},
      {3, [&] { return buffer_.Promote(3); }},
      {3, [&] { return buffer_.Demote(3); }},
      {3, [&] { return buffer_.Remove(3); }},
      {1, [&] { return buffer_.Require(1); }},
      {1, [&] { return buffer_.Arrive(1, 1, 1); }},
      {1, [&] { return buffer_.Demote(1); }},
      {1, [&] { return buffer_.Cancel(1); }},
      {2, [&] { return buffer_.Require(2); }},
      {2, [&] { return buffer_.Arrive(2, 1, 1); }},
      {2, [&] { return buffer_.Promote(2); }},
      {2, [&] { return buffer_.Remove(2); }},  // texture images are never removed directly
      {2, [&] { return buffer_.Cancel(2); }},
      {1, [&] { return buffer_.Swap(1, 1); }},  // demote of a non-texture image
      {2, [&] { return buffer_.Swap(2, 2); }},  // promote of a non-buffered image
  };
  const std::vector<ImageState> before = {buffer_.state(0), buffer_.state(1), buffer_.state(2),
                                          buffer_.state(3)};
  for (const auto& [image, action] : forbidden) {
    EXPECT_THAT(action(), StatusIs(kForbidden, "image " + std::to_string(image)));
  }
  EXPECT_EQ(before, (std::vector<ImageState>{buffer_.state(0), buffer_.state(1),
                                             buffer_.state(2), buffer_.state(3)}));
  EXPECT_THAT(buffer_.TextureImages(), ElementsAre(2));
  EXPECT_EQ(buffer_.FreeCommunicationSlots(), 1);
}

}  // namespace
}  // namespace ibr
