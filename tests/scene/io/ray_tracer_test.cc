#include "scene/io/ray_tracer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "scene/io/synth.h"

namespace ibr {
namespace {

// A camera at the origin looking along +z (image y along +y), `size` pixels square.
Camera LookingAlongZ(int size) {
  const double f = size;
  return Camera(Intrinsics{f, f, size / 2.0, size / 2.0, size, size}, Rigid3d());
}

Ray RayAlong(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  return Ray{origin, direction.normalized()};
}

TEST(SynthSphere, RayFromOutsideHitsTheNearSideFacingIt) {
  const SynthSphere sphere{Eigen::Vector3d(0, 0, 5), 1.0, 2};
  SynthHit hit;
  sphere.Intersect(RayAlong(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()), hit);
  EXPECT_DOUBLE_EQ(hit.t, 4.0);
  EXPECT_EQ(hit.normal, Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(hit.material, 2);
}

TEST(SynthBox, RayFromInsideHitsTheFarWallFacingIt) {
  const SynthBox room{Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(),
                      Eigen::Vector3d(2, 3, 4), 1};
  SynthHit hit;
  room.Intersect(RayAlong(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()), hit);
  EXPECT_DOUBLE_EQ(hit.t, 2.0);
  EXPECT_EQ(hit.normal, Eigen::Vector3d(-1, 0, 0));
  EXPECT_EQ(hit.material, 1);
}

TEST(SynthPlane, NearerHitIsKeptAndBoundsAreHonoured) {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY();
  const SynthPlane near{Eigen::Vector3d(0, 0, 3), x, y, 1.0, 1.0, 0};
  const SynthPlane far{Eigen::Vector3d(0, 0, 6), x, y};
  const Ray ray = RayAlong(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
  SynthHit hit;
  near.Intersect(ray, hit);
  far.Intersect(ray, hit);
  EXPECT_DOUBLE_EQ(hit.t, 3.0);
  SynthHit off_bounds;
  near.Intersect(RayAlong(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 1)), off_bounds);
  EXPECT_EQ(off_bounds.material, -1);  // (3, 0, 3) is outside |s| <= 1
}

TEST(RenderSynthView, FrontoParallelPlaneHasItsDistanceAsDepthAndOneColour) {
  SynthWorld world;
  const int flat = world.AddMaterial(SynthPattern::kFlat, {0.8, 0.4, 0.2}, {}, 1.0);
  world.planes.push_back({Eigen::Vector3d(0, 0, 4), Eigen::Vector3d::UnitX(),
                          Eigen::Vector3d::UnitY(), std::numeric_limits<double>::infinity(),
                          std::numeric_limits<double>::infinity(), flat});
  cv::Mat bgr, depth;
  RenderSynthView(world, LookingAlongZ(16), 2, &bgr, &depth);
  ASSERT_EQ(depth.type(), CV_32FC1);
  EXPECT_EQ(cv::countNonZero(depth != 4.0f), 0);
  // The light grazes the plane (to_light is -y): only the ambient term lights it.
  const cv::Vec3b expected(std::lround(0.2 * world.ambient * 255),
                           std::lround(0.4 * world.ambient * 255),
                           std::lround(0.8 * world.ambient * 255));
  for (int r = 0; r < bgr.rows; ++r) {
    for (int c = 0; c < bgr.cols; ++c) ASSERT_EQ(bgr.at<cv::Vec3b>(r, c), expected);
  }
}

TEST(RenderSynthView, RaysThatMeetNothingSeeTheBackgroundAtDepthZero) {
  SynthWorld world;
  world.background = Eigen::Vector3d(0.2, 0.4, 0.6);
  cv::Mat bgr, depth;
  RenderSynthView(world, LookingAlongZ(16), 1, &bgr, &depth);
  EXPECT_EQ(cv::countNonZero(depth), 0);
  EXPECT_EQ(bgr.at<cv::Vec3b>(5, 7), cv::Vec3b(153, 102, 51));
}

TEST(LatticeUniform, IsAFunctionOfItsArgumentsInTheUnitInterval) {
  EXPECT_EQ(LatticeUniform(3, -7, 11), LatticeUniform(3, -7, 11));
  EXPECT_NE(LatticeUniform(3, -7, 11), LatticeUniform(3, -7, 12));
  for (int i = -50; i < 50; ++i) {
    const double u = LatticeUniform(i, 2 * i, 5);
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(RenderSynthView, PhotometryIsGainVignettingAndSeededNoise) {
  auto preset = MakeSynthPreset("forward", 96, 72);
  ASSERT_TRUE(preset.ok());
  const Camera& camera = preset->references[7].camera;
  cv::Mat clean, bright, vignetted, noisy, noisy_again, other_noise;
  RenderSynthView(*preset->world, camera, 1, &clean, nullptr);
  RenderSynthView(*preset->world, camera, 1, &bright, nullptr, {1.2, 0, 0, 0});
  RenderSynthView(*preset->world, camera, 1, &vignetted, nullptr, {1.0, 1.0, 0, 0});
  RenderSynthView(*preset->world, camera, 1, &noisy, nullptr, {1.0, 0, 0.02, 5});
  RenderSynthView(*preset->world, camera, 1, &noisy_again, nullptr, {1.0, 0, 0.02, 5});
  RenderSynthView(*preset->world, camera, 1, &other_noise, nullptr, {1.0, 0, 0.02, 6});
  EXPECT_NEAR(cv::mean(bright)[1] / cv::mean(clean)[1], 1.2, 0.05);
  // Vignetting leaves the centre and darkens the corners.
  const cv::Vec3b centre = clean.at<cv::Vec3b>(36, 48), corner = clean.at<cv::Vec3b>(0, 0);
  EXPECT_NEAR(vignetted.at<cv::Vec3b>(36, 48)[1], centre[1], 1);
  EXPECT_LT(vignetted.at<cv::Vec3b>(0, 0)[1], 0.8 * corner[1]);
  // Noise of about 5 grey levels, the same for the same seed only.
  cv::Mat diff;
  cv::absdiff(noisy, clean, diff);
  EXPECT_GT(cv::mean(diff)[0], 2.0);
  EXPECT_LT(cv::mean(diff)[0], 6.0);
  EXPECT_EQ(cv::norm(noisy, noisy_again, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(noisy, other_noise, cv::NORM_L1), 0);
}

TEST(RenderSynthView, ObjectBackgroundIsWhiteAtNoDepthAndHighlightsChangeWithTheView) {
  auto preset = MakeSynthPreset("object", 96, 72);
  ASSERT_TRUE(preset.ok());
  cv::Mat bgr, depth;
  RenderSynthView(*preset->world, preset->references[0].camera, 1, &bgr, &depth);
  EXPECT_EQ(depth.at<float>(0, 0), 0.0f);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(255, 255, 255));
  EXPECT_GT(depth.at<float>(36, 48), 0.0f);  // the object is in the middle
  // The top of the flat orange box: a flat albedo and one normal, so its
  // Lambertian colour is the same from every view, and what changes between
  // the references that see it is the specular highlight.
  const Eigen::Vector3d top(0.45, -0.03, -0.35);
  double lo = 255, hi = 0;
  int seen = 0;
  for (size_t i = 0; i < preset->references.size(); i += 3) {
    const Camera& camera = preset->references[i].camera;
    auto img = camera.ImgFromWorld(top);
    if (!img || !camera.InImage(*img)) continue;
    RenderSynthView(*preset->world, camera, 1, &bgr, &depth);
    const int x = static_cast<int>(img->x()), y = static_cast<int>(img->y());
    const double z = (camera.cam_from_world() * top).z();
    if (std::abs(depth.at<float>(y, x) - z) > 0.01 * z) continue;  // hidden from it
    ++seen;
    lo = std::min<double>(lo, bgr.at<cv::Vec3b>(y, x)[1]);
    hi = std::max<double>(hi, bgr.at<cv::Vec3b>(y, x)[1]);
  }
  EXPECT_GE(seen, 5);
  EXPECT_GT(hi - lo, 10.0) << "green from " << lo << " to " << hi << " over " << seen << " views";
}

// Bilinear sample of a BGR image at a continuous coordinate (pixel centres at
// +0.5, DESIGN.md).
Eigen::Vector3d Sample(const cv::Mat& bgr, const Eigen::Vector2d& img) {
  const double x = img.x() - 0.5, y = img.y() - 0.5;
  const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, bgr.cols - 2);
  const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, bgr.rows - 2);
  const double fx = std::clamp(x - x0, 0.0, 1.0), fy = std::clamp(y - y0, 0.0, 1.0);
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      const cv::Vec3b& p = bgr.at<cv::Vec3b>(y0 + dy, x0 + dx);
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      out += w * Eigen::Vector3d(p[0], p[1], p[2]);
    }
  }
  return out;
}

// Mean colour difference between a target's ground truth and a reference, at
// the reference pixel where the target's ground-truth depth puts each surface
// point (where the reference sees that point), with the reference lookup moved
// by `shift` pixels. Returns (mean difference, share of pixels compared).
std::pair<double, double> ReprojectionError(const SynthPreset& preset, const NamedCamera& target,
                                            const NamedCamera& reference, double shift) {
  cv::Mat target_bgr, target_depth, ref_bgr, ref_depth;
  RenderSynthView(*preset.world, target.camera, 3, &target_bgr, &target_depth);
  RenderSynthView(*preset.world, reference.camera, 3, &ref_bgr, &ref_depth);
  double sum = 0;
  int count = 0;
  for (int r = 0; r < target_bgr.rows; ++r) {
    for (int c = 0; c < target_bgr.cols; ++c) {
      const Eigen::Vector3d point = target.camera.WorldFromImg(Eigen::Vector2d(c + 0.5, r + 0.5),
                                                               target_depth.at<float>(r, c));
      auto img = reference.camera.ImgFromWorld(point);
      if (!img || img->x() < 1 || img->y() < 1 || img->x() > ref_bgr.cols - 1 ||
          img->y() > ref_bgr.rows - 1) {
        continue;
      }
      const double z = (reference.camera.cam_from_world() * point).z();
      const float seen =
          ref_depth.at<float>(static_cast<int>(img->y()), static_cast<int>(img->x()));
      if (std::abs(seen - z) > 0.01 * z) continue;  // occluded in the reference
      const cv::Vec3b& t = target_bgr.at<cv::Vec3b>(r, c);
      sum += (Sample(ref_bgr, *img + Eigen::Vector2d(shift, shift)) -
              Eigen::Vector3d(t[0], t[1], t[2]))
                 .cwiseAbs()
                 .mean();
      ++count;
    }
  }
  return {sum / std::max(count, 1), static_cast<double>(count) / target_bgr.total()};
}

// The ground truth is self-consistent: a target's depth, reprojected into a
// reference, lands on the same surface colour. A half-pixel slip anywhere in
// the conventions would show as a clearly larger difference.
TEST(RenderSynthView, GroundTruthDepthReprojectsOntoTheSameColour) {
  for (const std::string name : {"corridor", "orbit"}) {
    auto preset = MakeSynthPreset(name, 160, 120);
    ASSERT_TRUE(preset.ok());
    const NamedCamera& target = preset->targets[1];
    // The reference whose centre is nearest the target.
    const NamedCamera* best = &preset->references[0];
    for (const NamedCamera& ref : preset->references) {
      if ((ref.camera.Center() - target.camera.Center()).norm() <
          (best->camera.Center() - target.camera.Center()).norm()) {
        best = &ref;
      }
    }
    const auto [error, share] = ReprojectionError(*preset, target, *best, 0.0);
    const auto [shifted_error, unused] = ReprojectionError(*preset, target, *best, 0.5);
    SCOPED_TRACE(name);
    EXPECT_GT(share, 0.5);
    EXPECT_LT(error, 6.0);  // of 255
    EXPECT_LT(error, 0.75 * shifted_error);
  }
}

}  // namespace
}  // namespace ibr
