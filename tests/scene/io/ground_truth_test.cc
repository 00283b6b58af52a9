#include "scene/io/ground_truth.h"

#include <gtest/gtest.h>

#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

TEST(GroundTruthDepthName, ReplacesTheImageExtensionWithPfm) {
  EXPECT_EQ(GroundTruthDepthName("ref_003.png"), "ref_003.pfm");
  EXPECT_EQ(GroundTruthDepthName("views/a.jpg"), "views/a.pfm");
}

TEST(GroundTruthDepth, RoundTripsEveryFloatBitForBit) {
  TempDir dir;
  cv::Mat depth(9, 13, CV_32FC1);
  cv::randu(depth, 0.1, 100.0);
  depth.at<float>(0, 0) = 0.0f;  // no surface
  depth.at<float>(8, 12) = 1.0f / 3.0f;
  ASSERT_TRUE(WriteGroundTruthDepth(dir / "d.pfm", depth).ok());
  auto read = ReadGroundTruthDepth(dir / "d.pfm");
  ASSERT_TRUE(read.ok()) << read.status();
  ASSERT_EQ(read->type(), CV_32FC1);
  ASSERT_EQ(read->size(), depth.size());
  for (int r = 0; r < depth.rows; ++r) {
    EXPECT_EQ(std::memcmp(read->ptr(r), depth.ptr(r), depth.cols * sizeof(float)), 0) << r;
  }
}

TEST(ReadGroundTruthDepth, RefusesAnImageThatIsNotOneFloatChannel) {
  TempDir dir;
  ASSERT_TRUE(cv::imwrite((dir / "d.png").string(), cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(9))));
  EXPECT_THAT(ReadGroundTruthDepth(dir / "d.png").status(),
              StatusIs(absl::StatusCode::kDataLoss, "not a single-channel float PFM"));
  EXPECT_THAT(ReadGroundTruthDepth(dir / "missing.pfm").status(),
              StatusIs(absl::StatusCode::kNotFound, "missing.pfm: no such depth map"));
}

}  // namespace
}  // namespace ibr
