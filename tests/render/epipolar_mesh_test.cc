#include "render/internal/epipolar_mesh.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <optional>
#include <random>
#include <vector>

namespace ibr {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// A cost volume over a rows x cols grid of vertices, n hypotheses each, in
// AggregateSemiGlobal's layout.
struct Volume {
  int rows, cols, n;
  std::vector<float> cost;

  Volume(int rows, int cols, int n)
      : rows(rows), cols(cols), n(n), cost(static_cast<size_t>(rows) * cols * n) {}
  float* At(int r, int c) { return &cost[(static_cast<size_t>(r) * cols + c) * n]; }
  // A vertex whose hypothesis `best` costs 0, the others `slope` per hypothesis
  // away from it, up to 1.
  void Bowl(int r, int c, int best, float slope) {
    for (int i = 0; i < n; ++i) At(r, c)[i] = std::min(1.0f, slope * std::abs(i - best));
  }
};

// The best hypothesis of vertex (r, c) of a volume in that layout.
double Best(const std::vector<float>& cost, const Volume& v, int r, int c) {
  const std::optional<double> best =
      BestHypothesis(&cost[(static_cast<size_t>(r) * v.cols + c) * v.n], v.n);
  EXPECT_TRUE(best.has_value());
  return best.value_or(-1);
}

// A 5 x 5 grid of 16 hypotheses, each vertex's costs a shallow bowl around
// hypothesis 5 but the centre's: a steep one around `centre`, and 0.3 at 5.
Volume CentreApart(int centre) {
  Volume v(5, 5, 16);
  for (int r = 0; r < v.rows; ++r) {
    for (int c = 0; c < v.cols; ++c) v.Bowl(r, c, 5, 0.25f);
  }
  v.Bowl(2, 2, centre, 1.0f);
  v.At(2, 2)[5] = 0.3f;
  return v;
}

// A noisy vertex whose lowest cost is far from its neighbours' depth, where it
// costs a little more: winner-take-all keeps the outlier, the aggregation
// takes the neighbours' depth (the jump's penalty outweighs the difference)
// and leaves the neighbours where they were.
TEST(AggregateSemiGlobal, AnOutlierTakesItsNeighboursDepth) {
  Volume v = CentreApart(12);
  EXPECT_EQ(Best(v.cost, v, 2, 2), 12.0);
  const std::vector<float> total = AggregateSemiGlobal(v.cost, v.rows, v.cols, v.n, 0.5f, 1.0f);
  for (int r = 0; r < v.rows; ++r) {
    for (int c = 0; c < v.cols; ++c) EXPECT_NEAR(Best(total, v, r, c), 5.0, 0.5) << r << "," << c;
  }
}

// Without penalties every path adds the vertex's own costs: each vertex keeps
// the winner-take-all answer, parabola included.
TEST(AggregateSemiGlobal, ZeroPenaltiesKeepEveryVertexsOwnWinner) {
  Volume v(6, 7, 16);
  std::mt19937 random(7);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (float& cost : v.cost) cost = uniform(random);
  const std::vector<float> total = AggregateSemiGlobal(v.cost, v.rows, v.cols, v.n, 0, 0);
  for (int r = 0; r < v.rows; ++r) {
    for (int c = 0; c < v.cols; ++c) {
      EXPECT_NEAR(Best(total, v, r, c), Best(v.cost, v, r, c), 1e-4) << r << "," << c;
    }
  }
}

// A region whose costs leave it by more than the jumps around it cost (each
// vertex pays 1 to leave its depth) keeps its depth, sharp; where the jumps
// cost more, it is smoothed away like an outlier.
TEST(AggregateSemiGlobal, KeepsARegionTheCostsSupportMoreThanItsJumps) {
  Volume v(6, 6, 16);
  auto inside = [](int r, int c) { return r >= 2 && r < 4 && c >= 2 && c < 4; };
  for (int r = 0; r < v.rows; ++r) {
    for (int c = 0; c < v.cols; ++c) v.Bowl(r, c, inside(r, c) ? 12 : 3, 1.0f);
  }
  const std::vector<float> kept = AggregateSemiGlobal(v.cost, v.rows, v.cols, v.n, 0.5f, 0.5f);
  const std::vector<float> smoothed = AggregateSemiGlobal(v.cost, v.rows, v.cols, v.n, 4.0f, 4.0f);
  for (int r = 0; r < v.rows; ++r) {
    for (int c = 0; c < v.cols; ++c) {
      EXPECT_EQ(Best(kept, v, r, c), inside(r, c) ? 12.0 : 3.0) << r << "," << c;
      EXPECT_NEAR(Best(smoothed, v, r, c), 3.0, 0.5) << r << "," << c;
    }
  }
}

// A vertex whose lowest cost is one hypothesis from its neighbours' (a slope,
// not an outlier) pays p1 for that step, not the jump's p2, and keeps it,
// though the difference is the outlier's above.
TEST(AggregateSemiGlobal, KeepsASmallStepThatPaysP1PerHypothesis) {
  Volume v = CentreApart(6);
  const std::vector<float> total = AggregateSemiGlobal(v.cost, v.rows, v.cols, v.n, 0.05f, 1.0f);
  for (int r = 0; r < v.rows; ++r) {
    for (int c = 0; c < v.cols; ++c) {
      EXPECT_NEAR(Best(total, v, r, c), r == 2 && c == 2 ? 6.0 : 5.0, 0.5) << r << "," << c;
    }
  }
}

// Costs sampled from a parabola: its vertex, between two hypotheses.
TEST(BestHypothesis, TheParabolaLandsBetweenHypotheses) {
  std::vector<float> cost;
  for (int i = 0; i < 10; ++i) cost.push_back(static_cast<float>((i - 4.3) * (i - 4.3)));
  EXPECT_NEAR(BestHypothesis(cost.data(), 10).value(), 4.3, 1e-5);
  // Lopsided neighbours pull it towards the cheaper one, by less than half a step.
  const float lopsided[] = {1, 0.5f, 0, 0.2f, 1};
  const double best = BestHypothesis(lopsided, 5).value();
  EXPECT_GT(best, 2.0);
  EXPECT_LT(best, 2.5);
  // Two equal lowest costs: the first, moved halfway to the second.
  const float tie[] = {1, 0, 0, 1};
  EXPECT_DOUBLE_EQ(BestHypothesis(tie, 4).value(), 1.5);
}

// At either end, or next to a hypothesis no pair sees, there is no parabola.
TEST(BestHypothesis, NoParabolaAtTheEndsOrNextToInfinity) {
  const float first[] = {0, 0.5f, 1}, last[] = {1, 0.5f, 0}, beside[] = {kInf, 0, 0.5f, 1};
  EXPECT_EQ(BestHypothesis(first, 3).value(), 0.0);
  EXPECT_EQ(BestHypothesis(last, 3).value(), 2.0);
  EXPECT_EQ(BestHypothesis(beside, 4).value(), 1.0);
}

TEST(BestHypothesis, NoneWhereEveryCostIsInfinite) {
  const float none[] = {kInf, kInf, kInf};
  EXPECT_FALSE(BestHypothesis(none, 3).has_value());
}

}  // namespace
}  // namespace ibr
