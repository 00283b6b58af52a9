#ifndef IBR_BENCH_PLOT_H_
#define IBR_BENCH_PLOT_H_

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace ibr {

// Small charts for benchmark reports, drawn with OpenCV and written as PNG:
// ticks at nice numbers (1, 2, 5 x 10^k on linear axes, decades on log axes),
// the legend beside the plot, never over the data, and each series with its
// own colour, marker and dash, so that series lying on one another stay
// distinguishable.

struct Series {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (x, y), in x order
  std::vector<std::string> labels;                // one per point, drawn beside it; empty: none
};

struct LineChart {
  std::string title;
  std::string x_label;
  std::string y_label;
  bool log_x = false;
  std::vector<Series> series;
};

// Grouped bars: one group per category, one bar per series in each group.
struct BarChart {
  std::string title;
  std::string y_label;
  std::vector<std::string> categories;
  std::vector<std::string> series;
  std::vector<std::vector<double>> values;  // [category][series]
};

// An axis: its range and where its labelled ticks are, in data units.
struct Axis {
  double lo = 0, hi = 1;
  std::vector<double> ticks;  // ascending, within [lo, hi]
  double step = 1;            // between linear ticks (for their decimals); 0 on log axes
};

// A linear axis covering [lo, hi]: at most `max_ticks` ticks a nice step
// apart (1, 2 or 5 x 10^k), the range widened to the ticks around the data.
Axis LinearAxis(double lo, double hi, int max_ticks = 8);
// A log axis covering [lo, hi] (both > 0): the range widened to whole decades,
// a tick at each; at 2 and 5 times each too where the range spans at most two.
Axis LogAxis(double lo, double hi);
// A tick's text: as many decimals as `step` needs (0.5 -> "0.5", 20 -> "20");
// step 0 (log axes): the shortest exact form ("0.001", "10", "1e+06").
std::string TickLabel(double value, double step);

// Several charts side by side in one image (panels), written atomically.
absl::Status WriteLineCharts(const std::filesystem::path& path,
                             const std::vector<LineChart>& panels);
absl::Status WriteBarChart(const std::filesystem::path& path, const BarChart& chart);

}  // namespace ibr

#endif  // IBR_BENCH_PLOT_H_
