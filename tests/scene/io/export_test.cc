#include "scene/io/export.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <string>
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "scene/io/colmap.h"
#include "scene/io/depth_io.h"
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

// A built-in scene at 32x24 in `dir`/`name`, its references and targets.
fs::path MakeSynth(const TempDir& dir, const std::string& preset = "orbit",
                   const std::string& name = "synth") {
  SynthOptions synth;
  synth.preset = preset;
  synth.width = 32;
  synth.height = 24;
  synth.supersample = 1;
  synth.out = dir / name;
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

// The built-in object (with its foreground masks and targets' true depth),
// 32x24, with a depth map for every reference.
fs::path MakeObjectWithDepth(const TempDir& dir) {
  const fs::path out = MakeSynth(dir, "object", "object");
  auto scene = LoadScene(out);
  EXPECT_TRUE(scene.ok()) << scene.status();
  for (ReferenceImage& image : scene->manifest.images) {
    const float mid = 0.5f * static_cast<float>(image.depth_range.near + image.depth_range.far);
    const DepthMap map{cv::Mat(24, 32, CV_32FC1, cv::Scalar(mid)),
                       cv::Mat(24, 32, CV_32FC1, cv::Scalar(0.5f)),
                       {}};
    EXPECT_TRUE(WriteDepthMap(out / kDepthDirName, map, std::string(64, 'b'), image).ok());
  }
  EXPECT_TRUE(WriteManifest(out, scene->manifest).ok());
  return out;
}

// Every file under `dir`, by its path relative to it, with its SHA-256.
std::map<std::string, std::string> Files(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    files[fs::relative(entry.path(), dir).string()] = Sha256Hex(*ReadFile(entry.path()));
  }
  return files;
}

// The files of `a` and `b` that differ or are in one only.
std::vector<std::string> Differences(const std::map<std::string, std::string>& a,
                                     const std::map<std::string, std::string>& b) {
  std::vector<std::string> names;
  for (const auto& [name, hash] : a) {
    if (!b.contains(name) || b.at(name) != hash) names.push_back(name);
  }
  for (const auto& [name, hash] : b) {
    if (!a.contains(name)) names.push_back(name);
  }
  return names;
}

// `from`, an export in `format`, imported into `to` by its format's importer
// with its defaults (no depth range, no split): whether the sidecar restored it.
absl::StatusOr<bool> ImportWithDefaults(ExportFormat format, const fs::path& from,
                                        const fs::path& to) {
  if (format == ExportFormat::kNerf) {
    ImportNerfOptions options;
    options.source = from;
    options.out = to;
    IBR_ASSIGN_OR_RETURN(const ImportNerfSummary summary, ImportNerf(options));
    return summary.restored;
  }
  if (format == ExportFormat::kLlff) {
    ImportLlffOptions options;
    options.source = from;
    options.out = to;
    IBR_ASSIGN_OR_RETURN(const ImportLlffSummary summary, ImportLlff(options));
    return summary.restored;
  }
  ImportColmapOptions options;
  options.model_dir = from;
  options.out = to;
  IBR_ASSIGN_OR_RETURN(const ImportColmapSummary summary, ImportColmap(options));
  return summary.restored;
}

// An export read back by `ibr scene import`'s importers with their defaults
// (no depth range, no split) is the scene itself: its manifest and so its
// scene id, its depth maps and masks, its targets with their poses, images
// and true depth.
TEST(ExportScene, EveryFormatReimportsAsTheSameScene) {
  TempDir dir;
  const fs::path original = MakeObjectWithDepth(dir);
  auto scene = LoadScene(original);
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_TRUE(scene->manifest.images.front().mask.has_value());
  ASSERT_TRUE(scene->manifest.images.front().depth.has_value());
  const std::map<std::string, std::string> files = Files(original);
  for (ExportFormat format : {ExportFormat::kColmapText, ExportFormat::kColmapBinary,
                              ExportFormat::kNerf, ExportFormat::kLlff}) {
    SCOPED_TRACE(static_cast<int>(format));
    fs::remove_all(dir / "out");
    fs::remove_all(dir / "back");
    auto exported = ExportScene({original, dir / "out", format, false});
    ASSERT_TRUE(exported.ok()) << exported.status();
    EXPECT_EQ(exported->targets, 8);
    const absl::StatusOr<bool> restored = ImportWithDefaults(format, dir / "out", dir / "back");
    ASSERT_TRUE(restored.ok()) << restored.status();
    EXPECT_TRUE(*restored);
    // The depth maps also as the format's own tools read them.
    const ReferenceImage& first = scene->manifest.images.front();
    auto map = LoadDepthMap(*scene, first);
    ASSERT_TRUE(map.ok()) << map.status();
    const float depth = map->depth.at<float>(12, 16);
    if (format == ExportFormat::kColmapText || format == ExportFormat::kColmapBinary) {
      auto bytes =
          ReadFile(dir / "out" / "stereo" / "depth_maps" / (first.name + ".geometric.bin"));
      ASSERT_TRUE(bytes.ok()) << bytes.status();
      ASSERT_EQ(bytes->size(), std::string("32&24&1&").size() + 32 * 24 * sizeof(float));
      EXPECT_TRUE(bytes->starts_with("32&24&1&"));
      float stored = 0;
      std::memcpy(&stored, bytes->data() + 8 + (12 * 32 + 16) * sizeof(float), sizeof(float));
      EXPECT_EQ(stored, depth);
    }
    if (format == ExportFormat::kNerf) {
      auto transforms = ReadFile(dir / "out" / "transforms_train.json");
      ASSERT_TRUE(transforms.ok());
      EXPECT_THAT(*transforms,
                  ::testing::HasSubstr("\"depth_file_path\": \"./depth/ref_000.png\""));
      const cv::Mat millimetres =
          cv::imread((dir / "out" / "depth" / "ref_000.png").string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(millimetres.type(), CV_16UC1);
      EXPECT_NEAR(millimetres.at<uint16_t>(12, 16), 1000 * depth, 0.5);
    }
    auto back = LoadScene(dir / "back");
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(SceneIdOf(back->manifest), SceneIdOf(scene->manifest));
    // Byte for byte, every file but the synthetic references' true depth
    // (truth/, for benchmarks) and the targets' model, whose quaternions the
    // reader normalises again (compared to 1e-12 below).
    std::map<std::string, std::string> want = files;
    std::erase_if(want, [](const auto& file) { return file.first.starts_with("truth/"); });
    want.erase("targets/sparse/images.txt");
    std::map<std::string, std::string> got = Files(dir / "back");
    got.erase("targets/sparse/images.txt");
    EXPECT_THAT(Differences(got, want), ::testing::IsEmpty());
    auto targets = ReadColmapModel(dir / "back" / "targets" / "sparse");
    auto original_targets = ReadColmapModel(original / "targets" / "sparse");
    ASSERT_TRUE(targets.ok() && original_targets.ok());
    ASSERT_EQ(targets->images.size(), original_targets->images.size());
    for (size_t i = 0; i < targets->images.size(); ++i) {
      const ColmapImage& a = targets->images[i];
      const ColmapImage& b = original_targets->images[i];
      EXPECT_EQ(a.id, b.id);
      EXPECT_EQ(a.name, b.name);
      EXPECT_NEAR(a.cam_from_world.rotation.angularDistance(b.cam_from_world.rotation), 0, 1e-12);
      EXPECT_THAT(a.cam_from_world.translation, EigenNear(b.cam_from_world.translation, 1e-12));
    }
  }
}

// An export edited since (here one pose) is imported from its format alone,
// its sidecar ignored: nothing stale (depth maps, ranges) comes with it.
TEST(ExportScene, AnEditedExportIsImportedFromItsFormatAlone) {
  TempDir dir;
  const fs::path original = MakeObjectWithDepth(dir);
  ASSERT_TRUE(ExportScene({original, dir / "out", ExportFormat::kColmapText, false}).ok());
  auto model = ReadColmapModel(dir / "out" / "sparse" / "0");
  ASSERT_TRUE(model.ok());
  model->images[3].cam_from_world.translation.x() += 0.01;
  ASSERT_TRUE(WriteColmapModel(dir / "out" / "sparse" / "0", *model, ColmapFormat::kText).ok());
  ImportColmapOptions options;
  options.model_dir = dir / "out";
  options.out = dir / "back";
  EXPECT_THAT(ImportColmap(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "fallback_depth_range is not set"));
  options.fallback_depth_range = DepthRange{1, 5};
  auto summary = ImportColmap(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_FALSE(summary->restored);
  EXPECT_EQ(summary->targets, 0);
  auto back = LoadScene(dir / "back");
  ASSERT_TRUE(back.ok());
  EXPECT_FALSE(back->manifest.images.front().depth.has_value());
  EXPECT_EQ(back->manifest.images.front().depth_range, (DepthRange{1, 5}));
}

}  // namespace
}  // namespace ibr
