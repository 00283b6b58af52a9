#include "render/blend.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <vector>

#include "render/metrics.h"
#include "scene/io/synth.h"
#include "tests/render/scenes.h"

namespace ibr {
namespace {

using ::ibr::testing::PlaneScene;
using ::ibr::testing::SmallPreset;

// With the true depth, the occlusion test drops the references that do not see
// a pixel: fewer pixels covered, and the ghosts gone from those that are.
TEST(BlendWithDepth, OcclusionTestRemovesGhosts) {
  SmallPreset f("corridor");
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
  SmallPreset f("corridor");
  const Camera& target = f.preset.targets[3].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  std::vector<ReferenceView> refs = f.Select(target, 3);
  refs.back().bgr = cv::Scalar(255, 255, 255) - refs.back().bgr;
  RenderOptions o;
  o.compensate_exposure = false;  // an inverted image has no gain to compensate
  auto quality = [&](double consistency) {
    o.consistency = consistency;
    cv::Mat bgr, coverage;
    BlendWithDepth(target, refs, depth, o, &bgr, &coverage);
    return Psnr(bgr, truth, coverage);
  };
  EXPECT_GT(quality(10), quality(0) + 3);
}

// RenderOptions::blend_nearest: where more references see a point than the
// k best, the others get no weight. The reference farthest from the target
// (at -b; the target is at 0.45 b) is never among the 2 best, so with k = 2
// inverting its colours changes nothing, while the default blend shows it.
TEST(BlendWithDepth, BlendNearestGivesTheReferencesPastTheKBestNoWeight) {
  PlaneScene scene(0.3, 4);
  std::vector<ReferenceView> inverted = scene.refs;
  cv::bitwise_not(scene.refs[0].bgr, inverted[0].bgr);
  auto blend = [&](const std::vector<ReferenceView>& refs, int k, cv::Mat* coverage) {
    RenderOptions o;
    o.blend_nearest = k;
    return scene.Blend(refs, o, coverage);
  };
  cv::Mat coverage, ignored;
  const cv::Mat plain = blend(scene.refs, 2, &coverage);
  EXPECT_GT(Coverage(coverage), 0.9);
  EXPECT_GT(Psnr(plain, scene.truth, coverage), 30);
  EXPECT_GT(Psnr(blend(inverted, 2, &ignored), plain, coverage), 45);
  EXPECT_LT(Psnr(blend(inverted, 0, &ignored), plain, coverage), 40);
}

// The default blend runs row by row, reference-major (no per-pixel
// gathering); blend_nearest above the number of references gives every
// reference the same weights through the per-pixel path. The two agree at
// every pixel, with the references' own depth (confidence-weighted, occluded
// samples dropped) and exposure gains. On a CPU with AVX2 the row path sums 8
// columns at a time, so this also checks those sums against the per-pixel
// ones (DepthSparePassBlendsAsThePerPixelOne: with a mask of where to blend).
TEST(BlendWithDepth, TheRowWiseDefaultBlendIsThePerPixelOne) {
  SmallPreset f("orbit");
  const Camera target = f.preset.targets[0].camera;
  cv::Mat truth, depth;
  RenderSynthView(*f.preset.world, target, 2, &truth, &depth);
  depth.setTo(static_cast<float>(f.options.depth_range.far), depth == 0);
  std::vector<ReferenceView> refs = f.Select(target, 5);
  for (size_t i = 0; i < refs.size(); ++i) {
    RenderSynthView(*f.preset.world, refs[i].camera, 2, &refs[i].bgr, &refs[i].depth);
    refs[i].confidence = cv::Mat(refs[i].depth.size(), CV_32FC1, cv::Scalar(0.25 * (i % 4 + 1)));
    refs[i].bgr.convertTo(refs[i].bgr, -1, 1.0 + 0.1 * static_cast<double>(i));  // exposures differ
  }
  auto blend = [&](int nearest, cv::Mat* coverage) {
    RenderOptions o = f.options;
    o.blend_nearest = nearest;
    cv::Mat bgr;
    BlendWithDepth(target, refs, depth, o, &bgr, coverage);
    return bgr;
  };
  cv::Mat row_coverage, pixel_coverage;
  const cv::Mat by_row = blend(0, &row_coverage), by_pixel = blend(100, &pixel_coverage);
  EXPECT_GT(Coverage(row_coverage), 0.9);
  EXPECT_EQ(cv::countNonZero(row_coverage != pixel_coverage), 0);
  cv::Mat difference;
  cv::absdiff(by_row, by_pixel, difference);
  double worst = 0;
  cv::minMaxLoc(difference.reshape(1), nullptr, &worst);
  EXPECT_LE(worst, 1);  // float rounding of one sample's weight, nothing more
  EXPECT_GT(Psnr(by_row, truth, row_coverage), 20);
}

// References past the eighth count like the first ones: eight that see
// nothing of what the target sees, then two that do, blend as the two alone,
// with the occlusion test and the consistency weighting too.
TEST(BlendWithDepth, UsesReferencesPastTheEighth) {
  SmallPreset f("corridor");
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

}  // namespace
}  // namespace ibr
