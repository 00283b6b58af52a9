#include "bench/plot.h"

#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::TempDir;
using ::testing::ElementsAre;
using ::testing::ElementsAreArray;

// The ticks' labels, as drawn.
std::vector<std::string> Labels(const Axis& axis) {
  std::vector<std::string> labels;
  for (double tick : axis.ticks) labels.push_back(TickLabel(tick, axis.step));
  return labels;
}

TEST(LinearAxis, TicksAtNiceNumbersCoveringTheData) {
  // movements.png's range, which had ticks at multiples of 0.325 read as 0.3.
  const Axis ratio = LinearAxis(0, 1.3);
  EXPECT_THAT(Labels(ratio), ElementsAre("0.0", "0.2", "0.4", "0.6", "0.8", "1.0", "1.2", "1.4"));
  EXPECT_LE(ratio.lo, 0);
  EXPECT_GE(ratio.hi, 1.3);
  EXPECT_THAT(Labels(LinearAxis(118, 147)),
              ElementsAre("115", "120", "125", "130", "135", "140", "145", "150"));
  EXPECT_THAT(Labels(LinearAxis(0.02, 0.3)),
              ElementsAre("0.00", "0.05", "0.10", "0.15", "0.20", "0.25", "0.30"));
  EXPECT_THAT(Labels(LinearAxis(-3, 7)), ElementsAre("-4", "-2", "0", "2", "4", "6", "8"));
}

TEST(LinearAxis, EveryStepIsOneTwoOrFiveTimesAPowerOfTen) {
  for (double hi : {0.013, 0.7, 1.0, 3.3, 9.9, 42.0, 1234.0, 2e5}) {
    const Axis axis = LinearAxis(0, hi, 6);
    const double mantissa = axis.step / std::pow(10, std::floor(std::log10(axis.step)));
    EXPECT_THAT(mantissa,
                ::testing::AnyOf(::testing::DoubleNear(1, 1e-9), ::testing::DoubleNear(2, 1e-9),
                                 ::testing::DoubleNear(5, 1e-9)))
        << hi;
    EXPECT_LE(axis.ticks.size(), 8u) << hi;
    EXPECT_GE(axis.hi, hi);
  }
}

TEST(LinearAxis, OneValueGetsARangeAroundIt) {
  const Axis axis = LinearAxis(5, 5);
  EXPECT_LT(axis.lo, 5);
  EXPECT_GT(axis.hi, 5);
  const Axis zero = LinearAxis(0, 0);
  EXPECT_LT(zero.lo, 0);
  EXPECT_GT(zero.hi, 0);
}

TEST(LogAxis, TicksAtDecades) {
  // pareto.png's run times, which had ticks at 0.005, 0.06, 0.7, 9 and 108.
  const Axis ms = LogAxis(0.004, 150);
  EXPECT_THAT(Labels(ms), ElementsAre("0.001", "0.01", "0.1", "1", "10", "100", "1000"));
  EXPECT_DOUBLE_EQ(ms.lo, 0.001);
  EXPECT_DOUBLE_EQ(ms.hi, 1000);
  // A narrow range gets 2 and 5 between its decades.
  EXPECT_THAT(Labels(LogAxis(3, 40)), ElementsAreArray({"1", "2", "5", "10", "20", "50", "100"}));
  EXPECT_THAT(Labels(LogAxis(1e5, 1e7)),
              ElementsAre("1e+05", "2e+05", "5e+05", "1e+06", "2e+06", "5e+06", "1e+07"));
}

TEST(WriteLineCharts, DrawsPanelsSideBySide) {
  TempDir dir;
  LineChart chart{"title", "x", "y", false, {}};
  // Two series on one line: both drawn (markers and dashes tell them apart).
  chart.series.push_back({"a", {{0, 1}, {1, 2}, {2, 3}}, {"p", "q", "r"}});
  chart.series.push_back({"b", {{0, 1}, {1, 2}, {2, 3}}, {}});
  LineChart log = chart;
  log.log_x = true;
  log.series[0].points[0].first = 0.5;
  log.series[1].points[0].first = -1;  // not on a log axis: left out
  ASSERT_TRUE(WriteLineCharts(dir / "chart.png", {chart, log}).ok());
  const cv::Mat png = cv::imread((dir / "chart.png").string());
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 2 * png.rows * 760 / 420);
  ASSERT_TRUE(WriteBarChart(dir / "bars.png",
                            BarChart{"t", "y", {"u", "v"}, {"a", "b"}, {{1, 2}, {0.5, 1.3}}})
                  .ok());
  EXPECT_FALSE(cv::imread((dir / "bars.png").string()).empty());
}

}  // namespace
}  // namespace ibr
