#include "render/internal/zncc_cost.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "render/internal/sampling.h"

namespace ibr {
namespace {

// The warped neighbour's window mean and mean square, and its mean product
// with the reference's centred grey, over `window` x `window` windows (box
// filters), into buffers.mean, .square and .cross.
void WindowMoments(const WindowStats& ref, int window, NeighbourBuffers& buffers) {
  const cv::Size box(window, window);
  const cv::Mat& warped = buffers.warped;
  cv::boxFilter(warped, buffers.mean, CV_32F, box, {-1, -1}, true, cv::BORDER_REFLECT);
  cv::multiply(warped, warped, buffers.product);
  cv::boxFilter(buffers.product, buffers.square, CV_32F, box, {-1, -1}, true, cv::BORDER_REFLECT);
  cv::multiply(warped, ref.centred, buffers.product);
  cv::boxFilter(buffers.product, buffers.cross, CV_32F, box, {-1, -1}, true, cv::BORDER_REFLECT);
}

// (1 - ZNCC) / 2 of a window from its moments: the reference's mean and
// variance, the warped neighbour's mean, mean square and mean product with
// the reference.
inline float ZnccCost(float mean_r, float variance_r, float mean_w, float square_w, float cross_w) {
  const float var_w = square_w - mean_w * mean_w;
  const float covariance = cross_w - mean_r * mean_w;
  const float denominator = std::sqrt(std::max(variance_r, 0.0f) * std::max(var_w, 0.0f));
  // A flat window in the neighbour against a textured one: no match.
  const float zncc = denominator > 1e-3f ? covariance / denominator : -1.0f;
  return 0.5f * (1.0f - std::clamp(zncc, -1.0f, 1.0f));
}

}  // namespace

WindowStats StatsOf(const cv::Mat& grey, int window) {
  WindowStats s;
  grey.convertTo(s.centred, CV_32F, 1.0, -128.0);
  const cv::Size size(window, window);
  cv::Mat square;
  cv::boxFilter(s.centred, s.mean, CV_32F, size, {-1, -1}, true, cv::BORDER_REFLECT);
  cv::boxFilter(s.centred.mul(s.centred), square, CV_32F, size, {-1, -1}, true, cv::BORDER_REFLECT);
  s.variance = square - s.mean.mul(s.mean);
  return s;
}

std::vector<cv::Mat> CentredGreys(const std::vector<DepthView>& views,
                                  const std::vector<int>& indices) {
  std::vector<cv::Mat> centred;
  for (int n : indices) {
    cv::Mat g;
    views[n].grey.convertTo(g, CV_32F, 1.0, -128.0);
    centred.push_back(g);
  }
  return centred;
}

void NeighbourCost(const WindowStats& ref, const cv::Mat& grey, const Eigen::Matrix3d& h,
                   int window, NeighbourBuffers& buffers) {
  const cv::Size size = ref.centred.size();
  cv::Mat& warped = buffers.warped;
  cv::warpPerspective(grey, warped, ToOpenCvHomography(h), size,
                      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  WindowMoments(ref, window, buffers);
  const cv::Mat& mean = buffers.mean;
  const cv::Mat& square = buffers.square;
  const cv::Mat& cross = buffers.cross;
  cv::Mat* cost = &buffers.cost;
  cost->create(size, CV_32FC1);
  const int half_window = window / 2;
  const double margin = half_window + 1;
  const double max_x = grey.cols - margin, max_y = grey.rows - margin;
  // Where each pixel lands, stepped along the row: the homogeneous point is
  // linear in the column.
  const Eigen::Vector3d step_c = h.col(0);
  for (int r = 0; r < size.height; ++r) {
    const float* mr = ref.mean.ptr<float>(r);
    const float* vr = ref.variance.ptr<float>(r);
    const float* mw = mean.ptr<float>(r);
    const float* sw = square.ptr<float>(r);
    const float* cw = cross.ptr<float>(r);
    float* out = cost->ptr<float>(r);
    Eigen::Vector3d p = h * Eigen::Vector3d(0.5, r + 0.5, 1.0);
    for (int c = 0; c < size.width; ++c, p += step_c) {
      if (!(p.z() > 0)) {
        out[c] = kUnseen;
        continue;
      }
      const double x = p.x() / p.z(), y = p.y() / p.z();
      if (!(x >= margin && y >= margin && x <= max_x && y <= max_y)) {
        out[c] = kUnseen;
        continue;
      }
      out[c] = ZnccCost(mr[c], vr[c], mw[c], sw[c], cw[c]);
    }
  }
}

void PerPixelNeighbourCost(const WindowStats& ref, const cv::Mat& grey, const Camera& reference,
                           const Camera& neighbour, const cv::Mat& s, int window,
                           NeighbourBuffers& buffers, cv::Mat& map_x, cv::Mat& map_y) {
  // A pixel p at inverse depth s is seen at q ~ A p + s b in the neighbour
  // (the point (1/s) K_r^-1 p, scaled by s).
  const PlaneHomographies h(reference, neighbour);
  const Eigen::Matrix3d a = h.k_n * h.rotation * h.k_r_inv;
  const Eigen::Vector3d b = h.k_n * h.translation;
  const cv::Size size = s.size();
  map_x.create(size, CV_32FC1);
  map_y.create(size, CV_32FC1);
  cv::Mat seen(size, CV_8UC1);
  const int half_window = window / 2;
  const double margin = half_window + 1;
  const double max_x = grey.cols - margin, max_y = grey.rows - margin;
  for (int r = 0; r < size.height; ++r) {
    const float* sr = s.ptr<float>(r);
    float* mx = map_x.ptr<float>(r);
    float* my = map_y.ptr<float>(r);
    uint8_t* ok = seen.ptr<uint8_t>(r);
    Eigen::Vector3d p = a * Eigen::Vector3d(0.5, r + 0.5, 1.0);
    for (int c = 0; c < size.width; ++c, p += a.col(0)) {
      const Eigen::Vector3d q = p + static_cast<double>(sr[c]) * b;
      const double x = q.x() / q.z(), y = q.y() / q.z();
      ok[c] = q.z() > 0 && x >= margin && y >= margin && x <= max_x && y <= max_y;
      // OpenCV's remap puts pixel centres at integers.
      mx[c] = ok[c] ? static_cast<float>(x - 0.5) : -1.0f;
      my[c] = ok[c] ? static_cast<float>(y - 0.5) : -1.0f;
    }
  }
  cv::Mat& warped = buffers.warped;
  cv::remap(grey, warped, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  WindowMoments(ref, window, buffers);
  buffers.cost.create(size, CV_32FC1);
  for (int r = 0; r < size.height; ++r) {
    const float* mr = ref.mean.ptr<float>(r);
    const float* vr = ref.variance.ptr<float>(r);
    const float* mw = buffers.mean.ptr<float>(r);
    const float* sw = buffers.square.ptr<float>(r);
    const float* cw = buffers.cross.ptr<float>(r);
    const uint8_t* ok = seen.ptr<uint8_t>(r);
    float* out = buffers.cost.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) {
      const float cost = ZnccCost(mr[c], vr[c], mw[c], sw[c], cw[c]);
      out[c] = ok[c] ? cost : kUnseen;
    }
  }
}

}  // namespace ibr
