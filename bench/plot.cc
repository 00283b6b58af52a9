#include "bench/plot.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "common/fs.h"

namespace ibr {
namespace {

// The plot area is [kLeft, kWidth - kLegend - kRight] x [kTop, kHeight - kBottom];
// the legend has the column to its right, outside the data.
constexpr int kWidth = 760, kHeight = 420;
constexpr int kLeft = 70, kRight = 12, kTop = 40, kBottom = 60, kLegend = 130;
constexpr int kPlotRight = kWidth - kLegend - kRight;

const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225), kPaper(255, 255, 255);

cv::Scalar Colour(size_t i) {
  static const cv::Scalar kPalette[] = {{180, 119, 31},  {14, 127, 255},  {44, 160, 44},
                                        {40, 39, 214},   {189, 103, 148}, {75, 86, 140},
                                        {194, 119, 227}, {127, 127, 127}};
  return kPalette[i % std::size(kPalette)];
}

void Text(cv::Mat& img, const std::string& text, cv::Point at, double scale = 0.45,
          int align = -1) {  // align: -1 left, 0 centre, 1 right of `at`
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline);
  if (align == 0) at.x -= size.width / 2;
  if (align == 1) at.x -= size.width;
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, kInk, 1, cv::LINE_AA);
}

// The smallest nice step (1, 2 or 5 x 10^k) of at least `raw`.
double NiceStep(double raw) {
  const double decade = std::pow(10, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * decade >= raw * (1 - 1e-9)) return m * decade;
  }
  return 10 * decade;
}

struct Frame {
  Axis x, y;
  bool log_x;
  double Fraction(const Axis& axis, double v, bool log) const {
    return log ? (std::log10(v) - std::log10(axis.lo)) / (std::log10(axis.hi) - std::log10(axis.lo))
               : (v - axis.lo) / (axis.hi - axis.lo);
  }
  cv::Point Map(double xv, double yv) const {
    return {kLeft + static_cast<int>(std::lround(Fraction(x, xv, log_x) * (kPlotRight - kLeft))),
            kHeight - kBottom -
                static_cast<int>(std::lround(Fraction(y, yv, false) * (kHeight - kTop - kBottom)))};
  }
};

void Axes(cv::Mat& img, const Frame& f, const std::string& title, const std::string& x_label,
          const std::string& y_label, bool x_ticks) {
  for (double y : f.y.ticks) {
    const int row = f.Map(f.x.lo, y).y;
    cv::line(img, {kLeft, row}, {kPlotRight, row}, kGrid);
    Text(img, TickLabel(y, f.y.step), {kLeft - 6, row + 4}, 0.4, 1);
  }
  if (x_ticks) {
    for (double x : f.x.ticks) {
      const int col = f.Map(x, f.y.lo).x;
      cv::line(img, {col, kTop}, {col, kHeight - kBottom}, kGrid);
      Text(img, TickLabel(x, f.log_x ? 0 : f.x.step), {col, kHeight - kBottom + 18}, 0.4, 0);
    }
  }
  cv::rectangle(img, {kLeft, kTop}, {kPlotRight, kHeight - kBottom}, kInk);
  Text(img, title, {(kLeft + kPlotRight) / 2, 22}, 0.55, 0);
  Text(img, x_label, {(kLeft + kPlotRight) / 2, kHeight - 14}, 0.45, 0);
  Text(img, y_label, {8, kTop - 8}, 0.45);
}

// Marker `shape` (one per series) centred at `p`.
void Marker(cv::Mat& img, cv::Point p, size_t shape, int r, const cv::Scalar& colour) {
  switch (shape % 6) {
    case 0:
      cv::circle(img, p, r, colour, cv::FILLED, cv::LINE_AA);
      break;
    case 1:
      cv::rectangle(img, p - cv::Point(r, r), p + cv::Point(r, r), colour, cv::FILLED);
      break;
    case 2: {
      const std::vector<cv::Point> triangle = {p + cv::Point(0, -r - 1), p + cv::Point(r + 1, r),
                                               p + cv::Point(-r - 1, r)};
      cv::fillConvexPoly(img, triangle, colour, cv::LINE_AA);
      break;
    }
    case 3: {
      const std::vector<cv::Point> diamond = {p + cv::Point(0, -r - 1), p + cv::Point(r + 1, 0),
                                              p + cv::Point(0, r + 1), p + cv::Point(-r - 1, 0)};
      cv::fillConvexPoly(img, diamond, colour, cv::LINE_AA);
      break;
    }
    case 4:
      cv::line(img, p - cv::Point(r, r), p + cv::Point(r, r), colour, 2, cv::LINE_AA);
      cv::line(img, p + cv::Point(-r, r), p + cv::Point(r, -r), colour, 2, cv::LINE_AA);
      break;
    default:
      cv::circle(img, p, r, colour, 2, cv::LINE_AA);
      break;
  }
}

// A line from `a` to `b` in dash `pattern` (one per series: solid, dashed,
// dotted, dash-dot), `phase` pixels into the pattern; returns the phase at `b`.
double DashedLine(cv::Mat& img, cv::Point a, cv::Point b, size_t pattern, double phase,
                  const cv::Scalar& colour, int thickness) {
  static const std::vector<std::vector<double>> kPatterns = {
      {}, {10, 5}, {2, 4}, {10, 4, 2, 4}};  // on, off, on, off ... pixels
  const std::vector<double>& dashes = kPatterns[pattern % kPatterns.size()];
  const cv::Point2d d = cv::Point2d(b - a);
  const double length = std::hypot(d.x, d.y);
  if (dashes.empty() || length == 0) {
    cv::line(img, a, b, colour, thickness, cv::LINE_AA);
    return phase + length;
  }
  double period = 0;
  for (double dash : dashes) period += dash;
  double t = 0;
  while (t < length) {
    // Where in the pattern `phase + t` falls, and how long that piece lasts.
    double into = std::fmod(phase + t, period);
    size_t k = 0;
    while (into >= dashes[k]) into -= dashes[k++];
    const double piece = std::min(dashes[k] - into, length - t);
    if (k % 2 == 0) {
      const cv::Point2d from = cv::Point2d(a) + d * (t / length);
      const cv::Point2d to = cv::Point2d(a) + d * ((t + piece) / length);
      cv::line(img, cv::Point(from), cv::Point(to), colour, thickness, cv::LINE_AA);
    }
    t += piece;
  }
  return phase + length;
}

// The legend, one row per entry, in the column right of the plot.
void LegendRow(cv::Mat& img, int row, const std::string& name) {
  Text(img, name.size() > 16 ? name.substr(0, 15) + "." : name,
       {kPlotRight + 44, kTop + 12 + 20 * row + 4}, 0.4);
}

// Where series `i`'s marker at `p` goes beside the markers of other series
// at the same place (within 4 px): side by side, 8 px apart, centred on `p`.
int Dodge(const LineChart& chart, const Frame& frame, size_t i, cv::Point p) {
  int before = 0, group = 0;
  for (size_t k = 0; k < chart.series.size(); ++k) {
    for (const auto& [x, y] : chart.series[k].points) {
      if (chart.log_x && !(x > 0)) continue;
      const cv::Point q = frame.Map(x, y);
      if (std::abs(q.x - p.x) <= 4 && std::abs(q.y - p.y) <= 4) {
        ++group;
        before += k < i;
        break;
      }
    }
  }
  return static_cast<int>(std::lround((before - (group - 1) / 2.0) * 8));
}

// A point's label beside it, inside the plot, where no label is yet: above
// right, else further up or down, else left of it; left out where all are taken.
void PointLabel(cv::Mat& img, const std::string& label, cv::Point p, int radius,
                std::vector<cv::Rect>* taken) {
  constexpr double kScale = 0.32;
  int baseline = 0;
  const cv::Size size = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, kScale, 1, &baseline);
  const cv::Rect plot(kLeft + 1, kTop + 1, kPlotRight - kLeft - 2, kHeight - kBottom - kTop - 2);
  for (int side : {1, -1}) {
    const int x = side > 0 ? p.x + radius + 3 : p.x - radius - 3 - size.width;
    for (int dy : {0, -12, 12, -24, 24, 36}) {
      const cv::Rect box(x, p.y - radius - 2 + dy - size.height, size.width, size.height + 2);
      if ((box & plot) != box) continue;
      if (std::any_of(taken->begin(), taken->end(), [&](const cv::Rect& r) {
            const cv::Rect apart(r.x - 4, r.y - 1, r.width + 8, r.height + 2);
            return (apart & box).area() > 0;
          })) {
        continue;
      }
      taken->push_back(box);
      cv::putText(img, label, {box.x, box.y + size.height}, cv::FONT_HERSHEY_SIMPLEX, kScale, kInk,
                  1, cv::LINE_AA);
      return;
    }
  }
}

cv::Mat DrawLineChart(const LineChart& chart) {
  cv::Mat img(kHeight, kWidth, CV_8UC3, kPaper);
  double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
  for (const Series& s : chart.series) {
    for (const auto& [x, y] : s.points) {
      if (chart.log_x && !(x > 0)) continue;
      x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x);
      y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
    }
  }
  if (!std::isfinite(x_lo)) x_lo = 1, x_hi = 10, y_lo = 0, y_hi = 1;
  // A margin, so that no point sits on the frame.
  const double y_pad = 0.04 * (y_hi - y_lo);
  const Frame frame{chart.log_x ? LogAxis(x_lo / 1.2, x_hi * 1.2) : LinearAxis(x_lo, x_hi),
                    LinearAxis(y_lo - y_pad, y_hi + y_pad), chart.log_x};
  Axes(img, frame, chart.title, chart.x_label, chart.y_label, true);
  // The first series is drawn thickest and the later ones thinner on top, so
  // that lines lying on one another all show.
  const size_t n = chart.series.size();
  std::vector<cv::Rect> taken;  // the point labels drawn so far
  for (size_t i = 0; i < n; ++i) {
    const Series& s = chart.series[i];
    const int thickness = std::max(1, static_cast<int>(n - i) + 1 - static_cast<int>(n) / 2);
    const int radius = std::max(2, 6 - static_cast<int>(i) / 2);
    double phase = 0;
    for (size_t j = 0; j < s.points.size(); ++j) {
      if (chart.log_x && !(s.points[j].first > 0)) continue;
      const cv::Point p = frame.Map(s.points[j].first, s.points[j].second);
      if (j > 0) {
        phase = DashedLine(img, frame.Map(s.points[j - 1].first, s.points[j - 1].second), p, i,
                           phase, Colour(i), thickness);
      }
    }
    for (size_t j = 0; j < s.points.size(); ++j) {
      if (chart.log_x && !(s.points[j].first > 0)) continue;
      const cv::Point p = frame.Map(s.points[j].first, s.points[j].second);
      Marker(img, p + cv::Point(Dodge(chart, frame, i, p), 0), i, radius, Colour(i));
      if (j < s.labels.size() && !s.labels[j].empty()) {
        PointLabel(img, s.labels[j], p, radius, &taken);
      }
    }
    const cv::Point key(kPlotRight + 10, kTop + 12 + 20 * static_cast<int>(i));
    DashedLine(img, key, key + cv::Point(28, 0), i, 0, Colour(i), thickness);
    Marker(img, key + cv::Point(14, 0), i, radius, Colour(i));
    LegendRow(img, static_cast<int>(i), s.name);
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

Axis LinearAxis(double lo, double hi, int max_ticks) {
  if (!(hi > lo)) {  // one value: a range around it
    const double half = lo == 0 ? 0.5 : 0.1 * std::abs(lo);
    lo -= half;
    hi += half;
  }
  Axis axis;
  axis.step = NiceStep((hi - lo) / std::max(1, max_ticks - 1));
  // Widening to the ticks around the data can need one tick more than asked.
  while (std::ceil(hi / axis.step - 1e-9) - std::floor(lo / axis.step + 1e-9) + 1 > max_ticks) {
    axis.step = NiceStep(axis.step * 1.01);
  }
  const double first = std::floor(lo / axis.step + 1e-9);
  const double last = std::ceil(hi / axis.step - 1e-9);
  axis.lo = first * axis.step;
  axis.hi = last * axis.step;
  for (double k = first; k <= last; ++k) {
    const double tick = k * axis.step;
    axis.ticks.push_back(std::abs(tick) < 1e-12 * axis.step ? 0 : tick);
  }
  return axis;
}

Axis LogAxis(double lo, double hi) {
  Axis axis;
  axis.step = 0;
  const int first = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
  int last = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
  if (last == first) ++last;
  axis.lo = std::pow(10, first);
  axis.hi = std::pow(10, last);
  const bool minor = last - first <= 2;
  for (int e = first; e <= last; ++e) {
    const double decade = std::pow(10, e);
    axis.ticks.push_back(decade);
    if (minor && e < last) {
      axis.ticks.push_back(2 * decade);
      axis.ticks.push_back(5 * decade);
    }
  }
  return axis;
}

std::string TickLabel(double value, double step) {
  if (step == 0) {
    if (value >= 1e5 || value < 1e-3) return absl::StrFormat("%.0e", value);
    return absl::StrFormat("%g", value);
  }
  if (std::abs(value) >= 1e6) return absl::StrFormat("%.0e", value);
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return absl::StrFormat("%.*f", decimals, value);
}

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
  const Frame frame{LinearAxis(0, 1), LinearAxis(0, hi > 0 ? hi : 1), false};
  Axes(img, frame, chart.title, "", chart.y_label, false);
  const int groups = static_cast<int>(chart.categories.size());
  const int bars = static_cast<int>(chart.series.size());
  const double group_width = static_cast<double>(kPlotRight - kLeft) / std::max(groups, 1);
  const double bar_width = group_width * 0.8 / std::max(bars, 1);
  for (int g = 0; g < groups; ++g) {
    const double x0 = kLeft + g * group_width + group_width * 0.1;
    for (int b = 0; b < bars; ++b) {
      const cv::Point top = frame.Map(0, chart.values[g][b]);
      cv::rectangle(img, {static_cast<int>(x0 + b * bar_width), top.y},
                    {static_cast<int>(x0 + (b + 1) * bar_width) - 1, kHeight - kBottom}, Colour(b),
                    cv::FILLED);
    }
    Text(img, chart.categories[g],
         {static_cast<int>(x0 + group_width * 0.4), kHeight - kBottom + 18}, 0.4, 0);
  }
  for (int b = 0; b < bars; ++b) {
    const cv::Point key(kPlotRight + 10, kTop + 12 + 20 * b);
    cv::rectangle(img, key - cv::Point(0, 6), key + cv::Point(28, 6), Colour(b), cv::FILLED);
    LegendRow(img, b, chart.series[b]);
  }
  return WritePng(path, img);
}

}  // namespace ibr
