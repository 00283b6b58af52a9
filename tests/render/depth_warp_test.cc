#include "render/depth_warp.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace ibr {
namespace {

const Intrinsics kIntrinsics{100, 100, 64, 48, 128, 96};

// A camera at (x, y, 0) looking along +z (world y down).
Camera At(double x, double y) {
  Rigid3d pose;
  pose.translation = Eigen::Vector3d(-x, -y, 0);
  return Camera(kIntrinsics, pose);
}

// Two layers seen along +z: a square of half-side 0.6 centred on the axis at
// z = 3 before a wall at z = 6. The depth of a camera looking along +z.
cv::Mat TwoLayerDepth(const Camera& camera) {
  cv::Mat depth(camera.height(), camera.width(), CV_32FC1);
  const double z0 = -camera.cam_from_world().translation.z();
  for (int r = 0; r < camera.height(); ++r) {
    for (int c = 0; c < camera.width(); ++c) {
      const Eigen::Vector3d front = camera.WorldFromImg(Eigen::Vector2d(c + 0.5, r + 0.5), 3 - z0);
      const bool on_square = std::abs(front.x()) <= 0.6 && std::abs(front.y()) <= 0.6;
      depth.at<float>(r, c) = static_cast<float>((on_square ? 3 : 6) - z0);
    }
  }
  return depth;
}

// Of a rasterised two-layer depth: the pixels covered, those within 1e-4 of
// the truth, and those between the layers (a rubber sheet across the jump).
struct Counts {
  int covered = 0, right = 0, between = 0;
};
Counts Agreement(const cv::Mat& depth, const cv::Mat& truth) {
  Counts n;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float z = depth.at<float>(r, c);
      if (z == 0) continue;
      ++n.covered;
      n.right += std::abs(z - truth.at<float>(r, c)) <= 1e-4 * truth.at<float>(r, c);
      n.between += z > 3.05f && z < 5.95f;
    }
  }
  return n;
}

TEST(RasteriseDepthMaps, FrontLayerWinsAndTheMeshBreaksAtTheJump) {
  const Camera target = At(0.05, 0.02);
  std::vector<DepthMapView> maps;
  for (double x : {-0.3, 0.3}) {
    const Camera reference = At(x, 0);
    maps.push_back({reference, TwoLayerDepth(reference), cv::Mat()});
  }
  const cv::Mat depth = RasteriseDepthMaps(target, maps, DepthWarpOptions());
  const auto [covered, right, between] = Agreement(depth, TwoLayerDepth(target));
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
  const Camera target = At(0.05, 0.02);
  const Intrinsics sharp{400, 400, 256, 192, 512, 384};
  std::vector<DepthMapView> maps;
  for (double x : {-0.3, 0.3}) {
    const Camera reference(sharp, At(x, 0).cam_from_world());
    maps.push_back({reference, TwoLayerDepth(reference), cv::Mat()});
  }
  const cv::Mat depth = RasteriseDepthMaps(target, maps, DepthWarpOptions());
  const auto [covered, right, between] = Agreement(depth, TwoLayerDepth(target));
  EXPECT_GT(covered, 0.95 * depth.total());
  EXPECT_GT(right, 0.98 * covered);
  EXPECT_EQ(between, 0);
}

TEST(RasteriseDepthMaps, UnconfidentPixelsTakeNoPart) {
  const Camera reference = At(0, 0);
  DepthMapView map{reference, TwoLayerDepth(reference), cv::Mat::zeros(96, 128, CV_32FC1)};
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
  const Camera target(kIntrinsics, pose);
  const Camera reference = At(0, 0);
  const cv::Mat depth =
      RasteriseDepthMaps(target, {{reference, TwoLayerDepth(reference), {}}}, DepthWarpOptions());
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
  const Camera target = At(0.05, 0.02);
  const Camera reference = At(0.3, 0);
  cv::Mat depth(target.height(), target.width(), CV_32FC1, cv::Scalar(9.0f));
  depth(cv::Rect(40, 30, 48, 36)).setTo(0.0f);  // a hole over the square and the wall
  RasteriseIntoHoles(target, {{reference, TwoLayerDepth(reference), {}}}, DepthWarpOptions(),
                     depth);
  const cv::Mat truth = TwoLayerDepth(target);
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

// In turn, each map only into what the ones before leave: the same depth as
// RasteriseIntoHoles once per map, whichever blocks of the later maps are
// culled for landing on no hole. The first map sees only its left half
// (confidence 0 elsewhere), the second is behind-left, the third far right:
// each fills some of what the ones before leave, over both layers.
TEST(RasteriseInTurn, EqualsRasterisingEachMapIntoTheHolesOfTheOnesBefore) {
  const Camera target = At(0.05, 0.02);
  std::vector<DepthMapView> maps;
  for (double x : {0.1, -0.4, 0.7}) {
    const Camera reference = At(x, 0.05 * x);
    maps.push_back({reference, TwoLayerDepth(reference),
                    cv::Mat::ones(reference.height(), reference.width(), CV_32FC1)});
  }
  maps[0].confidence(cv::Rect(64, 0, 64, 96)).setTo(0.0f);
  // Part of the second map's square goes (a hole in a surface, not at the
  // jump) so that only the third can fill it.
  maps[1].depth(cv::Rect(50, 40, 10, 10)).setTo(0.0f);
  cv::Mat one_by_one = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  for (const DepthMapView& map : maps) {
    RasteriseIntoHoles(target, {map}, DepthWarpOptions(), one_by_one);
  }
  cv::Mat in_turn = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseInTurn(target, maps, DepthWarpOptions(), in_turn);
  // Each map added pixels, and the result covers most of the view.
  cv::Mat first = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseInTurn(target, {maps[0]}, DepthWarpOptions(), first);
  EXPECT_GT(cv::countNonZero(in_turn), cv::countNonZero(first) + 1000);
  EXPECT_GT(cv::countNonZero(in_turn), 0.97 * in_turn.total());
  int differ = 0;
  for (int r = 0; r < in_turn.rows; ++r) {
    for (int c = 0; c < in_turn.cols; ++c) {
      const float a = in_turn.at<float>(r, c), b = one_by_one.at<float>(r, c);
      differ += (a == 0) != (b == 0) || std::abs(a - b) > 1e-5f * b;
    }
  }
  EXPECT_EQ(differ, 0);
  const auto [covered, right, between] = Agreement(in_turn, TwoLayerDepth(target));
  EXPECT_GT(right, 0.99 * covered);
  EXPECT_EQ(between, 0);
}

// What has depth already is kept, and a map that lands on no hole changes
// nothing.
TEST(RasteriseInTurn, KeepsWhatHasDepth) {
  const Camera target = At(0.05, 0.02);
  const Camera reference = At(0.3, 0);
  DepthWarpOptions options;
  options.planar_tolerance = 0;  // every cell, as RasteriseIntoHoles draws them
  cv::Mat depth(target.height(), target.width(), CV_32FC1, cv::Scalar(9.0f));
  RasteriseInTurn(target, {{reference, TwoLayerDepth(reference), {}}}, options, depth);
  EXPECT_EQ(cv::countNonZero(depth != 9.0f), 0);
  depth(cv::Rect(40, 30, 48, 36)).setTo(0.0f);
  cv::Mat expected = depth.clone();
  RasteriseIntoHoles(target, {{reference, TwoLayerDepth(reference), {}}}, options, expected);
  RasteriseInTurn(target, {{reference, TwoLayerDepth(reference), {}}}, options, depth);
  EXPECT_EQ(cv::countNonZero(depth != expected), 0);
}

// The AVX2 build (where the CPU has it) and the portable one draw the same
// depth to the bit, on maps like the ones a scene ships: noisy, with
// scattered unconfident pixels, so that the later maps fill holes over most
// of the view, culled by the holes' bitmap.
TEST(RasteriseInTurn, EveryInstructionSetDrawsTheSameDepth) {
  const Camera target = At(0.05, 0.02);
  cv::RNG rng(7);
  std::vector<DepthMapView> maps;
  for (double x : {0.1, -0.4, 0.7, -0.2}) {
    const Camera reference = At(x, 0.05 * x);
    cv::Mat depth = TwoLayerDepth(reference), noise(depth.size(), CV_32FC1);
    rng.fill(noise, cv::RNG::UNIFORM, 0.995, 1.005);
    depth = depth.mul(noise);
    cv::Mat confidence(depth.size(), CV_32FC1);
    rng.fill(confidence, cv::RNG::UNIFORM, -0.3, 1.0);
    maps.push_back({reference, depth, confidence});
  }
  cv::Mat first = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseInTurn(target, {maps[0]}, DepthWarpOptions(), first);
  ASSERT_GT(cv::countNonZero(first == 0), 0.1 * first.total());
  cv::Mat dispatched = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  cv::Mat portable = dispatched.clone();
  RasteriseInTurn(target, maps, DepthWarpOptions(), dispatched);
  RasteriseInTurnPortable(target, maps, DepthWarpOptions(), portable);
  EXPECT_GT(cv::countNonZero(dispatched), cv::countNonZero(first) + 500);
  EXPECT_EQ(cv::countNonZero(dispatched != portable), 0);
}

// DepthWarpOptions::planar_tolerance: drawing the planar squares of a map
// as two triangles gives the per-cell mesh's depth, on planes (the two
// layers, the jump between them still broken) and on a curved surface (a
// sphere's cap, which only its smallest squares approximate), to within
// twice the tolerance, covering the same pixels but for a few at the edges.
TEST(RasteriseInTurn, PlanarSquaresDrawAsTheirCells) {
  const Camera target = At(0.05, 0.02);
  const Camera reference = At(0.3, 0.1);
  cv::Mat curved(reference.height(), reference.width(), CV_32FC1);
  for (int r = 0; r < curved.rows; ++r) {
    for (int c = 0; c < curved.cols; ++c) {
      const double x = (c - 64) / 100.0, y = (r - 48) / 100.0;
      curved.at<float>(r, c) = static_cast<float>(4 - std::sqrt(4 - x * x - y * y) + 2);
    }
  }
  for (const cv::Mat& map : {TwoLayerDepth(reference), curved}) {
    DepthWarpOptions per_cell;
    per_cell.planar_tolerance = 0;
    cv::Mat cells = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
    cv::Mat squares = cells.clone();
    RasteriseInTurn(target, {{reference, map, {}}}, per_cell, cells);
    RasteriseInTurn(target, {{reference, map, {}}}, DepthWarpOptions(), squares);
    int differ = 0;
    for (int r = 0; r < cells.rows; ++r) {
      for (int c = 0; c < cells.cols; ++c) {
        const float a = squares.at<float>(r, c), b = cells.at<float>(r, c);
        differ += (a == 0) != (b == 0) || std::abs(a - b) > 2e-3f * b;
      }
    }
    EXPECT_GT(cv::countNonZero(cells), 0.9 * cells.total());
    EXPECT_LE(differ, 0.001 * cells.total());
  }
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
  DepthMapView map{At(0, 0), truth, cv::Mat::ones(truth.size(), CV_32FC1)};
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
  const Camera camera = At(0, 0);
  // The square (z = 3) spans columns 44 to 83 and rows 28 to 67; a band of
  // unconfident columns over its left edge, the whole height of the view.
  DepthMapView map{camera, TwoLayerDepth(camera), cv::Mat::ones(96, 128, CV_32FC1)};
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
