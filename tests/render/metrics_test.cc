#include "render/metrics.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

namespace ibr {
namespace {

// Smooth random texture. (std::mt19937, not cv::RNG: cv::RNG's streams for
// small seeds like 1 and 2 are correlated.)
cv::Mat Noise(int seed) {
  cv::Mat image(64, 80 * 3, CV_8UC1);
  std::mt19937 rng(seed);
  for (auto it = image.begin<uchar>(); it != image.end<uchar>(); ++it) {
    *it = static_cast<uchar>(rng() % 256);
  }
  image = image.reshape(3);
  cv::GaussianBlur(image, image, cv::Size(5, 5), 1.0);
  return image;
}

TEST(Psnr, InfiniteForIdenticalImagesAndFromTheMseOtherwise) {
  const cv::Mat a(10, 10, CV_8UC3, cv::Scalar::all(100));
  EXPECT_TRUE(std::isinf(Psnr(a, a)));
  const cv::Mat b(10, 10, CV_8UC3, cv::Scalar::all(110));  // MSE 100
  EXPECT_NEAR(Psnr(a, b), 10 * std::log10(255.0 * 255.0 / 100), 1e-12);
}

TEST(Ssim, IsOneForIdenticalAndFallsWithDistortion) {
  const cv::Mat image = Noise(1);
  EXPECT_NEAR(Ssim(image, image), 1.0, 1e-12);
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(7, 7), 2.0);
  const double mild = Ssim(blurred, image);
  EXPECT_LT(mild, 0.99);
  EXPECT_LT(Ssim(Noise(2), image), 0.1);  // unrelated images share no structure
  EXPECT_LT(Ssim(Noise(2), image), mild);
  EXPECT_NEAR(Ssim(image, blurred), mild, 1e-12);  // symmetric
}

TEST(Ssim, IgnoresAConstantShiftLessThanPsnrDoes) {
  const cv::Mat image = Noise(3);
  cv::Mat brighter = image + cv::Scalar::all(10);
  // A uniform shift barely changes structure.
  EXPECT_GT(Ssim(brighter, image), 0.95);
  EXPECT_LT(Psnr(brighter, image), 30.0);
}

// Every channel counts: a distortion of the red channel alone lowers SSIM.
TEST(Ssim, AveragesTheChannels) {
  const cv::Mat image = Noise(4);
  cv::Mat channels[3];
  cv::split(image, channels);
  cv::GaussianBlur(channels[2], channels[2], cv::Size(9, 9), 3.0);
  cv::Mat distorted;
  cv::merge(channels, 3, distorted);
  const double ssim = Ssim(distorted, image);
  EXPECT_LT(ssim, 0.9);
  EXPECT_GT(ssim, 0.6);  // two channels of three are intact
}

TEST(Psnr, OnlyCountsMaskedPixels) {
  const cv::Mat a(10, 10, CV_8UC3, cv::Scalar::all(100));
  cv::Mat b = a.clone();
  b(cv::Rect(0, 0, 5, 10)).setTo(cv::Scalar::all(0));  // a hole
  cv::Mat mask = cv::Mat::zeros(10, 10, CV_8UC1);
  mask(cv::Rect(5, 0, 5, 10)).setTo(255);
  EXPECT_TRUE(std::isinf(Psnr(b, a, mask)));
  EXPECT_LT(Psnr(b, a), 12);  // half the pixels 100 off: 11.1 dB
}

TEST(Coverage, CountsSetPixels) {
  cv::Mat mask = cv::Mat::zeros(10, 10, CV_8UC1);
  mask(cv::Rect(0, 0, 5, 10)).setTo(255);
  EXPECT_DOUBLE_EQ(Coverage(mask), 0.5);
}

}  // namespace
}  // namespace ibr
