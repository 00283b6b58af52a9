#include "scene/io/synth.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <set>

#include "common/fs.h"
#include "common/sha256.h"
#include "scene/io/colmap.h"
#include "scene/io/ground_truth.h"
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
    auto depth =
        ReadGroundTruthDepth(dir / "a" / "truth" / "depth" / GroundTruthDepthName(image.name));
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
    auto depth = ReadGroundTruthDepth(dir / "a" / "targets" / "depth" / GroundTruthDepthName(name));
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

}  // namespace
}  // namespace ibr
