#include "tools/plot.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "common/fs.h"

namespace ibr {
namespace {

constexpr int kWidth = 640, kHeight = 420;
constexpr int kLeft = 70, kRight = 20, kTop = 50, kBottom = 60;

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kPaper(255, 255, 255);

cv::Scalar Colour(size_t i) {
  static const cv::Scalar kPalette[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},
                                        {40, 39, 214},  {189, 103, 148}, {75, 86, 140},
                                        {194, 119, 227}, {127, 127, 127}};
  return kPalette[i % std::size(kPalette)];
}

void Text(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.45,
          bool centre = false) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  if (centre) at.x -= size.width / 2;
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

// A tick label with as many decimals as ticks `step` apart need.
std::string Tick(double v, double step) {
  if (std::abs(v) >= 1e5 || (v != 0 && std::abs(v) < 1e-4)) return absl::StrFormat("%.1e", v);
  const int decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(step))), 0, 4);
  return absl::StrFormat("%.*f", decimals, v);
}

// Axis range padded a little, and 5 ticks.
std::pair<double, double> Range(double lo, double hi) {
  if (!(hi > lo)) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double pad = 0.05 * (hi - lo);
  return {lo - pad, hi + pad};
}

struct Frame {
  double x0, x1, y0, y1;
  bool log_x;
  cv::Point Map(double x, double y) const {
    const double fx = log_x ? (std::log10(x) - x0) / (x1 - x0) : (x - x0) / (x1 - x0);
    const double fy = (y - y0) / (y1 - y0);
    return {kLeft + static_cast<int>(fx * (kWidth - kLeft - kRight)),
            kHeight - kBottom - static_cast<int>(fy * (kHeight - kTop - kBottom))};
  }
};

void Axes(cv::Mat& img, const Frame& f, const std::string& title, const std::string& x_label,
          const std::string& y_label, bool x_ticks) {
  for (int i = 0; i <= 4; ++i) {
    const double y = f.y0 + (f.y1 - f.y0) * i / 4;
    const cv::Point p = f.Map(f.log_x ? std::pow(10, f.x0) : f.x0, y);
    cv::line(img, {kLeft, p.y}, {kWidth - kRight, p.y}, kGrid);
    Text(img, Tick(y, (f.y1 - f.y0) / 4), {5, p.y + 4}, 0.4);
    if (!x_ticks) continue;
    const double xv = f.x0 + (f.x1 - f.x0) * i / 4;
    const double x = f.log_x ? std::pow(10, xv) : xv;
    const cv::Point q = f.Map(x, f.y0);
    cv::line(img, {q.x, kTop}, {q.x, kHeight - kBottom}, kGrid);
    Text(img, f.log_x ? Tick(x, x / 2) : Tick(x, (f.x1 - f.x0) / 4), {q.x, kHeight - kBottom + 18},
         0.4, true);
  }
  cv::rectangle(img, {kLeft, kTop}, {kWidth - kRight, kHeight - kBottom}, kInk);
  Text(img, title, {kWidth / 2, 20}, 0.55, true);
  Text(img, x_label, {kWidth / 2, kHeight - 12}, 0.45, true);
  Text(img, y_label, {5, kTop - 8}, 0.45);
}

cv::Mat DrawLineChart(const LineChart& chart) {
  cv::Mat img(kHeight, kWidth, CV_8UC3, kPaper);
  double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
  for (const Series& s : chart.series) {
    for (const auto& [x, y] : s.points) {
      const double xv = chart.log_x ? std::log10(std::max(x, 1e-300)) : x;
      x_lo = std::min(x_lo, xv), x_hi = std::max(x_hi, xv);
      y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
    }
  }
  if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1, y_lo = 0, y_hi = 1;
  const auto [fx0, fx1] = Range(x_lo, x_hi);
  const auto [fy0, fy1] = Range(y_lo, y_hi);
  const Frame frame{fx0, fx1, fy0, fy1, chart.log_x};
  Axes(img, frame, chart.title, chart.x_label, chart.y_label, true);
  for (size_t i = 0; i < chart.series.size(); ++i) {
    const Series& s = chart.series[i];
    for (size_t j = 0; j < s.points.size(); ++j) {
      const cv::Point p = frame.Map(s.points[j].first, s.points[j].second);
      cv::circle(img, p, 3, Colour(i), cv::FILLED, cv::LINE_AA);
      if (j > 0) {
        cv::line(img, frame.Map(s.points[j - 1].first, s.points[j - 1].second), p, Colour(i), 2,
                 cv::LINE_AA);
      }
    }
    const cv::Point key(kLeft + 10 + static_cast<int>(i % 4) * 140,
                        kTop + 16 + static_cast<int>(i / 4) * 16);
    cv::line(img, key, key + cv::Point(18, 0), Colour(i), 2);
    Text(img, s.name, key + cv::Point(22, 4), 0.4);
  }
  return img;
}

absl::Status WritePng(const std::filesystem::path& path, const cv::Mat& img) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) {
    return absl::InternalError(path.string() + ": cannot encode the chart");
  }
  return WriteFileAtomic(path, std::string(png.begin(), png.end()));
}

}  // namespace

absl::Status WriteLineCharts(const std::filesystem::path& path,
                             const std::vector<LineChart>& panels) {
  std::vector<cv::Mat> images;
  for (const LineChart& chart : panels) images.push_back(DrawLineChart(chart));
  cv::Mat row;
  cv::hconcat(images, row);
  return WritePng(path, row);
}

absl::Status WriteBarChart(const std::filesystem::path& path, const BarChart& chart) {
  cv::Mat img(kHeight, kWidth, CV_8UC3, kPaper);
  double hi = 0;
  for (const auto& row : chart.values) {
    for (double v : row) hi = std::max(hi, v);
  }
  const Frame frame{0, 1, 0, hi > 0 ? hi * 1.1 : 1, false};
  Axes(img, frame, chart.title, "", chart.y_label, false);
  const int groups = static_cast<int>(chart.categories.size());
  const int bars = static_cast<int>(chart.series.size());
  const double group_width = (kWidth - kLeft - kRight) / std::max(groups, 1);
  const double bar_width = group_width * 0.8 / std::max(bars, 1);
  for (int g = 0; g < groups; ++g) {
    const double x0 = kLeft + g * group_width + group_width * 0.1;
    for (int b = 0; b < bars; ++b) {
      const cv::Point top = frame.Map(0, chart.values[g][b]);
      cv::rectangle(img, {static_cast<int>(x0 + b * bar_width), top.y},
                    {static_cast<int>(x0 + (b + 1) * bar_width) - 1, kHeight - kBottom},
                    Colour(b), cv::FILLED);
    }
    Text(img, chart.categories[g],
         {static_cast<int>(x0 + group_width * 0.4), kHeight - kBottom + 18}, 0.4, true);
  }
  for (int b = 0; b < bars; ++b) {
    const cv::Point key(kLeft + 10 + (b % 4) * 140, kTop + 16 + (b / 4) * 16);
    cv::rectangle(img, key - cv::Point(0, 5), key + cv::Point(14, 5), Colour(b), cv::FILLED);
    Text(img, chart.series[b], key + cv::Point(20, 4), 0.4);
  }
  return WritePng(path, img);
}

}  // namespace ibr
