#include "render/render_options.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::IsOk;
using ::ibr::testing::StatusIs;

TEST(RenderOptionsValidate, TheDefaultsAndEveryRulesBoundaryAreValid) {
  EXPECT_THAT(RenderOptions().Validate(), IsOk());
  RenderOptions o;
  o.refs = 1;
  o.mesh_step = o.min_step = 1;
  o.depth_samples = o.refine_samples = 2;
  o.jump_px = 0;
  o.patch_radius = 0;
  o.textureless_std = 0;
  o.smoothness = 0;
  o.planes = 2;
  o.window = 1;
  o.consistency = 0;
  o.plane_depth = 0;
  EXPECT_THAT(o.Validate(), IsOk());
  for (int radius : {1, 3}) {
    for (auto cost : {RenderOptions::MatchCost::kZncc, RenderOptions::MatchCost::kCensus}) {
      o.patch_radius = radius;
      o.match_cost = cost;
      EXPECT_THAT(o.Validate(), IsOk()) << MatchCostName(cost) << " radius " << radius;
    }
  }
  o = RenderOptions();
  o.method = RenderMethod::kOracle;
  o.oracle_depth = cv::Mat(2, 2, CV_32FC1, cv::Scalar(1));
  EXPECT_THAT(o.Validate(), IsOk());
}

// Each rule broken alone is refused, the message naming the field, the rule
// and the value.
TEST(RenderOptionsValidate, RefusesEveryBrokenRuleNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<std::pair<std::function<void(RenderOptions&)>, std::string>> cases = {
      {[](RenderOptions& o) { o.refs = 0; }, "RenderOptions.refs: must be >= 1 (got 0)"},
      {[](RenderOptions& o) {
         o.depth_range = {0, 10};
       },
       "RenderOptions.depth_range: must be 0 < near < far < infinity (got near 0, far 10)"},
      {[](RenderOptions& o) {
         o.depth_range = {5, 1};
       },
       "RenderOptions.depth_range: must be 0 < near < far < infinity (got near 5, far 1)"},
      {[](RenderOptions& o) {
         o.depth_range = {5, 5};
       },
       "RenderOptions.depth_range"},
      {[&](RenderOptions& o) {
         o.depth_range = {1, inf};
       },
       "RenderOptions.depth_range"},
      {[&](RenderOptions& o) {
         o.depth_range = {nan, 10};
       },
       "RenderOptions.depth_range"},
      {[](RenderOptions& o) { o.min_step = 0; }, "RenderOptions.min_step: must be >= 1 (got 0)"},
      {[](RenderOptions& o) { o.mesh_step = 2; },
       "RenderOptions.mesh_step: must be >= RenderOptions.min_step (got 2 < 4)"},
      {[](RenderOptions& o) { o.depth_samples = 1; },
       "RenderOptions.depth_samples: must be >= 2 (got 1)"},
      {[](RenderOptions& o) { o.refine_samples = 1; },
       "RenderOptions.refine_samples: must be >= 2 (got 1)"},
      {[](RenderOptions& o) { o.jump_px = -1; }, "RenderOptions.jump_px: must be >= 0 (got -1)"},
      {[&](RenderOptions& o) { o.jump_px = nan; }, "RenderOptions.jump_px: must be >= 0 (got nan)"},
      {[](RenderOptions& o) { o.patch_radius = -1; },
       "RenderOptions.patch_radius: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.match_cost = RenderOptions::MatchCost::kZncc, o.patch_radius = 0; },
       "RenderOptions.patch_radius: must be 1 to 3 with RenderOptions.match_cost zncc or census"},
      {[](RenderOptions& o) {
         o.match_cost = RenderOptions::MatchCost::kCensus, o.patch_radius = 4;
       },
       "RenderOptions.patch_radius: must be 1 to 3 with RenderOptions.match_cost zncc or census "
       "(a census holds 64 taps) (got 4)"},
      {[](RenderOptions& o) { o.truncation = 0; },
       "RenderOptions.truncation: must be > 0 and finite (got 0)"},
      {[&](RenderOptions& o) { o.truncation = inf; },
       "RenderOptions.truncation: must be > 0 and finite (got inf)"},
      {[](RenderOptions& o) { o.textureless_std = -1; },
       "RenderOptions.textureless_std: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.smoothness = -0.5; },
       "RenderOptions.smoothness: must be >= 0 and finite (got -0.5)"},
      {[&](RenderOptions& o) { o.smoothness = inf; },
       "RenderOptions.smoothness: must be >= 0 and finite (got inf)"},
      {[](RenderOptions& o) { o.planes = 1; }, "RenderOptions.planes: must be >= 2 (got 1)"},
      {[](RenderOptions& o) { o.window = 4; },
       "RenderOptions.window: must be odd and >= 1 (got 4)"},
      {[](RenderOptions& o) { o.window = -1; },
       "RenderOptions.window: must be odd and >= 1 (got -1)"},
      {[](RenderOptions& o) { o.consistency = -1; },
       "RenderOptions.consistency: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.blend_nearest = -1; },
       "RenderOptions.blend_nearest: must be >= 0 (got -1)"},
      {[](RenderOptions& o) { o.depth_scale = 0; },
       "RenderOptions.depth_scale: must be in [1, 4] (got 0)"},
      {[](RenderOptions& o) { o.depth_scale = 5; },
       "RenderOptions.depth_scale: must be in [1, 4] (got 5)"},
      {[](RenderOptions& o) { o.plane_depth = -1; },
       "RenderOptions.plane_depth: must be >= 0 and finite (got -1)"},
      {[](RenderOptions& o) { o.method = RenderMethod::kOracle; },
       "RenderOptions.oracle_depth: must be a CV_32FC1 depth map for the oracle method (got "
       "none)"},
      {[](RenderOptions& o) {
         o.method = RenderMethod::kOracle;
         o.oracle_depth = cv::Mat(2, 2, CV_8UC1, cv::Scalar(1));
       },
       "RenderOptions.oracle_depth: must be a CV_32FC1 depth map for the oracle method (got "
       "another type)"},
  };
  for (const auto& [change, message] : cases) {
    RenderOptions o;
    change(o);
    EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, message));
  }
}

}  // namespace
}  // namespace ibr
