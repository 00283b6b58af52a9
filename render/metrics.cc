#include "render/metrics.h"

#include <cmath>
#include <limits>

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

double Ssim(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask) {
  CHECK_EQ(image.type(), CV_8UC3);
  CHECK_EQ(truth.type(), CV_8UC3);
  CHECK(image.size() == truth.size());
  constexpr double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
  cv::Mat x, y;
  image.convertTo(x, CV_64F);
  truth.convertTo(y, CV_64F);
  auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REPLICATE);
    return out;
  };
  const cv::Mat mu_x = blur(x), mu_y = blur(y);
  const cv::Mat mu_x2 = mu_x.mul(mu_x), mu_y2 = mu_y.mul(mu_y), mu_xy = mu_x.mul(mu_y);
  const cv::Mat sigma_x2 = blur(x.mul(x)) - mu_x2;
  const cv::Mat sigma_y2 = blur(y.mul(y)) - mu_y2;
  const cv::Mat sigma_xy = blur(x.mul(y)) - mu_xy;
  // Scalar::all: a bare double added to a 3-channel matrix touches channel 0 only.
  const cv::Scalar k1 = cv::Scalar::all(c1), k2 = cv::Scalar::all(c2);
  cv::Mat numerator = (2 * mu_xy + k1).mul(2 * sigma_xy + k2);
  cv::Mat denominator = (mu_x2 + mu_y2 + k1).mul(sigma_x2 + sigma_y2 + k2);
  cv::Mat map;
  cv::divide(numerator, denominator, map);
  // Only the window positions that fit inside the image, as in the reference code.
  const cv::Rect inner =
      cv::Rect(5, 5, std::max(image.cols - 10, 1), std::max(image.rows - 10, 1)) &
      cv::Rect(0, 0, image.cols, image.rows);
  const cv::Scalar mean = mask.empty() ? cv::mean(map(inner)) : cv::mean(map(inner), mask(inner));
  return (mean[0] + mean[1] + mean[2]) / 3.0;
}

double Coverage(const cv::Mat& mask) {
  CHECK_EQ(mask.type(), CV_8UC1);
  return mask.empty() ? 0.0 : static_cast<double>(cv::countNonZero(mask)) / mask.total();
}

}  // namespace ibr
