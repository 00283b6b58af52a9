#include "buffer/cache_simulation.h"

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

// The thesis's Table 3.1, FIFO at step ratio 0.5 (buffer 2x/4x/8x): 145, 137,
// 121 requests over a 300-step walk. Our simulator reproduces it exactly.
TEST(RunSimulation, ReproducesTheThesisWalk) {
  const int expected[] = {145, 137, 121};
  const int multiples[] = {2, 4, 8};
  // Our mean ranks of the same walks (bench cache's tables.md; the thesis's
  // Table 3.3 counts ranks differently). The ideal pair averages 1.25: 1.0 at
  // the steps midway between two cameras (both rank 1), 1.5 at the steps on a
  // camera (itself, and a neighbour tied at rank 2). Measured before each
  // step's request, a step onto a camera whose neighbour is not here yet
  // counts 2.0, which is also the worst any step may be at this ratio.
  const double rank_means[] = {1.5702, 1.5569, 1.5301};
  for (int i = 0; i < 3; ++i) {
    SimulationCase c;
    c.policy = "fifo";
    c.buffer_multiple = multiples[i];
    auto result = RunSimulation(c);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->requests, expected[i]) << multiples[i] << "x";
    EXPECT_EQ(result->measured_steps, 299);
    EXPECT_NEAR(result->rank_mean, rank_means[i], 1e-4) << multiples[i] << "x";
    EXPECT_EQ(result->rank_max, 2.0) << multiples[i] << "x";
  }
}

TEST(RunSimulation, IsDeterministicForASeed) {
  int differ_with_other_seed = 0;
  for (Movement movement : AllMovements()) {
    SimulationCase c;
    c.movement = movement;
    c.steps = 300;
    c.failure_rate = 0.1;
    c.policy = "lookahead";
    auto a = RunSimulation(c);
    auto b = RunSimulation(c);
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    EXPECT_EQ(a->requests, b->requests) << MovementName(movement);
    EXPECT_EQ(a->rank_mean, b->rank_mean) << MovementName(movement);
    c.seed = 2;
    auto other_seed = RunSimulation(c);
    ASSERT_TRUE(other_seed.ok()) << other_seed.status();
    differ_with_other_seed += other_seed->requests != a->requests;
  }
  EXPECT_GE(differ_with_other_seed, 3);  // the seed drives paths and failures
}

TEST(RunSimulation, FailuresAreRequestedAgainAndCounted) {
  SimulationCase c;
  c.steps = 1000;
  c.movement = Movement::kTranslate2d;
  c.failure_rate = 0.3;
  auto result = RunSimulation(c);
  ASSERT_TRUE(result.ok());
  const BufferStats& s = result->stats;
  EXPECT_EQ(s.requests, s.arrivals + s.passive_cancels + s.active_cancels);
  EXPECT_NEAR(static_cast<double>(s.passive_cancels) / s.requests, 0.3, 0.06);
}

TEST(SimulationPath, StaysBehindTheLine) {
  for (Movement movement : AllMovements()) {
    SimulationCase c;
    c.movement = movement;
    c.steps = 2000;
    for (const Viewpoint& view : SimulationPath(c, {})) {
      EXPECT_LT(view.position.z(), 0) << MovementName(movement);
      EXPECT_GE(view.position.x(), 0);
      EXPECT_LE(view.position.x(), 50);
    }
  }
}

TEST(RunSimulation, RefusesAFailureRateOfOneAndAnUnknownPolicy) {
  SimulationCase c;
  c.failure_rate = 1.0;
  EXPECT_THAT(RunSimulation(c).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "failure_rate"));
  c.failure_rate = 0;
  c.policy = "nope";
  EXPECT_THAT(RunSimulation(c).status(), StatusIs(absl::StatusCode::kInvalidArgument, "nope"));
}

}  // namespace
}  // namespace ibr
