#ifndef IBR_TOOLS_PLOT_H_
#define IBR_TOOLS_PLOT_H_

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"

namespace ibr {

// Small charts for benchmark reports, drawn with OpenCV and written as PNG.

struct Series {
  std::string name;
  std::vector<std::pair<double, double>> points;  // (x, y), in x order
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

// Several charts side by side in one image (panels), written atomically.
absl::Status WriteLineCharts(const std::filesystem::path& path,
                             const std::vector<LineChart>& panels);
absl::Status WriteBarChart(const std::filesystem::path& path, const BarChart& chart);

}  // namespace ibr

#endif  // IBR_TOOLS_PLOT_H_
