#include "render/patch_match.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "render/reference_depth.h"
#include "scene/io/synth.h"
#include "tests/render/scenes.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

using ::ibr::testing::StatusIs;

DepthView ViewOf(const Camera& camera, const cv::Mat& bgr, const DepthRange& range) {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  DepthView view{camera, {}, range};
  grey.convertTo(view.grey, CV_32F);
  return view;
}

// The share of the truth's surface pixels (depth > 0) where `depth` is within
// 1% of it; with `confident`, of those whose confidence is above 0.
double ShareWithin1Percent(const ReferenceDepth& map, const cv::Mat& truth,
                           bool confident = false) {
  int inside = 0, total = 0;
  for (int r = 0; r < truth.rows; ++r) {
    for (int c = 0; c < truth.cols; ++c) {
      const float t = truth.at<float>(r, c);
      if (!(t > 0) || (confident && !(map.confidence.at<float>(r, c) > 0))) continue;
      ++total;
      inside += std::abs(map.depth.at<float>(r, c) - t) <= 0.01f * t;
    }
  }
  return total > 0 ? static_cast<double>(inside) / total : 0;
}

double ConfidentShare(const ReferenceDepth& map, const cv::Mat& truth) {
  int sure = 0, total = 0;
  for (int r = 0; r < truth.rows; ++r) {
    for (int c = 0; c < truth.cols; ++c) {
      if (!(truth.at<float>(r, c) > 0)) continue;
      ++total;
      sure += map.confidence.at<float>(r, c) > 0;
    }
  }
  return total > 0 ? static_cast<double>(sure) / total : 0;
}

// The corridor at 160x120: one reference, the maps of it and its neighbours,
// and every view those are matched against, rendered with their true depth.
struct Corridor {
  static constexpr int kReference = 7;
  std::vector<DepthView> views;
  std::vector<cv::Mat> truth;
  std::map<int, std::vector<int>> matched;  // the maps computed, and their neighbours

  Corridor() {
    const SynthPreset preset = *MakeSynthPreset("corridor", 160, 120);
    for (const NamedCamera& reference : preset.references) {
      views.push_back({reference.camera, {}, {1, 2}});
    }
    truth.resize(views.size());
    auto render = [&](int i) {
      if (!views[i].grey.empty()) return;
      cv::Mat bgr;
      RenderSynthView(*preset.world, views[i].camera, 2, &bgr, &truth[i],
                      preset.references[i].photometry);
      double lo, hi;
      cv::minMaxLoc(truth[i], &lo, &hi, nullptr, nullptr, truth[i] > 0);
      views[i] = ViewOf(views[i].camera, bgr, {lo / 1.05, hi * 1.05});
    };
    render(kReference);
    std::set<int> maps{kReference};
    for (int n : SelectDepthNeighbours(views, kReference, 4)) maps.insert(n);
    for (int i : maps) render(i);
    for (int i : maps) {
      matched[i] = SelectDepthNeighbours(views, i, 4);
      for (int n : matched[i]) render(n);
    }
  }

  // The maps of `matched` by `options`, refined and filtered together where
  // `consistency` says so (the estimator's own step).
  std::vector<ReferenceDepth> Estimate(const std::vector<DepthView>& input,
                                       const ReferenceDepthOptions& options,
                                       bool consistency) const {
    std::vector<ReferenceDepth> maps(input.size());
    for (const auto& [i, neighbours] : matched) {
      absl::StatusOr<ReferenceDepth> map = EstimateReferenceDepth(input, i, neighbours, options);
      EXPECT_TRUE(map.ok()) << map.status();
      if (map.ok()) maps[i] = *std::move(map);
    }
    if (consistency) {
      if (options.estimator == DepthEstimator::kPatchMatch) {
        RefineWithGeometricConsistency(input, maps, options.patch_match);
      } else {
        ApplyGeometricConsistency(input, maps, options);
      }
    }
    return maps;
  }
};

const Corridor& TheCorridor() {
  static const Corridor* corridor = new Corridor();
  return *corridor;
}

ReferenceDepthOptions PatchMatch() {
  ReferenceDepthOptions options;
  options.estimator = DepthEstimator::kPatchMatch;
  return options;
}

TEST(PatchMatchOptions, ValidateNamesTheFieldAndRule) {
  EXPECT_TRUE(PatchMatchOptions().Validate().ok());
  PatchMatchOptions o;
  o.window = 10;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                     "PatchMatchOptions.window: must be odd"));
  o = {};
  o.window_step = 3;
  EXPECT_THAT(o.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, "PatchMatchOptions.window_step"));
  o = {};
  o.max_cost = 0;
  EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                     "PatchMatchOptions.max_cost: must be in (0, 2)"));
  o = {};
  o.min_consistent = o.max_neighbours + 1;
  EXPECT_THAT(o.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, "PatchMatchOptions.min_consistent"));
  o = {};
  o.bad_cost = o.good_cost / 2;
  EXPECT_THAT(o.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, "PatchMatchOptions.bad_cost"));
  // Through the dispatch, with the path to the field.
  ReferenceDepthOptions options = PatchMatch();
  options.patch_match.scales = 0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "ReferenceDepthOptions.patch_match: PatchMatchOptions.scales"));
  const Corridor& corridor = TheCorridor();
  EXPECT_THAT(EstimateReferenceDepth(corridor.views, Corridor::kReference,
                                     corridor.matched.at(Corridor::kReference), options)
                  .status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "scales"));
}

TEST(EstimatePatchMatchDepth, RejectsBadViews) {
  const Corridor& corridor = TheCorridor();
  EXPECT_THAT(EstimatePatchMatchDepth(corridor.views, Corridor::kReference, {}, {}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no neighbour"));
  EXPECT_THAT(
      EstimatePatchMatchDepth(corridor.views, Corridor::kReference, {Corridor::kReference}, {})
          .status(),
      StatusIs(absl::StatusCode::kInvalidArgument, "neighbour"));
}

// Denser within 1% than the plane sweep on the corridor, before and after
// each one's consistency step, and confidently right where it says so.
// Without propagation (one scale, no iteration but the random start's
// refinement) it is far from that.
TEST(EstimatePatchMatchDepth, DenserWithin1PercentThanTheSweep) {
  const Corridor& c = TheCorridor();
  const int i = Corridor::kReference;
  const std::vector<ReferenceDepth> sweep = c.Estimate(c.views, {}, false);
  const std::vector<ReferenceDepth> patch_match = c.Estimate(c.views, PatchMatch(), false);
  const double sweep_share = ShareWithin1Percent(sweep[i], c.truth[i]);
  const double share = ShareWithin1Percent(patch_match[i], c.truth[i]);
  EXPECT_GE(share, 0.45);
  EXPECT_GE(share, sweep_share + 0.10) << "sweep " << sweep_share;

  ReferenceDepthOptions broken = PatchMatch();
  broken.patch_match.scales = 1;
  broken.patch_match.coarse_iterations = 1;
  broken.patch_match.far_reach = 3;
  const std::vector<ReferenceDepth> unpropagated = c.Estimate(c.views, broken, false);
  EXPECT_LE(ShareWithin1Percent(unpropagated[i], c.truth[i]), share - 0.2);

  const std::vector<ReferenceDepth> filtered = c.Estimate(c.views, PatchMatch(), true);
  EXPECT_GE(ShareWithin1Percent(filtered[i], c.truth[i], true),
            ShareWithin1Percent(patch_match[i], c.truth[i], true) + 0.1);
  EXPECT_GE(ConfidentShare(filtered[i], c.truth[i]), 0.45);
}

// A slanted textured plane (about 20 degrees off fronto-parallel): nearly
// every pixel within 0.5% of its depth.
TEST(EstimatePatchMatchDepth, RecoversASlantedPlane) {
  const testing::PlaneScene scene(0.4, 5.0);
  std::vector<DepthView> views;
  for (const ReferenceView& ref : scene.refs) views.push_back(ViewOf(ref.camera, ref.bgr, {2, 12}));
  absl::StatusOr<ReferenceDepth> map = EstimatePatchMatchDepth(views, 1, {0, 2}, {});
  ASSERT_TRUE(map.ok()) << map.status();
  const Camera& camera = views[1].camera;
  int inside = 0, total = 0;
  for (int r = 8; r < camera.height() - 8; ++r) {
    for (int c = 8; c < camera.width() - 8; ++c) {
      const Ray ray = camera.RayThrough(Eigen::Vector2d(c + 0.5, r + 0.5));
      const double t =
          (scene.point - ray.origin).dot(scene.normal) / ray.direction.dot(scene.normal);
      const double z = (camera.cam_from_world() * (ray.origin + t * ray.direction)).z();
      ++total;
      inside += std::abs(map->depth.at<float>(r, c) - z) <= 0.005 * z;
    }
  }
  EXPECT_GE(static_cast<double>(inside) / total, 0.95);
}

// A neighbour's camera off by about a pixel (rotated by 1 / f): its pair's
// forward-backward error says so, and the filter, its tolerance set from
// that, keeps the map dense where a fixed 1 px tolerance does not.
TEST(RefineWithGeometricConsistency, ToleratesAPixelOfCalibrationError) {
  const Corridor& c = TheCorridor();
  const int i = Corridor::kReference;
  std::vector<DepthView> perturbed = c.views;
  for (int n : c.matched.at(i)) {
    Rigid3d pose = perturbed[n].camera.cam_from_world();
    const double angle = 1.0 / perturbed[n].camera.intrinsics().fx;
    const Eigen::AngleAxisd turn(angle, Eigen::Vector3d(1, 1, 0).normalized());
    pose.rotation = Eigen::Quaterniond(turn) * pose.rotation;
    pose.translation = turn * pose.translation;
    perturbed[n].camera = Camera(perturbed[n].camera.intrinsics(), pose);
  }
  const std::vector<ReferenceDepth> clean = c.Estimate(c.views, PatchMatch(), false);
  const std::vector<ReferenceDepth> raw = c.Estimate(perturbed, PatchMatch(), false);
  const int n = c.matched.at(i).front();
  const std::optional<double> clean_error = MedianReprojectionError(c.views, clean, i, n);
  const std::optional<double> error = MedianReprojectionError(perturbed, raw, i, n);
  ASSERT_TRUE(clean_error && error);
  EXPECT_LT(*clean_error, 0.5);
  EXPECT_GT(*error, *clean_error + 0.3);

  ReferenceDepthOptions adaptive = PatchMatch(), fixed = PatchMatch();
  fixed.patch_match.error_factor = 0;
  const std::vector<ReferenceDepth> kept = c.Estimate(perturbed, adaptive, true);
  const std::vector<ReferenceDepth> lost = c.Estimate(perturbed, fixed, true);
  EXPECT_GE(ConfidentShare(kept[i], c.truth[i]), ConfidentShare(lost[i], c.truth[i]));
  EXPECT_GE(ConfidentShare(kept[i], c.truth[i]), 0.25);
}

TEST(EstimatePatchMatchDepth, Deterministic) {
  const Corridor& c = TheCorridor();
  const std::vector<ReferenceDepth> a = c.Estimate(c.views, PatchMatch(), true);
  const std::vector<ReferenceDepth> b = c.Estimate(c.views, PatchMatch(), true);
  for (const auto& [i, neighbours] : c.matched) {
    ASSERT_EQ(a[i].depth.size(), b[i].depth.size());
    EXPECT_EQ(std::memcmp(a[i].depth.data, b[i].depth.data, a[i].depth.total() * 4), 0) << i;
    EXPECT_EQ(std::memcmp(a[i].confidence.data, b[i].confidence.data, a[i].confidence.total() * 4),
              0)
        << i;
    EXPECT_EQ(a[i].neighbours, neighbours);
  }
}

}  // namespace
}  // namespace ibr
