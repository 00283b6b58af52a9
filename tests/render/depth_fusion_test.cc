#include "render/depth_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "scene/io/depth_io.h"
#include "tests/render/scenes.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::ibr::testing::TwoLayers;

constexpr auto kCompleted = static_cast<uchar>(DepthProvenance::kCompleted);
constexpr auto kFused = static_cast<uchar>(DepthProvenance::kFused);

const DepthRange kRange{1.0, 20.0};

// A 120x90 view of three walls meeting at two creases, the left and right
// ones textured, the middle one of one grey: inverse depth affine in x on
// each, continuous at the creases (x = 40 and 80). `truth` gets its depth;
// the map is the truth where the image is textured, without confidence
// elsewhere (what a stereo match leaves of a textureless wall).
struct ThreeWalls {
  cv::Mat grey = cv::Mat(90, 120, CV_32FC1), truth = cv::Mat(90, 120, CV_32FC1);
  ReferenceDepth map;

  ThreeWalls() {
    std::mt19937 random(7);
    std::uniform_real_distribution<float> texture(40, 220);
    auto inverse = [](double x) {
      if (x < 40) return 0.5 - 0.004 * (x - 40);  // the left wall nears to the left
      if (x < 80) return 0.5 - 0.001 * (x - 40);  // the middle one, slightly slanted
      return 0.46 + 0.003 * (x - 80);             // the right one nears to the right
    };
    map.depth = cv::Mat(grey.size(), CV_32FC1);
    map.confidence = cv::Mat::zeros(grey.size(), CV_32FC1);
    for (int r = 0; r < grey.rows; ++r) {
      for (int c = 0; c < grey.cols; ++c) {
        const bool middle = c >= 40 && c < 80;
        grey.at<float>(r, c) = middle ? 128.0f : texture(random);
        truth.at<float>(r, c) = static_cast<float>(1.0 / inverse(c + 0.5));
        map.depth.at<float>(r, c) = truth.at<float>(r, c);
        if (!middle) map.confidence.at<float>(r, c) = 1;
      }
    }
  }
};

TEST(CompleteDepthMap, FillsATexturelessWallWithItsPlane) {
  ThreeWalls walls;
  walls.map.depth.setTo(7.0f, walls.map.confidence == 0);  // what the match guessed there
  CompleteDepthMap(walls.grey, kRange, walls.map, DepthFusionOptions());
  int completed = 0, right = 0;
  for (int r = 0; r < 90; ++r) {
    for (int c = 41; c < 79; ++c) {
      if (walls.map.provenance.at<uchar>(r, c) != kCompleted) continue;
      ++completed;
      const float t = walls.truth.at<float>(r, c);
      right += std::abs(walls.map.depth.at<float>(r, c) - t) <= 0.005f * t;
      EXPECT_GT(walls.map.confidence.at<float>(r, c), 0.0f);
    }
  }
  EXPECT_EQ(completed, 90 * 38);
  EXPECT_EQ(right, completed);
}

TEST(CompleteDepthMap, LeavesAHoleNoPlaneExplains) {
  ThreeWalls walls;
  // The border of the wall scattered in depth: no plane through it.
  std::mt19937 random(3);
  std::uniform_real_distribution<float> depth(2, 15);
  for (int r = 0; r < 90; ++r) {
    for (int c : {38, 39, 80, 81}) walls.map.depth.at<float>(r, c) = depth(random);
  }
  CompleteDepthMap(walls.grey, kRange, walls.map, DepthFusionOptions());
  EXPECT_EQ(cv::countNonZero(walls.map.provenance == kCompleted), 0);
  EXPECT_EQ(cv::countNonZero(walls.map.confidence(cv::Rect(41, 0, 38, 90))), 0);
}

TEST(CompleteDepthMap, CompletesEachRegionAnEdgeCutsOff) {
  ThreeWalls walls;
  // A dark bar across the middle wall: its edges (rows 39-40 and 49-50)
  // cut the wall into three regions, each with its own border.
  walls.grey(cv::Rect(40, 40, 40, 10)).setTo(30.0f);
  CompleteDepthMap(walls.grey, kRange, walls.map, DepthFusionOptions());
  for (int r : {30, 40, 45, 60}) {
    EXPECT_EQ(walls.map.provenance.at<uchar>(r, 60), kCompleted) << r;
    const float t = walls.truth.at<float>(r, 60);
    EXPECT_NEAR(walls.map.depth.at<float>(r, 60), t, 0.005 * t) << r;
  }
}

// An estimate that the consistency check took the confidence of, still
// marked estimated (a mask gave the map its provenance before the check),
// is a hole like any other.
TEST(FuseAndCompleteDepthMaps, TreatsAnEstimateWithoutConfidenceAsAHole) {
  ThreeWalls walls;
  walls.map.provenance = cv::Mat(walls.grey.size(), CV_8UC1,
                                 cv::Scalar(static_cast<int>(DepthProvenance::kEstimated)));
  std::vector<ReferenceDepth> maps{walls.map};
  const std::vector<DepthView> views{{TwoLayers::At(0, 0), walls.grey, kRange}};
  FuseAndCompleteDepthMaps(views, maps, DepthFusionOptions());
  EXPECT_EQ(cv::countNonZero(maps[0].provenance(cv::Rect(41, 0, 38, 90)) != kCompleted), 0);
}

TEST(FuseAndCompleteDepthMaps, FillsAHoleFromAnotherReferencesSurface) {
  cv::Mat truth_a, truth_b;
  const Camera a = TwoLayers::At(0, 0), b = TwoLayers::At(0.4, 0);
  const ReferenceView view_a = TwoLayers::Render(a, 1, &truth_a);
  const ReferenceView view_b = TwoLayers::Render(b, 2, &truth_b);
  auto grey = [](const cv::Mat& bgr) {
    cv::Mat g, f;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    g.convertTo(f, CV_32F);
    return f;
  };
  const std::vector<DepthView> views{{a, grey(view_a.bgr), {2, 8}}, {b, grey(view_b.bgr), {2, 8}}};
  std::vector<ReferenceDepth> maps(2);
  maps[0] = {TwoLayers::Depth(a), cv::Mat::ones(truth_a.size(), CV_32FC1), {}, {1}, 0};
  maps[1] = {TwoLayers::Depth(b), cv::Mat::ones(truth_b.size(), CV_32FC1), {}, {0}, 0};
  const cv::Rect hole(10, 10, 12, 12);
  maps[0].confidence(hole).setTo(0.0f);
  maps[0].depth(hole).setTo(0.0f);
  DepthFusionOptions options;
  options.complete = false;
  // By default one other reference is not enough to fuse a depth.
  std::vector<ReferenceDepth> alone = {
      {maps[0].depth.clone(), maps[0].confidence.clone(), {}, {1}, 0}, maps[1]};
  FuseAndCompleteDepthMaps(views, alone, options);
  EXPECT_EQ(FillStatsOf(alone[0]).fused, 0);
  options.min_fused_support = 1;
  FuseAndCompleteDepthMaps(views, maps, options);
  for (int r = hole.y; r < hole.y + hole.height; ++r) {
    for (int c = hole.x; c < hole.x + hole.width; ++c) {
      ASSERT_EQ(maps[0].provenance.at<uchar>(r, c), kFused) << r << " " << c;
      const float t = TwoLayers::Depth(a).at<float>(r, c);
      EXPECT_NEAR(maps[0].depth.at<float>(r, c), t, 0.01 * t);
      EXPECT_FLOAT_EQ(maps[0].confidence.at<float>(r, c), options.fused_confidence);
    }
  }
  const DepthFillStats stats = FillStatsOf(maps[0]);
  EXPECT_NEAR(stats.fused, 144.0 / static_cast<double>(truth_a.total()), 1e-9);
  EXPECT_EQ(stats.none, 0);
}

// TwoLayers' square, of one grey, before its wall, textured; a hole over the
// square's inside in the map of the camera at the origin, whose ring of
// pixels around it says the wall on the left, the bottom and half the top,
// the square on the rest (a match that fattened the wall over the square's
// edges): the wall's plane fits most of the hole's border.
struct UniformSquare {
  static constexpr int kLeft = 44, kTop = 28, kSide = 40;  // the square in the first view
  std::vector<DepthView> views;
  std::vector<ReferenceDepth> maps;

  UniformSquare() {
    for (const Camera& camera :
         {TwoLayers::At(0, 0), TwoLayers::At(0.4, 0), TwoLayers::At(0, 0.4)}) {
      cv::Mat grey(camera.height(), camera.width(), CV_32FC1);
      for (int r = 0; r < grey.rows; ++r) {
        for (int c = 0; c < grey.cols; ++c) {
          bool square = false;
          const Eigen::Vector3d p =
              TwoLayers::Hit(camera.RayThrough(Eigen::Vector2d(c + 0.5, r + 0.5)), &square);
          grey.at<float>(r, c) =
              square ? 128.0f
                     : static_cast<float>(128 + 70 * std::sin(9 * p.x()) * std::cos(8 * p.y()));
        }
      }
      views.push_back({camera, grey, {2, 8}});
      maps.push_back({TwoLayers::Depth(camera), cv::Mat::ones(grey.size(), CV_32FC1), {}, {}, 0});
    }
    maps[0].neighbours = {1, 2};
    maps[1].neighbours = maps[2].neighbours = {0};
    const cv::Rect inside(kLeft + 1, kTop + 1, kSide - 2, kSide - 2);
    maps[0].confidence(inside).setTo(0.0f);
    maps[0].depth(inside).setTo(0.0f);
    const int right = kLeft + kSide - 1, bottom = kTop + kSide - 1;
    cv::Mat& depth = maps[0].depth;
    depth(cv::Rect(kLeft, kTop, 1, kSide)).setTo(6.0f);                  // left
    depth(cv::Rect(kLeft, bottom, kSide, 1)).setTo(6.0f);                // bottom
    depth(cv::Rect(kLeft, kTop, kSide / 2, 1)).setTo(6.0f);              // top, left half
    depth(cv::Rect(kLeft + kSide / 2, kTop, kSide / 2, 1)).setTo(3.0f);  // top, right half
    depth(cv::Rect(right, kTop, 1, kSide - 1)).setTo(3.0f);              // right
  }

  // The share of the square's inside completed within 1% of `z`.
  double CompletedAt(float z) const {
    int n = 0;
    for (int r = kTop + 1; r < kTop + kSide - 1; ++r) {
      for (int c = kLeft + 1; c < kLeft + kSide - 1; ++c) {
        n += maps[0].provenance.at<uchar>(r, c) == kCompleted &&
             std::abs(maps[0].depth.at<float>(r, c) - z) <= 0.01f * z;
      }
    }
    return n / static_cast<double>((kSide - 2) * (kSide - 2));
  }
};

TEST(FuseAndCompleteDepthMaps, CompletesAUniformSurfaceWithThePlaneItsNeighboursSeeItOn) {
  DepthFusionOptions options;
  options.fuse = false;  // the other two maps would fuse the square's depth in
  UniformSquare alone;
  // From the image alone the most of the border wins: the wall shows through.
  CompleteDepthMap(alone.views[0].grey, alone.views[0].depth_range, alone.maps[0], options);
  EXPECT_GT(alone.CompletedAt(6.0f), 0.99);
  // The neighbours see the square's edges where its own plane puts them.
  UniformSquare judged;
  FuseAndCompleteDepthMaps(judged.views, judged.maps, options);
  EXPECT_GT(judged.CompletedAt(3.0f), 0.99);
}

TEST(DepthFusionOptionsValidate, NamesTheField) {
  DepthFusionOptions o;
  o.min_fused_support = 9;
  EXPECT_THAT(o.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, "DepthFusionOptions.min_fused_support"));
  o = {};
  o.plane_tolerance = 0;
  EXPECT_THAT(o.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, "DepthFusionOptions.plane_tolerance"));
  EXPECT_TRUE(DepthFusionOptions().Validate().ok());
}

}  // namespace
}  // namespace ibr
