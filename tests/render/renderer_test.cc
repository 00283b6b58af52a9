#include "render/renderer.h"

#include <gtest/gtest.h>

#include "render/metrics.h"
#include "render/synth.h"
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
