#include "scene/io/synth.h"

#include <set>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "common/fs.h"
#include "common/sha256.h"
#include "scene/io/colmap.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

// Hash of every file under `dir`, by relative path.
std::map<std::string, std::string> TreeDigest(const fs::path& dir) {
  std::map<std::string, std::string> digest;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    digest[fs::relative(entry.path(), dir).string()] = Sha256Hex(*ReadFile(entry.path()));
  }
  return digest;
}

class SynthPresetTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SynthPresetTest, IsDeterministicAndComplete) {
  TempDir dir;
  SynthOptions options;
  options.preset = GetParam();
  options.width = 48;
  options.height = 36;
  options.supersample = 1;
  options.out = dir / "a";
  auto summary = WriteSynthScene(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  options.out = dir / "b";
  ASSERT_TRUE(WriteSynthScene(options).ok());
  EXPECT_EQ(TreeDigest(dir / "a"), TreeDigest(dir / "b"));

  auto scene = LoadScene(dir / "a");
  ASSERT_TRUE(scene.ok()) << scene.status();
  EXPECT_EQ(static_cast<int>(scene->manifest.images.size()), summary->references);
  // Every reference has its true depth beside it, at the depth range's scale.
  for (const ReferenceImage& image : scene->manifest.images) {
    auto depth = ReadDepthMap(dir / "a" / "truth" / "depth" /
                              fs::path(image.name).replace_extension(".pfm"));
    ASSERT_TRUE(depth.ok()) << depth.status();
    EXPECT_EQ(depth->cols, 48);
    EXPECT_EQ(depth->rows, 36);
    EXPECT_GT(cv::countNonZero(*depth > 0), depth->total() / 10) << image.name;
    // The manifest's range is the surfaces' (not the background's 0), 5% wider.
    double lo, hi;
    cv::minMaxLoc(*depth, &lo, &hi, nullptr, nullptr, *depth > 0);
    EXPECT_NEAR(image.depth_range.near * 1.05, lo, 1e-5 * lo) << image.name;
    EXPECT_NEAR(image.depth_range.far / 1.05, hi, 1e-5 * hi) << image.name;
  }
  auto targets = ReadColmapModel(dir / "a" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  auto cameras = ColmapPinholeCameras(*targets);
  ASSERT_TRUE(cameras.ok());
  ASSERT_EQ(static_cast<int>(cameras->size()), summary->targets);
  for (const auto& [name, camera] : *cameras) {
    EXPECT_TRUE(fs::exists(dir / "a" / "targets" / "images" / name)) << name;
    auto depth = ReadDepthMap(dir / "a" / "targets" / "depth" /
                              fs::path(name).replace_extension(".pfm"));
    ASSERT_TRUE(depth.ok()) << depth.status();
    EXPECT_EQ(depth->cols, 48);
    double lo, hi;
    cv::minMaxLoc(*depth, &lo, &hi);
    // Only the object stands before a background, which has no depth (0).
    if (GetParam() == "object") {
      EXPECT_EQ(lo, 0);
    } else {
      EXPECT_GT(lo, 0);
    }
    EXPECT_GT(hi, 0);
    EXPECT_TRUE(std::isfinite(hi));
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, SynthPresetTest, ::testing::ValuesIn(SynthPresetNames()));

TEST(MakeSynthPreset, CorridorIsALineOfParallelCameras) {
  auto preset = MakeSynthPreset("corridor", 64, 48);
  ASSERT_TRUE(preset.ok());
  const auto& refs = preset->references;
  ASSERT_GE(refs.size(), 8u);
  const Eigen::Vector3d step = refs[1].camera.Center() - refs[0].camera.Center();
  for (size_t i = 1; i < refs.size(); ++i) {
    EXPECT_LT((refs[i].camera.Center() - refs[i - 1].camera.Center() - step).norm(), 1e-12);
    const Eigen::Vector3d axis =
        refs[i].camera.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(axis.dot(step.normalized()), 0, 1e-12);  // perpendicular to the line
  }
  // The viewer moves behind the line (against the viewing direction).
  const Eigen::Vector3d forward =
      refs[0].camera.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
  for (const NamedCamera& target : preset->targets) {
    EXPECT_LE((target.camera.Center() - refs[0].camera.Center()).dot(forward), 1e-12);
  }
}

TEST(MakeSynthPreset, RotationSharesOneCentre) {
  auto preset = MakeSynthPreset("rotation", 64, 48);
  ASSERT_TRUE(preset.ok());
  const Eigen::Vector3d centre = preset->references[0].camera.Center();
  for (const auto& views : {preset->references, preset->targets}) {
    for (const NamedCamera& view : views) {
      EXPECT_LT((view.camera.Center() - centre).norm(), 1e-12) << view.name;
    }
  }
}

TEST(MakeSynthPreset, RejectsUnknownPresetsAndSizes) {
  EXPECT_THAT(MakeSynthPreset("moon", 64, 48).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "known: corridor, orbit, rotation"));
  EXPECT_THAT(MakeSynthPreset("orbit", 8, 48).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "[16, 8192]"));
}

TEST(MakeSynthPreset, CaptureLikePresetsVaryTheirPhotometry) {
  for (const std::string name : {"object", "forward"}) {
    auto preset = MakeSynthPreset(name, 64, 48);
    ASSERT_TRUE(preset.ok());
    double lo = 10, hi = 0;
    std::set<uint32_t> seeds;
    for (const NamedCamera& view : preset->references) {
      lo = std::min(lo, view.photometry.exposure);
      hi = std::max(hi, view.photometry.exposure);
      EXPECT_GT(view.photometry.noise_sigma, 0) << name;
      EXPECT_GT(view.photometry.vignetting, 0) << name;
      seeds.insert(view.photometry.noise_seed);
    }
    EXPECT_GT(hi - lo, 0.15) << name << ": exposure barely changes between references";
    EXPECT_EQ(seeds.size(), preset->references.size()) << name << ": noise repeats";
  }
  auto object = MakeSynthPreset("object", 64, 48);
  EXPECT_GE(object->references.size(), 90u);
  auto forward = MakeSynthPreset("forward", 64, 48);
  EXPECT_EQ(forward->references.size(), 20u);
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
      const Eigen::Vector3d point = target.camera.WorldFromImg(
          Eigen::Vector2d(c + 0.5, r + 0.5), target_depth.at<float>(r, c));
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
              Eigen::Vector3d(t[0], t[1], t[2])).cwiseAbs().mean();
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
