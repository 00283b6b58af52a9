#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "render/depth_warp.h"
#include "tests/render/scenes.h"

namespace ibr {
namespace {

using ::ibr::testing::TwoLayers;

// Three maps of the two layers around the target TwoLayers::At(0.05, 0.02):
// the first sees only its left half (confidence 0 elsewhere), the second is
// behind-left, the third far right, so each fills some of what the ones
// before leave, over both layers.
std::vector<DepthMapView> ThreeMaps() {
  std::vector<DepthMapView> maps;
  for (double x : {0.1, -0.4, 0.7}) {
    maps.push_back(TwoLayers::Map(x, 0.05 * x, cv::Mat::ones(96, 128, CV_32FC1)));
  }
  maps[0].confidence(cv::Rect(64, 0, 64, 96)).setTo(0.0f);
  return maps;
}

// In turn, each map only into what the ones before leave: the same depth as
// RasteriseIntoHoles once per map, whichever blocks of the later maps are
// culled for landing on no hole (ThreeMaps).
TEST(RasteriseInTurn, EqualsRasterisingEachMapIntoTheHolesOfTheOnesBefore) {
  std::vector<DepthMapView> maps = ThreeMaps();
  const Camera target = TwoLayers::At(0.05, 0.02);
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
  const auto [covered, right, between] = TwoLayers::Agreement(in_turn, TwoLayers::Depth(target));
  EXPECT_GT(right, 0.99 * covered);
  EXPECT_EQ(between, 0);
}

// ThreeMaps with the later ones' meshes on every other pixel: the
// first map's pixels are as they were, the later ones still fill its holes
// (all but a few pixels at the jumps, which their coarser meshes leave
// open), with the right layer, never a sheet across the jump.
TEST(RasteriseInTurn, LaterMapsOnACoarserMeshFillTheFirstOnesHoles) {
  const std::vector<DepthMapView> maps = ThreeMaps();
  const Camera target = TwoLayers::At(0.05, 0.02);
  cv::Mat fine = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseInTurn(target, maps, DepthWarpOptions(), fine);
  DepthWarpOptions coarse_options;
  coarse_options.later_stride = 2;
  cv::Mat coarse = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseInTurn(target, maps, coarse_options, coarse);
  cv::Mat first = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseInTurn(target, {maps[0]}, DepthWarpOptions(), first);
  EXPECT_EQ(cv::countNonZero((coarse != first) & (first != 0)), 0);
  EXPECT_GT(cv::countNonZero(coarse), cv::countNonZero(fine) - 0.02 * fine.total());
  const auto [covered, right, between] = TwoLayers::Agreement(coarse, TwoLayers::Depth(target));
  EXPECT_GT(right, 0.99 * covered);
  EXPECT_EQ(between, 0);
}

// What has depth already is kept, and a map that lands on no hole changes
// nothing.
TEST(RasteriseInTurn, KeepsWhatHasDepth) {
  const Camera target = TwoLayers::At(0.05, 0.02);
  const Camera reference = TwoLayers::At(0.3, 0);
  DepthWarpOptions options;
  options.planar_tolerance = 0;  // every cell, as RasteriseIntoHoles draws them
  cv::Mat depth(target.height(), target.width(), CV_32FC1, cv::Scalar(9.0f));
  RasteriseInTurn(target, {{reference, TwoLayers::Depth(reference), {}}}, options, depth);
  EXPECT_EQ(cv::countNonZero(depth != 9.0f), 0);
  depth(cv::Rect(40, 30, 48, 36)).setTo(0.0f);
  cv::Mat expected = depth.clone();
  RasteriseIntoHoles(target, {{reference, TwoLayers::Depth(reference), {}}}, options, expected);
  RasteriseInTurn(target, {{reference, TwoLayers::Depth(reference), {}}}, options, depth);
  EXPECT_EQ(cv::countNonZero(depth != expected), 0);
}

// The AVX2 build (where the CPU has it) and the portable one draw the same
// depth to the bit, on maps like the ones a scene ships: noisy, with
// scattered unconfident pixels, so that the later maps fill holes over most
// of the view, culled by the holes' bitmap.
TEST(RasteriseInTurn, EveryInstructionSetDrawsTheSameDepth) {
  const Camera target = TwoLayers::At(0.05, 0.02);
  cv::RNG rng(7);
  std::vector<DepthMapView> maps;
  for (double x : {0.1, -0.4, 0.7, -0.2}) {
    const Camera reference = TwoLayers::At(x, 0.05 * x);
    cv::Mat depth = TwoLayers::Depth(reference), noise(depth.size(), CV_32FC1);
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
  const Camera target = TwoLayers::At(0.05, 0.02);
  const Camera reference = TwoLayers::At(0.3, 0.1);
  cv::Mat curved(reference.height(), reference.width(), CV_32FC1);
  for (int r = 0; r < curved.rows; ++r) {
    for (int c = 0; c < curved.cols; ++c) {
      const double x = (c - 64) / 100.0, y = (r - 48) / 100.0;
      curved.at<float>(r, c) = static_cast<float>(4 - std::sqrt(4 - x * x - y * y) + 2);
    }
  }
  for (const cv::Mat& map : {TwoLayers::Depth(reference), curved}) {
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

}  // namespace
}  // namespace ibr
