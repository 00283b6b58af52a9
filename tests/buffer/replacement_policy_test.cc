#include "buffer/replacement_policy.h"

#include <glog/logging.h>
#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "buffer/cache_simulation.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

std::unique_ptr<ReplacementPolicy> Make(const std::string& name, const PolicyInputs& inputs = {}) {
  auto policy = MakeReplacementPolicy(name, 8, inputs);
  CHECK(policy.ok()) << policy.status();
  return *std::move(policy);
}

// Images 0..3 in slots 10..13, inserted in that order; 1 and 3 used later.
const std::vector<EvictionCandidate> kCandidates = {
    {RefIndex(0), 10}, {RefIndex(1), 11}, {RefIndex(2), 12}, {RefIndex(3), 13}};

void Fill(ReplacementPolicy& policy) {
  for (const auto& c : kCandidates) policy.OnInsert(c.image, c.slot, 0);
  policy.OnUse(RefIndex(1), 1);
  policy.OnUse(RefIndex(3), 1);
}

const Ranking kRanking(std::vector<double>{3, 1, 4, 2, 0, 0, 0, 0});

TEST(FifoPolicy, EvictsTheOldestArrival) {
  auto policy = Make("fifo");
  Fill(*policy);
  EXPECT_EQ(policy->ChooseVictim(kCandidates, kRanking, 2), RefIndex(0));
}

TEST(LruPolicy, EvictsTheLeastRecentlyUsed) {
  auto policy = Make("lru");
  Fill(*policy);
  EXPECT_EQ(policy->ChooseVictim(kCandidates, kRanking, 2), RefIndex(0));
  policy->OnUse(RefIndex(0), 2);
  EXPECT_EQ(policy->ChooseVictim(kCandidates, kRanking, 2), RefIndex(2));
}

TEST(ClockPolicy, GivesASecondChance) {
  auto policy = Make("clock");
  Fill(*policy);
  // Everything is KEEP after arrival: one round clears them, then the first
  // slot after the hand goes.
  EXPECT_EQ(policy->ChooseVictim(kCandidates, kRanking, 2), RefIndex(0));
  // Now 1..3 are DISCARD and the hand is past slot 10; a use saves image 1.
  policy->OnUse(RefIndex(1), 3);
  EXPECT_EQ(
      policy->ChooseVictim({{RefIndex(1), 11}, {RefIndex(2), 12}, {RefIndex(3), 13}}, kRanking, 3),
      RefIndex(2));
}

TEST(PriorityQueuePolicy, EvictsTheLowestWeight) {
  auto policy = Make("pq");
  EXPECT_EQ(policy->ChooseVictim(kCandidates, kRanking, 2), RefIndex(1));
}

TEST(MinPolicy, EvictsTheImageNeededFarthestAhead) {
  // Step 3: image 0 ideal; step 4: image 2; step 5: image 3; image 1 never.
  const IdealSchedule future = {{}, {}, {}, {RefIndex(0)}, {RefIndex(2)}, {RefIndex(3)}};
  PolicyInputs inputs;
  inputs.future = &future;
  auto policy = Make("min", inputs);
  EXPECT_EQ(policy->ChooseVictim(kCandidates, kRanking, 2), RefIndex(1));
  EXPECT_EQ(
      policy->ChooseVictim({{RefIndex(0), 10}, {RefIndex(2), 12}, {RefIndex(3), 13}}, kRanking, 2),
      RefIndex(3));
}

TEST(MakeReplacementPolicy, RefusesUnknownNamesAndMissingInputs) {
  EXPECT_THAT(MakeReplacementPolicy("arc", 4).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "known: fifo, lru, clock, pq"));
  EXPECT_THAT(MakeReplacementPolicy("min", 4).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs the future"));
  EXPECT_THAT(MakeReplacementPolicy("lookahead", 4).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs a ranker"));
}

// MIN is the offline optimum: on every movement no policy makes fewer requests.
TEST(MinPolicy, NoPolicyBeatsItOnAnyMovement) {
  for (Movement movement : AllMovements()) {
    SimulationCase c;
    c.movement = movement;
    c.steps = 400;
    c.step_ratio = 1.0;
    c.buffer_multiple = 4;
    c.policy = "min";
    auto min = RunSimulation(c);
    ASSERT_TRUE(min.ok()) << min.status();
    for (const std::string& name : ReplacementPolicyNames()) {
      if (name == "min") continue;
      c.policy = name;
      auto online = RunSimulation(c);
      ASSERT_TRUE(online.ok()) << online.status();
      EXPECT_LE(min->requests, online->requests) << MovementName(movement) << " " << name;
    }
  }
}

// Lookahead keeps an image that a short motion makes ideal, where PQ, which
// sees only the current weights, evicts it.
TEST(LookaheadPolicy, KeepsWhatAShortMotionBringsBack) {
  Viewpoint current;
  // Any probe (a step or a turn away) has images 5 and 7 ideal; the current
  // view prefers 6 to 5.
  PolicyInputs inputs;
  inputs.ranker = [&](const Viewpoint& view) {
    if (view.forward.isApprox(current.forward) && view.position.isApprox(current.position)) {
      return Ranking(std::vector<double>{9, 8, 0, 0, 0, 1, 2, 0});
    }
    return Ranking(std::vector<double>{0, 0, 0, 0, 0, 9, 1, 8});
  };
  auto policy = Make("lookahead", inputs);
  Viewpoint before = current;
  before.forward = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()) * current.forward;
  policy->OnViewpoint(before, inputs.ranker(before), 0);
  policy->OnViewpoint(current, inputs.ranker(current), 1);
  const Ranking now = inputs.ranker(current);
  const std::vector<EvictionCandidate> candidates = {{RefIndex(5), 0}, {RefIndex(6), 1}};
  EXPECT_EQ(Make("pq")->ChooseVictim(candidates, now, 1), RefIndex(5));
  EXPECT_EQ(policy->ChooseVictim(candidates, now, 1), RefIndex(6));
}

// Once the viewer jumps, the images of a place it dwelt at are remembered over
// images that were ideal only briefly, even more recently.
TEST(LookaheadPolicy, RemembersThePlaceLeftByAJump) {
  const std::vector<ReferencePose> references = SimulationReferences({});
  PolicyInputs inputs;
  inputs.ranker = [&](const Viewpoint& view) {
    return Ranking(view, references, InverseDistanceWeight);
  };
  auto policy = MakeReplacementPolicy("lookahead", static_cast<int>(references.size()), inputs);
  ASSERT_TRUE(policy.ok()) << policy.status();
  Viewpoint view;
  int64_t step = 0;
  auto visit = [&](double x) {
    view.position = Eigen::Vector3d(x, 0, -1);
    (*policy)->OnViewpoint(view, inputs.ranker(view), step++);
  };
  for (int i = 0; i < 5; ++i) visit(30 + 0.5 * i);        // walk: the typical step
  visit(5);                                               // a first jump
  for (int i = 0; i < 30; ++i) visit(5 + 0.5 * (i % 2));  // dwell at x = 5 (images 5, 6)
  visit(40);                                              // jump
  for (int i = 0; i < 10; ++i) visit(40 + 0.5 * i);       // walk on: 40 .. 44.5
  // Neither 5 nor 41 is a short motion away from x = 44.5; 41 was ideal for a
  // few steps just now, 5 for thirty before the jump: memory keeps 5.
  EXPECT_EQ(
      (*policy)->ChooseVictim({{RefIndex(5), 0}, {RefIndex(41), 1}}, inputs.ranker(view), step - 1),
      RefIndex(41));
}

}  // namespace
}  // namespace ibr
