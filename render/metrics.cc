#include "render/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <glog/logging.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace ibr {

double Psnr(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask) {
  CHECK_EQ(image.type(), CV_8UC3);
  CHECK_EQ(truth.type(), CV_8UC3);
  CHECK(image.size() == truth.size());
  const double pixels = mask.empty() ? static_cast<double>(image.total()) : cv::countNonZero(mask);
  if (pixels == 0) return 0;
  const double sse = cv::norm(image, truth, cv::NORM_L2SQR, mask);
  if (sse == 0) return std::numeric_limits<double>::infinity();
  const double mse = sse / (pixels * image.channels());
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

namespace {

constexpr int kSsimRadius = 5;  // the 11x11 window

// The SSIM map of Wang et al. summed over the window positions that fit
// inside the image (those `kSsimRadius` or more from every edge, as in the
// reference code; at least one row and column), all of them and those set in
// `mask`, over the three channels. The Gaussian-weighted moments are taken
// separably in single precision, of the values less 128 (variances and
// covariance do not change with the shift, and the means get it back), so
// that the squares stay below 2^14 and E[x^2] - E[x]^2 keeps its digits: the
// result agrees with a double-precision one to about 1e-6. The rows go in
// strips, each thread's moments in buffers of a strip's size, so that memory
// stays in cache and nothing is allocated per operation.
struct SsimSums {
  double all = 0, masked = 0;  // of the map
  double positions = 0, masked_positions = 0;
};

SsimSums SumSsim(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask) {
  CHECK_EQ(image.type(), CV_8UC3);
  CHECK_EQ(truth.type(), CV_8UC3);
  CHECK(image.size() == truth.size());
  CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == image.size()));
  constexpr float c1 = (0.01f * 255) * (0.01f * 255), c2 = (0.03f * 255) * (0.03f * 255);
  constexpr int taps = 2 * kSsimRadius + 1, moments = 5, strip = 64;
  const cv::Mat kernel = cv::getGaussianKernel(taps, 1.5, CV_32F);
  float w[taps];
  for (int k = 0; k < taps; ++k) w[k] = kernel.at<float>(k);
  const int rows = image.rows, cols = image.cols, width = 3 * cols;
  const int padded_width = width + 6 * kSsimRadius;
  const cv::Rect inner = cv::Rect(kSsimRadius, kSsimRadius, std::max(cols - 2 * kSsimRadius, 1),
                                  std::max(rows - 2 * kSsimRadius, 1)) &
                         cv::Rect(0, 0, cols, rows);
  const int first = inner.y, last = inner.y + inner.height;
  double all = 0, masked = 0;
#pragma omp parallel reduction(+ : all, masked)
  {
    // A strip's rows blurred along the row, each of the five moments (x, y,
    // x^2, y^2, xy; channels interleaved); one row's moments before that blur,
    // its ends replicated; one row's after the blur down the columns.
    std::unique_ptr<float[]> along(new float[moments * (strip + 2 * kSsimRadius) * width]);
    std::unique_ptr<float[]> padded(new float[moments * padded_width]);
    std::unique_ptr<float[]> moment(new float[moments * width]);
#pragma omp for schedule(dynamic, 1)
    for (int top = first; top < last; top += strip) {
      const int bottom = std::min(top + strip, last);
      const int in_top = top - kSsimRadius, in_rows = bottom - top + 2 * kSsimRadius;
      for (int j = 0; j < in_rows; ++j) {
        const int r = std::clamp(in_top + j, 0, rows - 1);
        const uint8_t* x8 = image.ptr<uint8_t>(r);
        const uint8_t* y8 = truth.ptr<uint8_t>(r);
        for (int c = -kSsimRadius; c < cols + kSsimRadius; ++c) {
          const int from = 3 * std::clamp(c, 0, cols - 1);
          const int at = 3 * (c + kSsimRadius);
          for (int ch = 0; ch < 3; ++ch) {
            const float x = static_cast<float>(x8[from + ch]) - 128;
            const float y = static_cast<float>(y8[from + ch]) - 128;
            padded[at + ch] = x;
            padded[padded_width + at + ch] = y;
            padded[2 * padded_width + at + ch] = x * x;
            padded[3 * padded_width + at + ch] = y * y;
            padded[4 * padded_width + at + ch] = x * y;
          }
        }
        for (int q = 0; q < moments; ++q) {
          float* out = &along[(q * in_rows + j) * width];
          const float* in = &padded[q * padded_width];
          // Tap by tap, so that the loop along the row vectorises.
          std::fill(out, out + width, 0.0f);
          for (int k = 0; k < taps; ++k) {
            for (int i = 0; i < width; ++i) out[i] += w[k] * in[i + 3 * k];
          }
        }
      }
      for (int r = top; r < bottom; ++r) {
        for (int q = 0; q < moments; ++q) {
          float* out = &moment[q * width];
          std::fill(out, out + width, 0.0f);
          for (int k = 0; k < taps; ++k) {
            const float* in = &along[(q * in_rows + r - top + k) * width];
            for (int i = 0; i < width; ++i) out[i] += w[k] * in[i];
          }
        }
        const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(r);
        double row_all = 0, row_masked = 0;
        for (int c = inner.x; c < inner.x + inner.width; ++c) {
          float pixel = 0;
          for (int i = 3 * c; i < 3 * c + 3; ++i) {
            const float mx = moment[i], my = moment[width + i];
            const float sx = moment[2 * width + i] - mx * mx;
            const float sy = moment[3 * width + i] - my * my;
            const float sxy = moment[4 * width + i] - mx * my;
            const float ux = mx + 128, uy = my + 128;
            pixel +=
                ((2 * ux * uy + c1) * (2 * sxy + c2)) / ((ux * ux + uy * uy + c1) * (sx + sy + c2));
          }
          row_all += pixel;
          if (m != nullptr && m[c] != 0) row_masked += pixel;
        }
        all += row_all;
        masked += row_masked;
      }
    }
  }
  SsimSums sums;
  sums.all = all;
  sums.positions = 3.0 * inner.area();
  sums.masked = mask.empty() ? all : masked;
  sums.masked_positions = mask.empty() ? sums.positions : 3.0 * cv::countNonZero(mask(inner));
  return sums;
}

double Mean(double sum, double count) { return count > 0 ? sum / count : 0; }

}  // namespace

double Ssim(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask) {
  const SsimSums sums = SumSsim(image, truth, mask);
  return Mean(sums.masked, sums.masked_positions);
}

ImageQuality Score(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& covered) {
  ImageQuality quality;
  quality.psnr = Psnr(image, truth);
  quality.psnr_covered = Psnr(image, truth, covered);
  const SsimSums ssim = SumSsim(image, truth, covered);
  quality.ssim = Mean(ssim.all, ssim.positions);
  quality.ssim_covered = Mean(ssim.masked, ssim.masked_positions);
  quality.coverage = Coverage(covered);
  return quality;
}

double Coverage(const cv::Mat& mask) {
  CHECK_EQ(mask.type(), CV_8UC1);
  return mask.empty() ? 0.0 : static_cast<double>(cv::countNonZero(mask)) / mask.total();
}

}  // namespace ibr
