#include "render/depth_warp.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "tests/render/scenes.h"

namespace ibr {
namespace {

using ::ibr::testing::TwoLayers;

TEST(RasteriseDepthMaps, FrontLayerWinsAndTheMeshBreaksAtTheJump) {
  const Camera target = TwoLayers::At(0.05, 0.02);
  std::vector<DepthMapView> maps;
  for (double x : {-0.3, 0.3}) maps.push_back(TwoLayers::Map(x, 0));
  const cv::Mat depth = RasteriseDepthMaps(target, maps, DepthWarpOptions());
  const auto [covered, right, between] = TwoLayers::Agreement(depth, TwoLayers::Depth(target));
  EXPECT_GT(covered, 0.97 * depth.total());
  EXPECT_GT(right, 0.99 * covered);  // planes are drawn exactly
  EXPECT_EQ(between, 0);             // no rubber sheet across the jump
  // The square's centre and a corner of the wall.
  EXPECT_NEAR(depth.at<float>(48, 64), 3.0, 1e-4);
  EXPECT_NEAR(depth.at<float>(2, 2), 6.0, 1e-4);
}

TEST(RasteriseDepthMaps, AReferenceSharperThanTheTargetIsMeshedAtTheTargetsScale) {
  // References at 4x the target's resolution (their mesh then takes every
  // fourth pixel): the same planes, the same jump, as at equal resolution.
  const Camera target = TwoLayers::At(0.05, 0.02);
  const Intrinsics sharp{400, 400, 256, 192, 512, 384};
  std::vector<DepthMapView> maps;
  for (double x : {-0.3, 0.3}) {
    const Camera reference(sharp, TwoLayers::At(x, 0).cam_from_world());
    maps.push_back({reference, TwoLayers::Depth(reference), cv::Mat()});
  }
  const cv::Mat depth = RasteriseDepthMaps(target, maps, DepthWarpOptions());
  const auto [covered, right, between] = TwoLayers::Agreement(depth, TwoLayers::Depth(target));
  EXPECT_GT(covered, 0.95 * depth.total());
  EXPECT_GT(right, 0.98 * covered);
  EXPECT_EQ(between, 0);
}

TEST(RasteriseDepthMaps, UnconfidentPixelsTakeNoPart) {
  const Camera reference = TwoLayers::At(0, 0);
  DepthMapView map{reference, TwoLayers::Depth(reference), cv::Mat::zeros(96, 128, CV_32FC1)};
  // Confident on the left half only.
  map.confidence(cv::Rect(0, 0, 64, 96)).setTo(1.0f);
  const cv::Mat depth = RasteriseDepthMaps(reference, {map}, DepthWarpOptions());
  EXPECT_GT(cv::countNonZero(depth(cv::Rect(0, 0, 63, 96))), 0.99 * 63 * 96);
  EXPECT_EQ(cv::countNonZero(depth(cv::Rect(65, 0, 63, 96))), 0);
}

TEST(RasteriseDepthMaps, NothingBehindTheTargetIsDrawn) {
  // The target stands off to the side between the square (z = 3, now behind
  // it) and the wall (z = 6, 1.5 ahead): only the wall is drawn.
  Rigid3d pose;
  pose.translation = Eigen::Vector3d(2, 0, -4.5);
  const Camera target(TwoLayers::At(0, 0).intrinsics(), pose);
  const Camera reference = TwoLayers::At(0, 0);
  const cv::Mat depth = RasteriseDepthMaps(target, {{reference, TwoLayers::Depth(reference), {}}},
                                           DepthWarpOptions());
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float z = depth.at<float>(r, c);
      ASSERT_TRUE(z == 0 || std::abs(z - 1.5f) < 1e-4f) << r << "," << c << ": " << z;
    }
  }
  EXPECT_GT(cv::countNonZero(depth), 0.5 * depth.total());
}

// What has depth keeps it, even where the map drawn is nearer; the holes get
// the map's front-most surface.
TEST(RasteriseIntoHoles, DrawsOnlyIntoTheHoles) {
  const Camera target = TwoLayers::At(0.05, 0.02);
  const Camera reference = TwoLayers::At(0.3, 0);
  cv::Mat depth(target.height(), target.width(), CV_32FC1, cv::Scalar(9.0f));
  depth(cv::Rect(40, 30, 48, 36)).setTo(0.0f);  // a hole over the square and the wall
  RasteriseIntoHoles(target, {{reference, TwoLayers::Depth(reference), {}}}, DepthWarpOptions(),
                     depth);
  const cv::Mat truth = TwoLayers::Depth(target);
  int kept = 0, filled = 0, right = 0;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float z = depth.at<float>(r, c);
      if (cv::Rect(40, 30, 48, 36).contains(cv::Point(c, r))) {
        filled += z > 0;
        right += std::abs(z - truth.at<float>(r, c)) <= 1e-4 * truth.at<float>(r, c);
      } else {
        kept += z == 9.0f;
      }
    }
  }
  EXPECT_EQ(kept, static_cast<int>(depth.total()) - 48 * 36);
  // (Less than all: the wall beside the square that this one reference does
  // not see, and the break of its mesh at the jump.)
  EXPECT_GT(filled, 0.9 * 48 * 36);
  EXPECT_EQ(right, filled);
}

// A slanted plane seen by a camera: its inverse depth is affine in the
// pixel, so that closing a hole linearly in inverse depth is exact.
cv::Mat SlantedPlaneDepth() {
  cv::Mat depth(96, 128, CV_32FC1);
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      depth.at<float>(r, c) = 1.0f / (0.25f + 0.001f * (c + 0.5f) - 0.0005f * (r + 0.5f));
    }
  }
  return depth;
}

TEST(MeshDepth, ClosesTheSmallHolesOfAPlaneExactlyAndLeavesWideOnesOpen) {
  const cv::Mat truth = SlantedPlaneDepth();
  DepthMapView map{TwoLayers::At(0, 0), truth, cv::Mat::ones(truth.size(), CV_32FC1)};
  // Scattered holes, away from the border (a run that reaches it has one end
  // only) and from the wide hole.
  cv::Mat small = cv::Mat::zeros(truth.size(), CV_8UC1);
  for (int r = 1; r < truth.rows - 1; ++r) {
    for (int c = 1; c < truth.cols - 1; ++c) {
      small.at<uchar>(r, c) =
          (r * 7 + c * 3) % 11 == 0 && !cv::Rect(58, 28, 24, 24).contains(cv::Point(c, r));
    }
  }
  small(cv::Rect(10, 10, 5, 5)).setTo(1);
  map.confidence.setTo(0.0f, small);
  map.confidence(cv::Rect(30, 40, 3, 1)).setTo(0.02f);   // under min_confidence: dropped
  map.confidence(cv::Rect(60, 30, 20, 20)).setTo(0.0f);  // wider than max_gap both ways
  const HoleClosing closing;                             // max_gap 15
  const cv::Mat mesh = MeshDepth(map, 0.05f, closing);
  int closed = 0;
  for (int r = 0; r < truth.rows; ++r) {
    for (int c = 0; c < truth.cols; ++c) {
      const float z = mesh.at<float>(r, c), t = truth.at<float>(r, c);
      if (cv::Rect(60, 30, 20, 20).contains(cv::Point(c, r))) {
        ASSERT_EQ(z, 0.0f) << r << "," << c;
        continue;
      }
      ASSERT_NEAR(z, t, 1e-5 * t) << r << "," << c;
      closed += small.at<uchar>(r, c) != 0;
    }
  }
  EXPECT_GT(closed, 1000);
  // Without closing, only the confident pixels keep depth.
  const cv::Mat open = MeshDepth(map, 0.05f, HoleClosing{0, 1.02f});
  EXPECT_EQ(cv::countNonZero(open), cv::countNonZero(map.confidence >= 0.05f));
  EXPECT_EQ(open.at<float>(40, 31), 0.0f);
}

TEST(MeshDepth, LeavesAHoleAcrossADepthJumpOpen) {
  const Camera camera = TwoLayers::At(0, 0);
  // The square (z = 3) spans columns 44 to 83 and rows 28 to 67; a band of
  // unconfident columns over its left edge, the whole height of the view.
  DepthMapView map{camera, TwoLayers::Depth(camera), cv::Mat::ones(96, 128, CV_32FC1)};
  ASSERT_EQ(map.depth.at<float>(48, 43), 6.0f);
  ASSERT_EQ(map.depth.at<float>(48, 44), 3.0f);
  map.confidence(cv::Rect(42, 0, 4, 96)).setTo(0.0f);
  const cv::Mat mesh = MeshDepth(map, 0.05f, HoleClosing());
  for (int c = 42; c < 46; ++c) {
    EXPECT_EQ(mesh.at<float>(48, c), 0.0f) << c;          // wall to square: a jump, open
    EXPECT_NEAR(mesh.at<float>(10, c), 6.0f, 1e-5) << c;  // wall to wall: closed
  }
}

TEST(FillDepthHoles, HolesTakeTheFarSideAndEmptyMapsTheFarPlane) {
  cv::Mat depth = cv::Mat::zeros(16, 16, CV_32FC1);
  depth(cv::Rect(0, 0, 6, 16)).setTo(2.0f);   // near, on the left
  depth(cv::Rect(10, 0, 6, 16)).setTo(5.0f);  // far, on the right
  FillDepthHoles(depth, 50.0f);
  EXPECT_EQ(cv::countNonZero(depth == 0), 0);
  EXPECT_EQ(depth.at<float>(8, 7), 5.0f);  // the gap takes the far side
  EXPECT_EQ(depth.at<float>(8, 2), 2.0f);  // what had depth keeps it
  cv::Mat empty = cv::Mat::zeros(5, 7, CV_32FC1);
  FillDepthHoles(empty, 50.0f);
  EXPECT_EQ(cv::countNonZero(empty == 50.0f), 35);
}

}  // namespace
}  // namespace ibr
