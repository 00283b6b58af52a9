#include "render/metrics.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <utility>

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

// Wang et al.'s SSIM in double precision, the way the reference code computes
// it: what Ssim, in single precision, must agree with.
double SsimInDoubles(const cv::Mat& image, const cv::Mat& truth) {
  const double c1 = 6.5025, c2 = 58.5225;
  cv::Mat x, y;
  image.convertTo(x, CV_64F);
  truth.convertTo(y, CV_64F);
  const auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REPLICATE);
    return out;
  };
  const cv::Mat mx = blur(x), my = blur(y);
  const cv::Mat sx = blur(x.mul(x)) - mx.mul(mx), sy = blur(y.mul(y)) - my.mul(my);
  const cv::Mat sxy = blur(x.mul(y)) - mx.mul(my);
  cv::Mat map;
  cv::divide((2 * mx.mul(my) + cv::Scalar::all(c1)).mul(2 * sxy + cv::Scalar::all(c2)),
             (mx.mul(mx) + my.mul(my) + cv::Scalar::all(c1)).mul(sx + sy + cv::Scalar::all(c2)),
             map);
  const cv::Scalar mean = cv::mean(map(cv::Rect(5, 5, image.cols - 10, image.rows - 10)));
  return (mean[0] + mean[1] + mean[2]) / 3;
}

TEST(Ssim, AgreesWithDoublePrecisionOnTextureAndOnBrightFlatAreas) {
  const cv::Mat a = Noise(3), b = Noise(4);
  cv::Mat noisy = a.clone();
  cv::randn(noisy, cv::Scalar::all(0), cv::Scalar::all(4));
  noisy += a;
  // Bright and nearly flat: where E[x^2] - E[x]^2 cancels most.
  cv::Mat bright(64, 80, CV_8UC3, cv::Scalar(250, 240, 235));
  cv::Mat bright_noisy = bright.clone();
  bright_noisy(cv::Rect(10, 10, 20, 20)) -= cv::Scalar::all(3);
  for (const auto& [image, truth] :
       {std::pair{a, b}, std::pair{noisy, a}, std::pair{bright_noisy, bright}}) {
    EXPECT_NEAR(Ssim(image, truth), SsimInDoubles(image, truth), 1e-5);
  }
}

TEST(Score, IsPsnrAndSsimOverTheWholeImageAndOverTheCoveredPixels) {
  const cv::Mat truth = Noise(1);
  cv::Mat render = truth.clone();
  render(cv::Rect(0, 0, 30, 64)).setTo(cv::Scalar::all(0));  // a hole no reference covers
  cv::Mat covered = cv::Mat::zeros(truth.size(), CV_8UC1);
  covered(cv::Rect(20, 0, 60, 64)).setTo(255);
  const ImageQuality quality = Score(render, truth, covered);
  EXPECT_DOUBLE_EQ(quality.psnr, Psnr(render, truth));
  EXPECT_DOUBLE_EQ(quality.psnr_covered, Psnr(render, truth, covered));
  EXPECT_DOUBLE_EQ(quality.ssim, Ssim(render, truth));
  EXPECT_DOUBLE_EQ(quality.ssim_covered, Ssim(render, truth, covered));
  EXPECT_DOUBLE_EQ(quality.coverage, 0.75);
  EXPECT_LT(quality.psnr, quality.psnr_covered);
  EXPECT_LT(quality.ssim, quality.ssim_covered);
}

}  // namespace
}  // namespace ibr
