// `ibr scene ...` through the real binary: a built-in scene written, described
// and sharded, and datasets in the layouts users bring (a COLMAP workspace,
// an LLFF folder, a NeRF folder) imported and rendered.
#include <gtest/gtest.h>

#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/colmap.h"
#include "scene/io/llff.h"
#include "scene/io/nerf.h"
#include "scene/io/npy.h"
#include "scene/scene.h"
#include "tests/support/ibr_commands.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::ImportAndRenderTargets;
using ::ibr::testing::ImportScene;
using ::ibr::testing::RunIbr;
using ::ibr::testing::SynthCorridor;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

// The synthetic scene at `scene` as an LLFF folder: poses_bounds.npy with a
// row for each reference (its camera and depth range), and images/.
absl::Status WriteLlffFolder(const fs::path& scene, const fs::path& llff) {
  IBR_ASSIGN_OR_RETURN(const Scene synth, LoadScene(scene));
  NpyMatrix poses{synth.manifest.images.size(), kLlffColumns, {}};
  for (const ReferenceImage& image : synth.manifest.images) {
    const auto row = LlffRowFromCamera(synth.manifest.CameraOf(image), image.depth_range);
    poses.values.insert(poses.values.end(), row.begin(), row.end());
  }
  fs::create_directories(llff);
  IBR_RETURN_IF_ERROR(WriteNpyMatrix(llff / "poses_bounds.npy", poses));
  fs::copy(scene / "images", llff / "images");
  return absl::OkStatus();
}

// One split of a NeRF folder: each named camera's image from `images` copied
// to nerf/SPLIT/, and transforms_SPLIT.json with their transforms and the
// first camera's focal length.
absl::Status WriteNerfSplit(const fs::path& nerf, const std::string& split,
                            const std::vector<std::pair<std::string, Camera>>& cameras,
                            const fs::path& images) {
  std::string frames;
  for (const auto& [name, camera] : cameras) {
    fs::create_directories(nerf / split);
    fs::copy(images / name, nerf / split / name);
    const Eigen::Matrix4d m = NerfTransformFromCamera(camera);
    std::string rows;
    for (int r = 0; r < 4; ++r) {
      absl::StrAppend(
          &rows, r ? ", " : "",
          absl::StrFormat("[%.17g, %.17g, %.17g, %.17g]", m(r, 0), m(r, 1), m(r, 2), m(r, 3)));
    }
    absl::StrAppend(&frames, frames.empty() ? "" : ", ", "{\"file_path\": \"./", split, "/",
                    fs::path(name).stem().string(), "\", \"transform_matrix\": [", rows, "]}");
  }
  const Intrinsics& k = cameras.front().second.intrinsics();
  return WriteFileAtomic(nerf / absl::StrCat("transforms_", split, ".json"),
                         absl::StrFormat("{\"fl_x\": %.17g, \"frames\": [%s]}", k.fx, frames));
}

// The synthetic scene at `scene` as a NeRF folder: its references as the
// train split, its held-out targets as the test split.
absl::Status WriteNerfFolder(const fs::path& scene, const fs::path& nerf) {
  IBR_ASSIGN_OR_RETURN(const Scene synth, LoadScene(scene));
  IBR_ASSIGN_OR_RETURN(const ColmapModel targets, ReadColmapModel(scene / "targets" / "sparse"));
  IBR_ASSIGN_OR_RETURN(const auto target_cameras, ColmapPinholeCameras(targets));
  std::vector<std::pair<std::string, Camera>> references;
  for (const ReferenceImage& image : synth.manifest.images) {
    references.emplace_back(image.name, synth.manifest.CameraOf(image));
  }
  IBR_RETURN_IF_ERROR(WriteNerfSplit(nerf, "train", references, scene / "images"));
  return WriteNerfSplit(nerf, "test", target_cameras, scene / "targets" / "images");
}

TEST(SceneCommands, SynthRefusesAnExistingOutputAndInfoAndShardDescribeTheScene) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  auto synth = SynthCorridor(scene, 64, 48);
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  EXPECT_THAT(synth.output, HasSubstr("16 references, 8 targets"));

  auto again = SynthCorridor(scene, 64, 48);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.output, HasSubstr("already exists (pass --force"));

  auto info = RunIbr("scene info " + scene);
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_THAT(info.output, ::testing::ContainsRegex("scene_id: [0-9a-f]{64}\n"));
  EXPECT_THAT(info.output, HasSubstr("images: 16 (16 present"));
  EXPECT_THAT(info.output, HasSubstr("nearest-neighbour centre distance min 0.5"));

  auto shard = RunIbr("scene shard " + scene + " --peers 3 --replication 2 --out " +
                      (dir / "shards").string());
  ASSERT_EQ(shard.exit_code, 0) << shard.output;
  EXPECT_THAT(shard.output, HasSubstr("shard-2:"));
  auto shard_info = RunIbr("scene info " + (dir / "shards" / "shard-0").string());
  ASSERT_EQ(shard_info.exit_code, 0) << shard_info.output;
  EXPECT_THAT(shard_info.output, HasSubstr("present in this directory"));
}

// A COLMAP workspace, binary as COLMAP writes it by default: `ibr scene import`
// finds the model and the images, detects the format and says what it read.
TEST(SceneCommands, ImportDetectsAColmapWorkspace) {
  TempDir dir;
  ASSERT_EQ(SynthCorridor(dir / "corridor", 64, 48).exit_code, 0);
  auto model = ReadColmapModel(dir / "corridor" / "targets" / "sparse");
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_TRUE(WriteColmapModel(dir / "ws" / "sparse" / "0", *model, ColmapFormat::kBinary).ok());
  fs::copy(dir / "corridor" / "targets" / "images", dir / "ws" / "images");
  const fs::path out = dir / "imported";
  auto import = ImportScene(dir / "ws", out, "--depth-range 0.5,20");
  ASSERT_EQ(import.exit_code, 0) << import.output;
  EXPECT_THAT(import.output, HasSubstr("8 references, 0 targets from the COLMAP binary model"));
  EXPECT_THAT(import.output, HasSubstr("sparse/0"));
  auto info = RunIbr("scene info " + out.string());
  EXPECT_EQ(info.exit_code, 0) << info.output;
  EXPECT_THAT(info.output, HasSubstr("images: 8 (8 present"));

  // Without images beside the model, the error says where it looked and the flag.
  fs::remove_all(dir / "ws" / "images");
  auto no_images = ImportScene(dir / "ws", dir / "again", "--depth-range 0.5,20");
  EXPECT_EQ(no_images.exit_code, 1);
  EXPECT_THAT(no_images.output, HasSubstr("no images folder was found"));
  EXPECT_THAT(no_images.output, HasSubstr("--images is not set and no images folder"));
  EXPECT_FALSE(fs::exists(dir / "again"));

  auto nothing = ImportScene(dir / "corridor" / "images", dir / "again");
  EXPECT_EQ(nothing.exit_code, 1);
  EXPECT_THAT(nothing.output, HasSubstr("no dataset found: looked for poses_bounds.npy (LLFF)"));
}

// A built-in scene written as an LLFF folder (poses_bounds.npy, images/), then
// imported with the standard split and rendered against its held-out views.
TEST(SceneCommands, ImportsAnLlffFolderWithTheStandardSplit) {
  TempDir dir;
  ASSERT_EQ(SynthCorridor(dir / "corridor", 64, 48).exit_code, 0);
  const absl::Status written = WriteLlffFolder(dir / "corridor", dir / "llff");
  ASSERT_TRUE(written.ok()) << written;

  const auto imported =
      ImportAndRenderTargets(dir / "llff", dir / "imported", dir / "render", "--split standard");
  ASSERT_TRUE(imported.ok()) << imported.status();
  EXPECT_THAT(imported->import_output, HasSubstr("14 references, 2 targets from the LLFF scene"));
  EXPECT_THAT(imported->render_csv, HasSubstr("ref_008.png,"));

  // --depth-range replaces every view's bounds.
  auto depth = ImportScene(dir / "llff", dir / "ranged", "--depth-range 1,2");
  ASSERT_EQ(depth.exit_code, 0) << depth.output;
  auto ranged = LoadScene(dir / "ranged");
  ASSERT_TRUE(ranged.ok()) << ranged.status();
  for (const ReferenceImage& image : ranged->manifest.images) {
    EXPECT_EQ(image.depth_range, (DepthRange{1, 2})) << image.name;
  }
  auto background = ImportScene(dir / "llff", dir / "again", "--background black");
  EXPECT_EQ(background.exit_code, 1);
  EXPECT_THAT(background.output, HasSubstr("--background: only a NeRF scene's RGBA images"));
  fs::remove(dir / "llff" / "images" / "ref_003.png");
  auto missing = ImportScene(dir / "llff", dir / "again");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("has 16 rows but"));
  EXPECT_FALSE(fs::exists(dir / "again"));
}

// A built-in scene written as a NeRF folder (transforms_train.json with the
// references, transforms_test.json with the targets), imported with the
// standard split and rendered against the test views.
TEST(SceneCommands, ImportsANerfFolderWithTheStandardSplit) {
  TempDir dir;
  ASSERT_EQ(SynthCorridor(dir / "corridor", 64, 48).exit_code, 0);
  const absl::Status written = WriteNerfFolder(dir / "corridor", dir / "nerf");
  ASSERT_TRUE(written.ok()) << written;

  const fs::path out = dir / "imported";
  auto no_depth = ImportScene(dir / "nerf", out, "--split standard");
  EXPECT_EQ(no_depth.exit_code, 1);
  EXPECT_THAT(no_depth.output, HasSubstr("--depth-range is not set, and"));
  const auto imported = ImportAndRenderTargets(dir / "nerf", out, dir / "render",
                                               "--split standard --depth-range 0.5,30");
  ASSERT_TRUE(imported.ok()) << imported.status();
  EXPECT_THAT(imported->import_output, HasSubstr("16 references, 8 targets from the NeRF scene"));
  // tgt_007 coincides with a reference.
  EXPECT_THAT(imported->render_csv, HasSubstr("test/tgt_007.png,nearest,"));
  // The second command of the protocol: the paper table of the held-out views.
  auto eval = RunIbr("eval " + out.string() + " --method nearest --limit 2 --out " +
                     (dir / "eval").string());
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_THAT(eval.output, HasSubstr("| nearest | nearest | 2 |"));
  auto bad = ImportScene(dir / "nerf", out, "--depth-range 0.5,30 --background pink");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("--background 'pink': expected white, black or R,G,B"));
}

}  // namespace
}  // namespace ibr
