#include "scene/io/export.h"

#include <gtest/gtest.h>

#include "common/fs.h"
#include "scene/io/colmap.h"
#include "scene/io/llff.h"
#include "scene/io/nerf.h"
#include "scene/io/synth.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::EigenNear;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

// The built-in scene, its references and targets.
fs::path MakeSynth(const TempDir& dir) {
  SynthOptions synth;
  synth.preset = "orbit";
  synth.width = 32;
  synth.height = 24;
  synth.supersample = 1;
  synth.out = dir / "synth";
  EXPECT_TRUE(WriteSynthScene(synth).ok());
  return synth.out;
}

// The imported scene's references are the original's: same names, intrinsics,
// poses within 1e-9, and a point in front of each camera reprojects within
// 0.01 px.
void ExpectSameReferences(const SceneManifest& original, const SceneManifest& imported,
                          bool same_depth) {
  ASSERT_EQ(original.images.size(), imported.images.size());
  for (const ReferenceImage& want : original.images) {
    const ReferenceImage* got = nullptr;
    for (const ReferenceImage& image : imported.images) {
      if (fs::path(image.name).filename() == fs::path(want.name).filename()) got = &image;
    }
    ASSERT_NE(got, nullptr) << want.name;
    const Camera a = original.CameraOf(want);
    const Camera b = imported.CameraOf(*got);
    EXPECT_EQ(a.intrinsics().width, b.intrinsics().width);
    EXPECT_NEAR(a.intrinsics().fx, b.intrinsics().fx, 1e-9);
    EXPECT_NEAR(a.intrinsics().cx, b.intrinsics().cx, 1e-9);
    EXPECT_NEAR(a.cam_from_world().rotation.angularDistance(b.cam_from_world().rotation), 0, 1e-9);
    EXPECT_THAT(b.cam_from_world().translation, EigenNear(a.cam_from_world().translation, 1e-9));
    const Eigen::Vector3d point =
        a.cam_from_world().Inverse() *
        Eigen::Vector3d(0.3, -0.2, 0.5 * (want.depth_range.near + want.depth_range.far));
    EXPECT_LT((*a.ImgFromWorld(point) - *b.ImgFromWorld(point)).norm(), 0.01);
    EXPECT_EQ(want.sha256, got->sha256);
    if (same_depth) {
      EXPECT_EQ(want.depth_range, got->depth_range);
    }
  }
}

TEST(ExportScene, ColmapTextAndBinaryReimportAsTheScene) {
  TempDir dir;
  const fs::path synth = MakeSynth(dir);
  auto original = LoadScene(synth);
  ASSERT_TRUE(original.ok()) << original.status();
  for (ExportFormat format : {ExportFormat::kColmapText, ExportFormat::kColmapBinary}) {
    fs::remove_all(dir / "out");
    fs::remove_all(dir / "back");
    ASSERT_TRUE(ExportScene({synth, dir / "out", format, false}).ok());
    ImportColmapOptions options;
    options.model_dir = dir / "out";
    options.out = dir / "back";
    options.fallback_depth_range = DepthRange{0.5, 20};
    auto summary = ImportColmap(options);
    ASSERT_TRUE(summary.ok()) << summary.status();
    EXPECT_EQ(summary->format,
              format == ExportFormat::kColmapText ? ColmapFormat::kText : ColmapFormat::kBinary);
    auto back = LoadScene(dir / "back");
    ASSERT_TRUE(back.ok()) << back.status();
    ExpectSameReferences(original->manifest, back->manifest, false);
  }
}

TEST(ExportScene, LlffReimportsAsTheScene) {
  TempDir dir;
  const fs::path synth = MakeSynth(dir);
  auto original = LoadScene(synth);
  ASSERT_TRUE(original.ok()) << original.status();
  ASSERT_TRUE(ExportScene({synth, dir / "out", ExportFormat::kLlff, false}).ok());
  ImportLlffOptions options;
  options.source = dir / "out";
  options.out = dir / "back";
  ASSERT_TRUE(ImportLlff(options).ok());
  auto back = LoadScene(dir / "back");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameReferences(original->manifest, back->manifest, true);
}

TEST(ExportScene, NerfReimportsAsTheSceneWithItsTargets) {
  TempDir dir;
  const fs::path synth = MakeSynth(dir);
  auto original = LoadScene(synth);
  ASSERT_TRUE(original.ok()) << original.status();
  auto exported = ExportScene({synth, dir / "out", ExportFormat::kNerf, false});
  ASSERT_TRUE(exported.ok()) << exported.status();
  EXPECT_GT(exported->targets, 0);
  ImportNerfOptions options;
  options.source = dir / "out";
  options.out = dir / "back";
  options.split = DatasetSplit::kStandard;
  options.depth_range = DepthRange{0.5, 20};
  auto summary = ImportNerf(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->targets, exported->targets);
  auto back = LoadScene(dir / "back");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameReferences(original->manifest, back->manifest, false);
  auto targets = ReadColmapModel(dir / "back" / "targets" / "sparse");
  auto original_targets = ReadColmapModel(synth / "targets" / "sparse");
  ASSERT_TRUE(targets.ok() && original_targets.ok());
  ASSERT_EQ(targets->images.size(), original_targets->images.size());
  for (size_t i = 0; i < targets->images.size(); ++i) {
    EXPECT_THAT(targets->images[i].cam_from_world.translation,
                EigenNear(original_targets->images[i].cam_from_world.translation, 1e-9));
  }
}

TEST(ExportScene, LlffRefusesWhatItCannotHold) {
  TempDir dir;
  const fs::path synth = MakeSynth(dir);
  auto scene = LoadScene(synth);
  ASSERT_TRUE(scene.ok());
  scene->manifest.cameras[0].intrinsics.cx += 1;
  ASSERT_TRUE(WriteManifest(synth, scene->manifest).ok());
  EXPECT_THAT(ExportScene({synth, dir / "out", ExportFormat::kLlff, false}).status(),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       "LLFF holds one focal length, the principal point at the image centre"));
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace ibr
