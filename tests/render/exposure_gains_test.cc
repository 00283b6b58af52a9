// ExposureGains (render/internal/exposure_gains.h), through the blend it
// serves (RenderOptions::compensate_exposure).

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <vector>

#include "render/blend.h"
#include "render/metrics.h"
#include "tests/render/scenes.h"

namespace ibr {
namespace {

using ::ibr::testing::PlaneScene;

// RenderOptions::compensate_exposure: references shot at exposures 0.85, 1
// and 1 / 0.85 (their mean, in the log, 1) blend as if shot alike, where a
// plain blend is as bright as the weights happen to make it; with gains all 1
// it changes nothing.
TEST(ExposureGains, ReferencesShotAtDifferentExposuresBlendAsIfShotAlike) {
  PlaneScene scene(0.3, 4);
  auto blend = [&](const std::vector<ReferenceView>& refs, bool compensate, cv::Mat* coverage) {
    RenderOptions o;
    o.compensate_exposure = compensate;
    return scene.Blend(refs, o, coverage);
  };
  std::vector<ReferenceView> exposed = scene.refs;
  const double gains[] = {0.85, 1.0, 1 / 0.85};
  for (size_t i = 0; i < exposed.size(); ++i) {
    cv::Mat shot;  // not in place: the copy shares the scene's pixels
    scene.refs[i].bgr.convertTo(shot, CV_8UC3, gains[i]);
    exposed[i].bgr = shot;
  }
  cv::Mat coverage, ignored;
  const cv::Mat alike = blend(scene.refs, false, &coverage);
  EXPECT_GT(Coverage(coverage), 0.9);
  const double plain = Psnr(blend(exposed, false, &ignored), scene.truth, coverage);
  const double compensated = Psnr(blend(exposed, true, &ignored), scene.truth, coverage);
  EXPECT_GT(compensated, 30);
  EXPECT_GT(compensated, plain + 3) << "plain " << plain;
  EXPECT_GT(Psnr(blend(scene.refs, true, &ignored), alike, coverage), 45);
}

}  // namespace
}  // namespace ibr
