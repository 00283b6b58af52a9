#include "render/renderer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "render/metrics.h"
#include "scene/io/depth_io.h"
#include "scene/io/synth.h"
#include "tests/render/scenes.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::IsOk;
using ::ibr::testing::PlaneScene;
using ::ibr::testing::SmallPreset;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TwoLayers;
using ::testing::HasSubstr;

// The texture mapping itself, with the true depth: conventions right, the
// reprojection is sharp (a half-pixel slip or a wrong pose shows here).
TEST(RenderView, OracleDepthReproducesTheTarget) {
  SmallPreset f("corridor");
  EXPECT_GT(f.Quality(f.preset.targets[3].camera, RenderMethod::kOracle), 27.0);
}

TEST(RenderView, DepthSearchBeatsTheCheapEnds) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const double nearest = f.Quality(target, RenderMethod::kNearest);
  const double homography = f.Quality(target, RenderMethod::kHomography);
  const double epipolar = f.Quality(target, RenderMethod::kEpipolar);
  const double sweep = f.Quality(target, RenderMethod::kPlaneSweep);
  EXPECT_GT(epipolar, nearest + 2) << "epipolar " << epipolar << " nearest " << nearest;
  EXPECT_GT(epipolar, homography + 1) << "epipolar " << epipolar << " homography " << homography;
  EXPECT_GT(sweep, homography + 1) << "sweep " << sweep << " homography " << homography;
}

// The references' own true depth maps, warped: as good as the oracle's
// blend, within what the warp's mesh and the occlusion test change; auto
// takes it; without any map `depth` is refused.
TEST(RenderView, DepthWarpsTheReferencesOwnMaps) {
  SmallPreset f("orbit");
  const Camera& target = f.preset.targets[2].camera;
  for (ReferenceView& ref : f.all) {
    RenderSynthView(*f.preset.world, ref.camera, 2, &ref.bgr, &ref.depth);
    ref.confidence = cv::Mat::ones(ref.depth.size(), CV_32FC1);
  }
  const double oracle = f.Quality(target, RenderMethod::kOracle);
  const double depth = f.Quality(target, RenderMethod::kDepth);
  EXPECT_GT(depth, oracle - 1.0) << "depth " << depth << " oracle " << oracle;
  RenderOptions o = f.options;
  auto chosen = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_EQ(chosen->method, RenderMethod::kDepth) << chosen->reason;
  EXPECT_EQ(cv::countNonZero(chosen->depth == 0), 0);  // holes filled, none left
  for (ReferenceView& ref : f.all) ref.depth = ref.confidence = cv::Mat();
  o.method = RenderMethod::kDepth;
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "none of these references has one"));
}

// The depth method on a known two-layer scene: the near square where the
// target sees it, the wall in what the square hides from the best-aligned
// reference (disoccluded: a reference on the other side sees it), and no
// ghost of the square on the wall, which blending every reference at the
// true depth without an occlusion test does leave.
TEST(RenderView, DepthShowsTheNearLayerAndTheDisoccludedFarOneWithoutGhosts) {
  std::vector<ReferenceView> refs;
  uint32_t id = 1;
  for (double x : {0.1, -0.5, 0.7}) {  // best aligned with the target first
    cv::Mat depth;
    refs.push_back(TwoLayers::Render(TwoLayers::At(x, 0), id++, &depth));
    refs.back().depth = depth;
    refs.back().confidence = cv::Mat::ones(depth.size(), CV_32FC1);
  }
  const Camera target = TwoLayers::At(0.2, 0.05);
  cv::Mat true_depth;
  const cv::Mat truth = TwoLayers::Render(target, 9, &true_depth).bgr;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  auto result = RenderView(target, refs, o);
  ASSERT_THAT(result.status(), IsOk());
  // The wall that the square hides from the reference at x = -0.5 (the
  // square's shadow seen from there, cast onto the wall) but the target sees.
  const Camera& hiding = refs[1].camera;
  cv::Mat disoccluded = cv::Mat::zeros(true_depth.size(), CV_8UC1);
  cv::Mat near = true_depth < 4.0f;
  for (int r = 0; r < true_depth.rows; ++r) {
    for (int c = 0; c < true_depth.cols; ++c) {
      if (true_depth.at<float>(r, c) < 4.0f) continue;
      const Eigen::Vector3d wall = target.WorldFromImg(Eigen::Vector2d(c + 0.5, r + 0.5), 6.0);
      bool square = false;
      TwoLayers::Hit({hiding.Center(), (wall - hiding.Center()).normalized()}, &square);
      // Away from the edges, where resampling blurs the two layers.
      if (square && c > 2 && r > 2 && c < true_depth.cols - 3 && r < true_depth.rows - 3) {
        disoccluded.at<uint8_t>(r, c) = 255;
      }
    }
  }
  cv::erode(near, near, cv::Mat::ones(5, 5, CV_8UC1));
  cv::erode(disoccluded, disoccluded, cv::Mat::ones(3, 3, CV_8UC1));
  ASSERT_GT(cv::countNonZero(disoccluded), 100);
  ASSERT_GT(cv::countNonZero(near), 1000);
  // The depth is the right layer's on both.
  int right_layer = 0;
  for (int r = 0; r < true_depth.rows; ++r) {
    for (int c = 0; c < true_depth.cols; ++c) {
      if (!near.at<uint8_t>(r, c) && !disoccluded.at<uint8_t>(r, c)) continue;
      right_layer += std::abs(result->depth.at<float>(r, c) - true_depth.at<float>(r, c)) < 0.01f;
    }
  }
  EXPECT_EQ(right_layer, cv::countNonZero(near) + cv::countNonZero(disoccluded));
  const double on_near = Psnr(result->bgr, truth, near);
  const double on_disoccluded = Psnr(result->bgr, truth, disoccluded);
  EXPECT_GT(on_near, 30) << on_near;
  EXPECT_GT(on_disoccluded, 30) << on_disoccluded;
  // Without the references' own depth to say what each sees, the square's
  // colour ghosts onto the disoccluded wall.
  o.method = RenderMethod::kOracle;
  o.oracle_depth = true_depth;
  std::vector<ReferenceView> plain = refs;
  for (ReferenceView& ref : plain) ref.depth = ref.confidence = cv::Mat();
  auto ghosted = RenderView(target, plain, o);
  ASSERT_THAT(ghosted.status(), IsOk());
  EXPECT_GT(on_disoccluded, Psnr(ghosted->bgr, truth, disoccluded) + 3);
}

// At 320x240 and RenderOptions::depth_scale 2 the depth method rasterises
// the maps at half the size: each 2x2 cell of the view takes one
// depth, the right layer away from the square's edges, and the picture
// there is the full size one's.
TEST(RenderView, DepthRasterisedAtHalfSizeKeepsEachLayer) {
  auto at = [](double x, double y) {
    Rigid3d pose;
    pose.translation = Eigen::Vector3d(-x, -y, 0);
    return Camera(Intrinsics{250, 250, 160, 120, 320, 240}, pose);
  };
  std::vector<ReferenceView> refs;
  uint32_t id = 1;
  for (double x : {0.1, -0.3, 0.4}) {
    cv::Mat depth;
    refs.push_back(TwoLayers::Render(at(x, 0), id++, &depth));
    refs.back().depth = depth;
    refs.back().confidence = cv::Mat::ones(depth.size(), CV_32FC1);
  }
  const Camera target = at(0.15, 0.05);
  cv::Mat true_depth;
  const cv::Mat truth = TwoLayers::Render(target, 9, &true_depth).bgr;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  o.depth_scale = 2;
  auto half = RenderView(target, refs, o);
  o.depth_scale = 1;
  auto full = RenderView(target, refs, o);
  ASSERT_THAT(half.status(), IsOk());
  ASSERT_THAT(full.status(), IsOk());
  // Away from the square's edge: the truth's layer the same 3 px around.
  cv::Mat lo, hi, inside;
  cv::erode(true_depth, lo, cv::Mat::ones(7, 7, CV_8UC1));
  cv::dilate(true_depth, hi, cv::Mat::ones(7, 7, CV_8UC1));
  inside = (hi - lo) < 0.1f;
  int cells_split = 0, off_layer = 0;
  for (int r = 0; r < 240; ++r) {
    for (int c = 0; c < 320; ++c) {
      const float d = half->depth.at<float>(r, c);
      cells_split += d != half->depth.at<float>(r & ~1, c & ~1);
      const float t = true_depth.at<float>(r, c);
      off_layer += inside.at<uchar>(r, c) && std::abs(d - t) > 0.01f * t;
    }
  }
  EXPECT_EQ(cells_split, 0);
  EXPECT_GT(cv::countNonZero(inside), 60000);
  EXPECT_EQ(off_layer, 0);
  EXPECT_NEAR(half->filled, full->filled, 0.01);
  // What it costs is at the edges, where a cell straddles both layers: about
  // 1 dB over the whole view here, where the square's edge is sharp and of
  // high contrast all round (0.1 dB on the built-in scenes).
  EXPECT_NEAR(Psnr(half->bgr, truth, inside), Psnr(full->bgr, truth, inside), 0.2);
  EXPECT_GT(Psnr(half->bgr, truth), Psnr(full->bgr, truth) - 1.5);
}

// Two used references left of a target and a spare one right of it, with
// their true depth: the right of the target's view is outside the used ones,
// and the spare one sees part of it.
struct SpareOnTheRight {
  std::vector<ReferenceView> refs;
  Camera target;
  SpareOnTheRight() {
    uint32_t id = 1;
    for (double x : {-0.4, -0.6, 0.9}) {
      cv::Mat depth;
      refs.push_back(TwoLayers::Render(TwoLayers::At(x, 0), id++, &depth));
      refs.back().depth = depth;
      refs.back().confidence = cv::Mat::ones(depth.size(), CV_32FC1);
    }
    Rigid3d pose;  // at x = 0.3, turned a little to the right
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-0.25, Eigen::Vector3d::UnitY()));
    pose.translation = -(pose.rotation * Eigen::Vector3d(0.3, 0, 0));
    target = Camera(Intrinsics{100, 100, 64, 48, 128, 96}, pose);
  }
};

// What the references used do not see comes from the spare references given
// after them, and what none sees takes the colour around it: no black pixel,
// no pixel without depth.
TEST(RenderView, DepthLeavesNoHoleBlack) {
  const SpareOnTheRight scene;
  const std::vector<ReferenceView>& refs = scene.refs;
  const Camera& target = scene.target;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  o.refs = 2;
  auto used_only = RenderView(target, {refs[0], refs[1]}, o);
  auto with_spare = RenderView(target, refs, o);
  ASSERT_THAT(used_only.status(), IsOk());
  ASSERT_THAT(with_spare.status(), IsOk());
  // The spare reference covers what the used ones miss.
  EXPECT_GT(cv::countNonZero(with_spare->coverage), cv::countNonZero(used_only->coverage) + 200);
  for (const RenderResult* result : {&*used_only, &*with_spare}) {
    EXPECT_LT(cv::countNonZero(result->coverage), static_cast<int>(result->coverage.total()));
    EXPECT_EQ(cv::countNonZero(result->depth <= 0), 0);
    cv::Mat grey;
    cv::cvtColor(result->bgr, grey, cv::COLOR_BGR2GRAY);
    EXPECT_EQ(cv::countNonZero(grey == 0), 0);
  }
}

// A view at a reference is seen whole; one past every reference sees what
// none of them saw and says how much (RenderResult::filled); a surface that a
// reference only completed counts as filled, not seen.
TEST(RenderView, DepthReportsTheShareFilledRatherThanSeen) {
  std::vector<ReferenceView> refs;
  uint32_t id = 1;
  for (double x : {0.0, 0.3}) {
    cv::Mat depth;
    refs.push_back(TwoLayers::Render(TwoLayers::At(x, 0), id++, &depth));
    refs.back().depth = depth;
    refs.back().confidence = cv::Mat::ones(depth.size(), CV_32FC1);
  }
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  auto at = RenderView(refs[0].camera, refs, o);
  ASSERT_THAT(at.status(), IsOk());
  EXPECT_LT(at->filled, 0.01);
  auto past = RenderView(TwoLayers::At(1.5, 0.5), refs, o);
  ASSERT_THAT(past.status(), IsOk());
  EXPECT_GT(past->filled, 0.05);
  EXPECT_LT(past->filled, 1.0);
  for (ReferenceView& ref : refs) {
    ref.provenance = cv::Mat(ref.depth.size(), CV_8UC1,
                             cv::Scalar(static_cast<int>(DepthProvenance::kCompleted)));
  }
  auto completed = RenderView(refs[0].camera, refs, o);
  ASSERT_THAT(completed.status(), IsOk());
  EXPECT_GT(completed->filled, 0.99);
  EXPECT_EQ(cv::countNonZero(completed->depth <= 0), 0);  // still drawn, from the completed maps
}

// The spare references' pass blends only where the used ones see nothing (a
// mask of the view); there too the row-wise default blend (on a CPU with
// AVX2, its sums 8 columns at a time) gives what the per-pixel one gives.
TEST(RenderView, DepthSparePassBlendsAsThePerPixelOne) {
  const SpareOnTheRight scene;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.method = RenderMethod::kDepth;
  o.refs = 2;
  auto by_row = RenderView(scene.target, scene.refs, o);
  o.blend_nearest = 100;  // every reference the same weights, per pixel
  auto by_pixel = RenderView(scene.target, scene.refs, o);
  auto used_only = RenderView(scene.target, {scene.refs[0], scene.refs[1]}, o);
  ASSERT_THAT(by_row.status(), IsOk());
  ASSERT_THAT(by_pixel.status(), IsOk());
  ASSERT_THAT(used_only.status(), IsOk());
  EXPECT_GT(cv::countNonZero(by_pixel->coverage), cv::countNonZero(used_only->coverage) + 200);
  EXPECT_EQ(cv::countNonZero(by_row->coverage != by_pixel->coverage), 0);
  cv::Mat difference;
  cv::absdiff(by_row->bgr, by_pixel->bgr, difference);
  double worst = 0;
  cv::minMaxLoc(difference.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1);  // float rounding of one sample's weight, nothing more
}

// The oracle given more references than it blends does as the depth method
// does with them: the true depth, the first `refs` blended with each one's
// occlusion test by its own depth, the spare ones only where those see
// nothing, the rest the colour around it: the floor of the depth method's
// own blend.
TEST(RenderView, OracleWithSpareReferencesBlendsAsTheDepthMethodDoes) {
  const SpareOnTheRight scene;
  const std::vector<ReferenceView>& refs = scene.refs;
  const Camera& target = scene.target;
  cv::Mat true_depth;
  const cv::Mat truth = TwoLayers::Render(target, 9, &true_depth).bgr;
  RenderOptions o;
  o.depth_range = {2, 10};
  o.refs = 2;
  o.method = RenderMethod::kOracle;
  o.oracle_depth = true_depth;
  auto used_only = RenderView(target, {refs[0], refs[1]}, o);
  auto oracle = RenderView(target, refs, o);
  o.refs = 3;  // all three blended everywhere
  auto all = RenderView(target, refs, o);
  ASSERT_THAT(used_only.status(), IsOk());
  ASSERT_THAT(oracle.status(), IsOk());
  ASSERT_THAT(all.status(), IsOk());
  // The spare reference covers what the used ones miss, and no pixel that
  // none sees is left black.
  EXPECT_GT(cv::countNonZero(oracle->coverage), cv::countNonZero(used_only->coverage) + 200);
  cv::Mat grey;
  cv::cvtColor(oracle->bgr, grey, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(grey == 0), 0);
  cv::Mat covered = oracle->coverage.clone();
  cv::erode(covered, covered, cv::Mat::ones(5, 5, CV_8UC1));
  EXPECT_GT(Psnr(oracle->bgr, truth, covered), 28);
  // Blending all three everywhere is another blend.
  EXPECT_GT(cv::norm(all->bgr, oracle->bgr, cv::NORM_L1), 0);
}

TEST(RenderView, AutoReturnsACoincidentReferenceAsItIs) {
  SmallPreset f("corridor");
  const NamedCamera& target = f.preset.targets.back();  // coincides with reference 8
  auto result = RenderView(target.camera, f.Select(target.camera, 3), f.options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kNearest);
  // Named as the user knows it: by its file, not its manifest id.
  EXPECT_THAT(result->reason, HasSubstr("coincides with reference ref_008.png"));
  EXPECT_TRUE(
      std::isinf(Psnr(result->bgr, f.Truth(target.camera))));  // costs no accuracy: it is exact
}

// A pure-rotation set takes the homography, no depth search, and loses
// nothing to the oracle by it.
TEST(RenderView, AutoTakesTheHomographyForPureRotation) {
  SmallPreset f("rotation");
  const Camera& target = f.preset.targets[2].camera;
  RenderOptions o = f.options;
  auto result = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kHomography);
  EXPECT_THAT(result->reason, HasSubstr("pure rotation"));
  const double homography = f.Quality(target, RenderMethod::kHomography);
  const double oracle = f.Quality(target, RenderMethod::kOracle);
  EXPECT_NEAR(homography, oracle, 0.5);
}

// Auto and the depth search on `scene`, into `automatic` and `epipolar`:
// auto takes a homography, saying `why`, sharp and no worse than the search.
void ExpectAutoTakesAHomography(const PlaneScene& scene, const std::string& why,
                                RenderResult* automatic, RenderResult* epipolar) {
  auto by_auto = scene.Render(RenderMethod::kAuto);
  auto by_search = scene.Render(RenderMethod::kEpipolar);
  ASSERT_TRUE(by_auto.ok() && by_search.ok());
  *automatic = *std::move(by_auto);
  *epipolar = *std::move(by_search);
  EXPECT_EQ(automatic->method, RenderMethod::kHomography);
  EXPECT_THAT(automatic->reason, HasSubstr(why));
  EXPECT_GE(scene.Quality(*automatic), scene.Quality(*epipolar) - 0.1);
  EXPECT_GT(scene.Quality(*automatic), 30.0);
}

// A view of one plane takes the plane's homography, no dense search, and loses
// nothing by it; the mesh itself never splits a cell on a plane.
TEST(RenderView, AutoTakesThePlaneForASinglePlane) {
  const PlaneScene scene(0.5, 6.0);
  RenderResult automatic, epipolar;
  ASSERT_NO_FATAL_FAILURE(ExpectAutoTakesAHomography(scene, "one plane", &automatic, &epipolar));
  EXPECT_EQ(epipolar.mesh.refined, 0);
  // The fronto-parallel plane at the mean depth is not that plane.
  auto fronto = scene.Render(RenderMethod::kHomography);
  ASSERT_TRUE(fronto.ok());
  EXPECT_GT(scene.Quality(automatic), scene.Quality(*fronto) + 5);
}

// A scene far beyond the baseline: depth moves nothing by half a pixel, so the
// homography is exact and the search is skipped.
TEST(RenderView, AutoTakesTheHomographyBeyondTheBaseline) {
  const PlaneScene scene(0.0005, 6.0);
  RenderResult automatic, epipolar;
  ExpectAutoTakesAHomography(scene, "half a pixel", &automatic, &epipolar);
}

// A scene of many depths is not mistaken for a plane.
TEST(RenderView, AutoSearchesDepthWhereTheSceneHasMany) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  auto result = RenderView(target, f.Select(target, 3), f.options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kEpipolar);
  EXPECT_GT(result->mesh.coarse, 0);
}

// Textureless vertices take their depth from their neighbours, unsearched, at
// no cost in accuracy.
TEST(RenderView, TexturelessVerticesSkipTheSearchAtNoCost) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const cv::Mat truth = f.Truth(target);
  RenderOptions o = f.OptionsFor(RenderMethod::kEpipolar);
  auto skipping = RenderView(target, f.Select(target, 3), o);
  o.textureless_std = 0;
  auto searching = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(skipping.ok() && searching.ok());
  EXPECT_GT(skipping->mesh.textureless, 0);
  EXPECT_EQ(searching->mesh.textureless, 0);
  EXPECT_GE(Psnr(skipping->bgr, truth, skipping->coverage),
            Psnr(searching->bgr, truth, searching->coverage) - 0.2);
}

// Refining only where depth jumps searches a fraction of the vertices of the
// uniform fine mesh and matches its accuracy.
TEST(RenderView, RefinementWhereDepthJumpsMatchesTheUniformMesh) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const cv::Mat truth = f.Truth(target);
  RenderOptions o = f.OptionsFor(RenderMethod::kEpipolar);
  o.mesh_step = 16;
  o.min_step = 4;
  auto adaptive = RenderView(target, f.Select(target, 3), o);
  o.mesh_step = 4;
  auto uniform = RenderView(target, f.Select(target, 3), o);
  ASSERT_TRUE(adaptive.ok() && uniform.ok());
  EXPECT_GT(adaptive->mesh.refined, 0);
  EXPECT_GT(adaptive->mesh.interpolated, 0);
  EXPECT_EQ(uniform->mesh.refined + uniform->mesh.interpolated, 0);
  EXPECT_LT(adaptive->mesh.coarse + adaptive->mesh.refined, uniform->mesh.coarse);
  EXPECT_GE(Psnr(adaptive->bgr, truth, adaptive->coverage),
            Psnr(uniform->bgr, truth, uniform->coverage) - 0.3);
}

// Every matching cost finds depth better than the cheap ends; the ones that
// need a patch refuse a single tap.
TEST(RenderView, EveryMatchingCostWorks) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const double nearest = f.Quality(target, RenderMethod::kNearest);
  for (auto cost : {RenderOptions::MatchCost::kSad, RenderOptions::MatchCost::kZncc,
                    RenderOptions::MatchCost::kCensus}) {
    f.options.match_cost = cost;
    EXPECT_GT(f.Quality(target, RenderMethod::kEpipolar), nearest + 2) << MatchCostName(cost);
    f.options.patch_radius = 0;
    f.options.method = RenderMethod::kEpipolar;
    if (cost != RenderOptions::MatchCost::kSad) {
      EXPECT_THAT(RenderView(target, f.Select(target, 3), f.options).status(),
                  StatusIs(absl::StatusCode::kInvalidArgument, "RenderOptions.patch_radius"));
    }
    f.options = SmallPreset("corridor").options;
  }
}

TEST(RenderView, NoOverlapIsAClearError) {
  SmallPreset f("corridor");
  // Turned around: every reference is behind the target.
  Camera away = f.preset.targets[3].camera;
  Rigid3d turn;
  turn.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  away = Camera(away.intrinsics(), turn * away.cam_from_world());
  RenderOptions o = f.options;
  for (RenderMethod method :
       {RenderMethod::kEpipolar, RenderMethod::kPlaneSweep, RenderMethod::kHomography}) {
    o.method = method;
    EXPECT_THAT(RenderView(away, f.Select(away, 3), o).status(),
                StatusIs(absl::StatusCode::kFailedPrecondition, "no reference sees"))
        << RenderMethodName(method);
  }
}

TEST(RenderView, RejectsBadInput) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  RenderOptions o = f.OptionsFor(RenderMethod::kEpipolar);
  EXPECT_THAT(RenderView(target, f.Select(target, 1), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs at least 2"));
  EXPECT_THAT(RenderView(target, {}, o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no reference"));
  o.depth_range = {5, 1};
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "RenderOptions.depth_range"));
  o = f.options;
  o.method = RenderMethod::kOracle;
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "RenderOptions.oracle_depth"));
  o.oracle_depth = cv::Mat(60, 80, CV_32FC1, cv::Scalar(5));
  EXPECT_THAT(
      RenderView(target, f.Select(target, 3), o).status(),
      StatusIs(absl::StatusCode::kInvalidArgument,
               "RenderOptions.oracle_depth: must be the target's size, 160x120 (got 80x60)"));
  std::vector<ReferenceView> refs = f.Select(target, 3);
  refs[2].mesh_depth = cv::Mat(60, 80, CV_32FC1, cv::Scalar(5));
  EXPECT_THAT(RenderView(target, refs, f.options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "depth map, confidence or mesh depth is not a CV_32FC1 image of its size"));
  refs[2].mesh_depth = cv::Mat();
  refs[1].bgr = refs[1].bgr(cv::Rect(0, 0, 80, 60)).clone();
  o = f.options;
  EXPECT_THAT(
      RenderView(target, refs, o).status(),
      StatusIs(absl::StatusCode::kInvalidArgument, "not a CV_8UC3 image of its camera's size"));
}

TEST(SelectReferences, PrefersTheReferencesLookingAtWhatTheTargetSees) {
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;  // behind reference 7 (x = -0.25)
  std::vector<Camera> cameras;
  for (const ReferenceView& v : f.all) cameras.push_back(v.camera);
  const auto chosen = SelectReferences(target, cameras, 3, 6.0);
  ASSERT_EQ(chosen.size(), 3u);
  EXPECT_EQ(chosen[0], 7u);
  for (size_t i : chosen) EXPECT_LE(std::abs(static_cast<int>(i) - 7), 1);
}

}  // namespace
}  // namespace ibr
