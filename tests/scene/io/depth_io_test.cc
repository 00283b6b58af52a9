#include "scene/io/depth_io.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scene/io/image_io.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

const DepthRange kRange{1.0, 10.0};

DepthMap Ramp(int width, int height) {
  DepthMap map{cv::Mat(height, width, CV_32FC1), cv::Mat(height, width, CV_32FC1), {}};
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      map.depth.at<float>(r, c) = 1.0f + 9.0f * static_cast<float>(c) / (width - 1);
      map.confidence.at<float>(r, c) = static_cast<float>(r) / (height - 1);
    }
  }
  return map;
}

TEST(QuantiseDepth, KeepsDepthToAFractionOfAPercentAcrossTheRange) {
  for (float z : {1.0f, 1.5f, 3.3f, 7.0f, 9.99f, 10.0f}) {
    const float back = DequantiseDepth(QuantiseDepth(z, kRange), kRange);
    EXPECT_NEAR(back, z, 2e-4 * z) << z;
  }
}

TEST(QuantiseDepth, MapsNoDepthToZeroAndClampsIntoTheRange) {
  EXPECT_EQ(QuantiseDepth(0.0f, kRange), 0);
  EXPECT_EQ(QuantiseDepth(-1.0f, kRange), 0);
  EXPECT_EQ(QuantiseDepth(NAN, kRange), 0);
  EXPECT_EQ(QuantiseDepth(INFINITY, kRange), 0);
  EXPECT_EQ(DequantiseDepth(0, kRange), 0.0f);
  EXPECT_EQ(QuantiseDepth(0.5f, kRange), 65535);  // nearer than near: near
  EXPECT_EQ(QuantiseDepth(20.0f, kRange), 1);     // beyond far: far
  EXPECT_FLOAT_EQ(DequantiseDepth(65535, kRange), 1.0f);
  EXPECT_FLOAT_EQ(DequantiseDepth(1, kRange), 10.0f);
}

TEST(DepthMapFile, RoundTripsThroughPng) {
  const DepthMap map = Ramp(40, 30);
  auto bytes = EncodeDepthMap(map, kRange);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = DecodeDepthMap(*bytes, 40, 30, kRange, "test.png");
  ASSERT_TRUE(back.ok()) << back.status();
  const DepthMap expected = QuantiseDepthMap(map, kRange);
  EXPECT_EQ(cv::norm(back->depth, expected.depth, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(back->confidence, expected.confidence, cv::NORM_INF), 0);
  EXPECT_LT(cv::norm(back->depth, map.depth, cv::NORM_INF), 2e-3);
  EXPECT_LT(cv::norm(back->confidence, map.confidence, cv::NORM_INF), 0.5 / 255 + 1e-6);
}

TEST(DepthMapFile, NoDepthHasNoConfidence) {
  DepthMap map = Ramp(8, 6);
  map.depth.at<float>(2, 3) = 0;
  map.confidence.at<float>(2, 3) = 1;
  const DepthMap back = QuantiseDepthMap(map, kRange);
  EXPECT_EQ(back.depth.at<float>(2, 3), 0.0f);
  EXPECT_EQ(back.confidence.at<float>(2, 3), 0.0f);
}

TEST(DepthMapFile, EncodeRefusesMismatchedMapsAndBadRanges) {
  DepthMap map = Ramp(8, 6);
  map.confidence = cv::Mat::zeros(5, 8, CV_32FC1);
  EXPECT_THAT(EncodeDepthMap(map, kRange).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "one size"));
  EXPECT_THAT(EncodeDepthMap(Ramp(8, 6), DepthRange{2, 1}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "near 2, far 1"));
}

TEST(DepthMapFile, DecodeRefusesWhatIsNoDepthMapOfThisImage) {
  auto bytes = EncodeDepthMap(Ramp(8, 6), kRange);
  ASSERT_TRUE(bytes.ok());
  EXPECT_THAT(DecodeDepthMap(*bytes, 9, 6, kRange, "d.png").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "d.png: depth map is 8x6"));
  EXPECT_THAT(DecodeDepthMap("garbage", 8, 6, kRange, "d.png").status(),
              StatusIs(absl::StatusCode::kDataLoss, "d.png"));
  EXPECT_THAT(DecodeDepthMap(bytes->substr(0, bytes->size() / 2), 8, 6, kRange, "d.png").status(),
              StatusIs(absl::StatusCode::kDataLoss, "d.png"));
  auto jpeg = EncodeImage(cv::Mat(6, 8, CV_8UC3, cv::Scalar(1, 2, 3)), ImageEncoding::kJpeg);
  ASSERT_TRUE(jpeg.ok());
  EXPECT_THAT(DecodeDepthMap(*jpeg, 8, 6, kRange, "d.png").status(),
              StatusIs(absl::StatusCode::kDataLoss, "must be a PNG"));
  std::vector<uchar> grey16;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(6, 8, CV_16UC1, cv::Scalar(7)), grey16));
  EXPECT_THAT(
      DecodeDepthMap(std::string(grey16.begin(), grey16.end()), 8, 6, kRange, "d.png").status(),
      StatusIs(absl::StatusCode::kDataLoss, "not an 8-bit RGB or RGBA PNG"));
}

TEST(DepthMapFile, KeepsEachPixelsProvenance) {
  DepthMap map = Ramp(8, 6);
  map.provenance = cv::Mat(6, 8, CV_8UC1, cv::Scalar(1));
  map.provenance.at<uchar>(0, 1) = static_cast<uchar>(DepthProvenance::kFused);
  map.provenance.at<uchar>(0, 2) = static_cast<uchar>(DepthProvenance::kCompleted);
  map.depth.at<float>(0, 3) = 0;
  map.provenance.at<uchar>(0, 3) = static_cast<uchar>(DepthProvenance::kNoSurface);
  map.depth.at<float>(0, 4) = 0;  // estimated without depth: none
  map.provenance.at<uchar>(0, 5) = static_cast<uchar>(DepthProvenance::kNoSurface);  // has depth
  auto bytes = EncodeDepthMap(map, kRange);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = DecodeDepthMap(*bytes, 8, 6, kRange, "d.png");
  ASSERT_TRUE(back.ok()) << back.status();
  auto at = [&](int c) { return ProvenanceAt(*back, 0, c); };
  EXPECT_EQ(at(0), DepthProvenance::kEstimated);
  EXPECT_EQ(at(1), DepthProvenance::kFused);
  EXPECT_EQ(at(2), DepthProvenance::kCompleted);
  EXPECT_EQ(at(3), DepthProvenance::kNoSurface);
  EXPECT_EQ(back->depth.at<float>(0, 3), 0.0f);
  EXPECT_EQ(at(4), DepthProvenance::kNone);
  EXPECT_EQ(at(5), DepthProvenance::kEstimated);
  EXPECT_GT(back->depth.at<float>(0, 5), 0.0f);
  const DepthMap quantised = QuantiseDepthMap(map, kRange);
  EXPECT_EQ(cv::norm(quantised.provenance, back->provenance, cv::NORM_INF), 0);
}

TEST(DepthMapFile, ReadsTheRgbFormWithEveryDepthEstimated) {
  DepthMap map = Ramp(8, 6);
  map.depth.at<float>(1, 1) = 0;
  auto bytes = EncodeDepthMap(map, kRange);
  ASSERT_TRUE(bytes.ok());
  auto rgba = DecodeImage(*bytes, "d.png", DecodedChannels::kAsStored);
  ASSERT_TRUE(rgba.ok());
  cv::Mat rgb;
  cv::cvtColor(*rgba, rgb, cv::COLOR_BGRA2BGR);
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", rgb, png));
  auto back = DecodeDepthMap(std::string(png.begin(), png.end()), 8, 6, kRange, "d.png");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(ProvenanceAt(*back, 0, 0), DepthProvenance::kEstimated);
  EXPECT_EQ(ProvenanceAt(*back, 1, 1), DepthProvenance::kNone);
  EXPECT_EQ(cv::norm(back->depth, QuantiseDepthMap(map, kRange).depth, cv::NORM_INF), 0);
}

TEST(DepthMapFile, RefusesAProvenanceItDoesNotKnow) {
  DepthMap map = Ramp(8, 6);
  map.provenance = cv::Mat(6, 8, CV_8UC1, cv::Scalar(9));
  EXPECT_THAT(EncodeDepthMap(map, kRange).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "provenance"));
  auto bytes = EncodeDepthMap(Ramp(8, 6), kRange);
  ASSERT_TRUE(bytes.ok());
  auto rgba = DecodeImage(*bytes, "d.png", DecodedChannels::kAsStored);
  ASSERT_TRUE(rgba.ok());
  rgba->at<cv::Vec4b>(2, 3)[3] = 7;
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", *rgba, png));
  EXPECT_THAT(DecodeDepthMap(std::string(png.begin(), png.end()), 8, 6, kRange, "d.png").status(),
              StatusIs(absl::StatusCode::kDataLoss, "d.png: pixel (3, 2): provenance 7"));
}

}  // namespace
}  // namespace ibr
