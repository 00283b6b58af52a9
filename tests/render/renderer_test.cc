#include "render/renderer.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "render/metrics.h"
#include "scene/io/synth.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;
using ::testing::HasSubstr;

// A preset at a small size, its references rendered, and a target's ground truth.
struct Fixture {
  SynthPreset preset;
  std::vector<ReferenceView> all;
  RenderOptions options;

  explicit Fixture(const std::string& name) : preset(*MakeSynthPreset(name, 160, 120)) {
    for (size_t i = 0; i < preset.references.size(); ++i) {
      ReferenceView view{ImageId(static_cast<uint32_t>(i + 1)), preset.references[i].camera, {}};
      RenderSynthView(*preset.world, view.camera, 2, &view.bgr, nullptr);
      all.push_back(view);
    }
    options.depth_range = {1.0, 30.0};
  }
  std::vector<ReferenceView> Select(const Camera& target, int k) const {
    std::vector<Camera> cameras;
    for (const ReferenceView& v : all) cameras.push_back(v.camera);
    std::vector<ReferenceView> refs;
    for (size_t i : SelectReferences(target, cameras, k, 6.0)) refs.push_back(all[i]);
    return refs;
  }
  // PSNR over the covered pixels, and the truth's depth.
  double Quality(const Camera& target, RenderMethod method, int k = 3) {
    cv::Mat truth, depth;
    RenderSynthView(*preset.world, target, 2, &truth, &depth);
    RenderOptions o = options;
    o.method = method;
    o.oracle_depth = depth;
    auto result = RenderView(target, Select(target, k), o);
    EXPECT_TRUE(result.ok()) << result.status();
    if (!result.ok()) return 0;
    EXPECT_GT(Coverage(result->coverage), 0.5);
    return Psnr(result->bgr, truth, result->coverage);
  }
};

// A slanted textured plane seen by cameras on a line (all looking along +z):
// references at x = -b, 0, b and a target between them, with a narrower field
// of view so that every reference sees all of it. Ray-cast exactly, 2x2
// supersampled; `distance` is the plane's depth on the optical axis.
struct PlaneScene {
  std::vector<ReferenceView> refs;
  Camera target;
  cv::Mat truth;
  Eigen::Vector3d point, normal;

  PlaneScene(double baseline, double distance)
      : point(0, 0, distance), normal(Eigen::Vector3d(0.3, -0.2, -1).normalized()) {
    const Intrinsics wide{120, 120, 80, 60, 160, 120}, narrow{200, 200, 80, 60, 160, 120};
    auto at = [](double x, double y, const Intrinsics& k) {
      Rigid3d cam_from_world;
      cam_from_world.translation = -Eigen::Vector3d(x, y, 0);
      return Camera(k, cam_from_world);
    };
    uint32_t id = 1;
    for (double x : {-baseline, 0.0, baseline}) {
      refs.push_back({ImageId(id++), at(x, 0, wide), Render(at(x, 0, wide))});
    }
    target = at(0.45 * baseline, 0.2 * baseline, narrow);
    truth = Render(target);
  }
  cv::Mat Render(const Camera& camera) const {
    cv::Mat bgr(camera.height(), camera.width(), CV_8UC3);
    const Eigen::Vector3d u = normal.cross(Eigen::Vector3d::UnitY()).normalized();
    const Eigen::Vector3d v = normal.cross(u);
    for (int r = 0; r < bgr.rows; ++r) {
      for (int c = 0; c < bgr.cols; ++c) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (double dy : {0.25, 0.75}) {
          for (double dx : {0.25, 0.75}) {
            const Ray ray = camera.RayThrough(Eigen::Vector2d(c + dx, r + dy));
            const double t = (point - ray.origin).dot(normal) / ray.direction.dot(normal);
            const Eigen::Vector3d q = ray.origin + t * ray.direction - point;
            const double a = 2 * q.dot(u), b = 2 * q.dot(v);  // wavelengths 8-30 px
            const double g = 40 * std::sin(7.1 * a + 2 * std::sin(3.3 * b)) +
                             30 * std::sin(5.3 * b + 1.7 * std::sin(4.1 * a)) +
                             20 * std::sin(13 * a + 11 * b);
            sum += Eigen::Vector3d(128 + g, 128 + 0.8 * g + 20 * std::sin(2 * a), 128 - 0.6 * g);
          }
        }
        bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(sum.x() / 4),
                                            cv::saturate_cast<uchar>(sum.y() / 4),
                                            cv::saturate_cast<uchar>(sum.z() / 4));
      }
    }
    return bgr;
  }
  absl::StatusOr<RenderResult> Render(RenderMethod method, RenderOptions o = {}) const {
    o.method = method;
    o.depth_range = {2, 30};
    return RenderView(target, refs, o);
  }
  double Quality(const RenderResult& result) const {
    return Psnr(result.bgr, truth, result.coverage);
  }
};

// The texture mapping itself, with the true depth: conventions right, the
// reprojection is sharp (a half-pixel slip or a wrong pose shows here).
TEST(RenderView, OracleDepthReproducesTheTarget) {
  Fixture f("corridor");
  EXPECT_GT(f.Quality(f.preset.targets[3].camera, RenderMethod::kOracle), 27.0);
}

TEST(RenderView, DepthSearchBeatsTheCheapEnds) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  const double nearest = f.Quality(target, RenderMethod::kNearest);
  const double homography = f.Quality(target, RenderMethod::kHomography);
  const double epipolar = f.Quality(target, RenderMethod::kEpipolar);
  const double sweep = f.Quality(target, RenderMethod::kPlaneSweep);
  EXPECT_GT(epipolar, nearest + 2) << "epipolar " << epipolar << " nearest " << nearest;
  EXPECT_GT(epipolar, homography + 1) << "epipolar " << epipolar << " homography " << homography;
  EXPECT_GT(sweep, homography + 1) << "sweep " << sweep << " homography " << homography;
}

TEST(RenderView, AutoReturnsACoincidentReferenceAsItIs) {
  Fixture f("corridor");
  const NamedCamera& target = f.preset.targets.back();  // coincides with reference 8
  auto result = RenderView(target.camera, f.Select(target.camera, 3), f.options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kNearest);
  EXPECT_THAT(result->reason, HasSubstr("coincides with reference"));
  cv::Mat truth;
  RenderSynthView(*f.preset.world, target.camera, 2, &truth, nullptr);
  EXPECT_TRUE(std::isinf(Psnr(result->bgr, truth)));  // costs no accuracy: it is exact
}

// A pure-rotation set takes the homography, no depth search, and loses
// nothing to the oracle by it.
TEST(RenderView, AutoTakesTheHomographyForPureRotation) {
  Fixture f("rotation");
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

// A view of one plane takes the plane's homography, no dense search, and loses
// nothing by it; the mesh itself never splits a cell on a plane.
TEST(RenderView, AutoTakesThePlaneForASinglePlane) {
  const PlaneScene scene(0.5, 6.0);
  auto automatic = scene.Render(RenderMethod::kAuto);
  auto epipolar = scene.Render(RenderMethod::kEpipolar);
  ASSERT_TRUE(automatic.ok() && epipolar.ok());
  EXPECT_EQ(automatic->method, RenderMethod::kHomography);
  EXPECT_THAT(automatic->reason, HasSubstr("one plane"));
  EXPECT_EQ(epipolar->mesh.refined, 0);
  EXPECT_GE(scene.Quality(*automatic), scene.Quality(*epipolar) - 0.1);
  EXPECT_GT(scene.Quality(*automatic), 30.0);
  // The fronto-parallel plane at the mean depth is not that plane.
  auto fronto = scene.Render(RenderMethod::kHomography);
  ASSERT_TRUE(fronto.ok());
  EXPECT_GT(scene.Quality(*automatic), scene.Quality(*fronto) + 5);
}

// A scene far beyond the baseline: depth moves nothing by half a pixel, so the
// homography is exact and the search is skipped.
TEST(RenderView, AutoTakesTheHomographyBeyondTheBaseline) {
  const PlaneScene scene(0.0005, 6.0);
  auto automatic = scene.Render(RenderMethod::kAuto);
  auto epipolar = scene.Render(RenderMethod::kEpipolar);
  ASSERT_TRUE(automatic.ok() && epipolar.ok());
  EXPECT_EQ(automatic->method, RenderMethod::kHomography);
  EXPECT_THAT(automatic->reason, HasSubstr("half a pixel"));
  EXPECT_GE(scene.Quality(*automatic), scene.Quality(*epipolar) - 0.1);
  EXPECT_GT(scene.Quality(*automatic), 30.0);
}

// A scene of many depths is not mistaken for a plane.
TEST(RenderView, AutoSearchesDepthWhereTheSceneHasMany) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  auto result = RenderView(target, f.Select(target, 3), f.options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->method, RenderMethod::kEpipolar);
  EXPECT_GT(result->mesh.coarse, 0);
}

// Textureless vertices take their depth from their neighbours, unsearched, at
// no cost in accuracy.
TEST(RenderView, TexturelessVerticesSkipTheSearchAtNoCost) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth;
  RenderSynthView(*f.preset.world, target, 2, &truth, nullptr);
  RenderOptions o = f.options;
  o.method = RenderMethod::kEpipolar;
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
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth;
  RenderSynthView(*f.preset.world, target, 2, &truth, nullptr);
  RenderOptions o = f.options;
  o.method = RenderMethod::kEpipolar;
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

// With the true depth, the occlusion test drops the references that do not see
// a pixel: fewer pixels covered, and the ghosts gone from those that are.
TEST(BlendWithDepth, OcclusionTestRemovesGhosts) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[2].camera;  // sees past the left wall's end
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  const std::vector<ReferenceView> refs = f.Select(target, 3);
  cv::Mat plain, plain_coverage, tested, tested_coverage;
  RenderOptions o;
  o.consistency = 0;  // its own test below
  BlendWithDepth(target, refs, depth, o, &plain, &plain_coverage);
  o.occlusion = true;
  BlendWithDepth(target, refs, depth, o, &tested, &tested_coverage);
  EXPECT_LE(Coverage(tested_coverage), Coverage(plain_coverage));
  EXPECT_GT(Psnr(tested, truth, tested_coverage), Psnr(plain, truth, plain_coverage) + 1);
}

// A reference that disagrees with the best-aligned one loses its weight: here
// one whose colours are inverted, which a plain blend lets through.
TEST(BlendWithDepth, ConsistencyWeightingSuppressesADisagreeingReference) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  std::vector<ReferenceView> refs = f.Select(target, 3);
  refs.back().bgr = cv::Scalar(255, 255, 255) - refs.back().bgr;
  RenderOptions o;
  auto quality = [&](double consistency) {
    o.consistency = consistency;
    cv::Mat bgr, coverage;
    BlendWithDepth(target, refs, depth, o, &bgr, &coverage);
    return Psnr(bgr, truth, coverage);
  };
  EXPECT_GT(quality(10), quality(0) + 3);
}

// References past the eighth count like the first ones: eight that see
// nothing of what the target sees, then two that do, blend as the two alone,
// with the occlusion test and the consistency weighting too.
TEST(BlendWithDepth, UsesReferencesPastTheEighth) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  const std::vector<ReferenceView> seeing = f.Select(target, 2);
  Rigid3d ahead;  // 1 km ahead of the reference: every point the target sees is behind it
  ahead.translation = Eigen::Vector3d(0, 0, -1e3);
  std::vector<ReferenceView> refs(8, seeing[0]);
  for (ReferenceView& blind : refs) {
    blind.camera = Camera(blind.camera.intrinsics(), ahead * blind.camera.cam_from_world());
  }
  refs.insert(refs.end(), seeing.begin(), seeing.end());
  RenderOptions plain, occluding, consistent;
  occluding.occlusion = true;
  consistent.consistency = 10;
  for (const RenderOptions& o : {plain, occluding, consistent}) {
    cv::Mat ten, ten_coverage, two, two_coverage;
    BlendWithDepth(target, refs, depth, o, &ten, &ten_coverage);
    BlendWithDepth(target, seeing, depth, o, &two, &two_coverage);
    EXPECT_GT(Coverage(two_coverage), 0.5);
    EXPECT_EQ(cv::norm(ten, two, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(ten_coverage, two_coverage, cv::NORM_INF), 0);
  }
}

// Every matching cost finds depth better than the cheap ends; the ones that
// need a patch refuse a single tap.
TEST(RenderView, EveryMatchingCostWorks) {
  Fixture f("corridor");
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
                  StatusIs(absl::StatusCode::kInvalidArgument, "patch radius"));
    }
    f.options = Fixture("corridor").options;
  }
}

TEST(RenderView, NoOverlapIsAClearError) {
  Fixture f("corridor");
  // Turned around: every reference is behind the target.
  Camera away = f.preset.targets[3].camera;
  Rigid3d turn;
  turn.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()));
  away = Camera(away.intrinsics(), turn * away.cam_from_world());
  RenderOptions o = f.options;
  for (RenderMethod method : {RenderMethod::kEpipolar, RenderMethod::kPlaneSweep,
                              RenderMethod::kHomography}) {
    o.method = method;
    EXPECT_THAT(RenderView(away, f.Select(away, 3), o).status(),
                StatusIs(absl::StatusCode::kFailedPrecondition, "no reference sees"))
        << RenderMethodName(method);
  }
}

TEST(RenderView, RejectsBadInput) {
  Fixture f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  RenderOptions o = f.options;
  o.method = RenderMethod::kEpipolar;
  EXPECT_THAT(RenderView(target, f.Select(target, 1), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "needs at least 2"));
  EXPECT_THAT(RenderView(target, {}, o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no reference"));
  o.depth_range = {5, 1};
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "depth range"));
  o = f.options;
  o.method = RenderMethod::kOracle;
  EXPECT_THAT(RenderView(target, f.Select(target, 3), o).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "oracle needs"));
}

TEST(SelectReferences, PrefersTheReferencesLookingAtWhatTheTargetSees) {
  Fixture f("corridor");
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
