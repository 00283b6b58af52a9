// Runs the real `ibr` binary, as a user would.
#include <algorithm>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "common/process.h"
#include "scene/io/camera_path.h"
#include "scene/io/colmap.h"
#include "scene/io/llff.h"
#include "scene/io/nerf.h"
#include "scene/io/npy.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

TEST(Cli, EveryCommandHasHelp) {
  for (const std::string command :
       {"", "scene", "scene synth", "scene import", "scene import-colmap", "scene export",
        "scene info", "scene depth", "scene shard", "render", "eval", "bench", "bench cache",
        "bench render", "bench transport", "bench soak", "bench tracker", "tracker", "peer", "fetch", "scenes", "health", "view",
        "demo", "swarm", "swarm init", "swarm issue"}) {
    const auto result = RunCommand(IbrBinary() + " " + command + " --help");
    EXPECT_EQ(result.exit_code, 0) << command << ": " << result.output;
    EXPECT_THAT(result.output, HasSubstr("Usage")) << command;
  }
}

TEST(Cli, NamesAnUnknownCommandAndPrintsItsVersion) {
  auto bogus = RunCommand(IbrBinary() + " bogus");
  EXPECT_NE(bogus.exit_code, 0);
  EXPECT_THAT(bogus.output, HasSubstr("unknown command 'bogus' (commands: scene, render"));
  auto nested = RunCommand(IbrBinary() + " -v scene bogus");
  EXPECT_NE(nested.exit_code, 0);
  EXPECT_THAT(nested.output, HasSubstr("unknown command 'scene bogus' (scene commands: synth"));
  EXPECT_THAT(bogus.output, ::testing::Not(HasSubstr("did you mean")));  // nothing is close
  auto typo = RunCommand(IbrBinary() + " rendr --scene x");
  EXPECT_NE(typo.exit_code, 0);
  EXPECT_THAT(typo.output, HasSubstr("unknown command 'rendr'"));
  EXPECT_THAT(typo.output, HasSubstr("did you mean 'render'?"));
  auto prefix = RunCommand(IbrBinary() + " scene synt");
  EXPECT_THAT(prefix.output, HasSubstr("did you mean 'synth'?"));
  auto version = RunCommand(IbrBinary() + " --version");
  EXPECT_EQ(version.exit_code, 0) << version.output;
  EXPECT_THAT(version.output,
              ::testing::ContainsRegex("^ibr 0\\.[0-9]+\\.[0-9]+ \\(git [0-9a-f]{12}\\)"));
}

// --help-all: every command under its full name, with all of its options.
TEST(Cli, HelpAllShowsEveryCommandWithItsOptions) {
  auto all = RunCommand(IbrBinary() + " --help-all");
  ASSERT_EQ(all.exit_code, 0) << all.output;
  for (const std::string command :
       {"scene synth", "scene import", "scene info", "scene depth", "scene shard", "render",
        "eval", "bench cache", "bench render", "bench transport", "tracker", "peer", "fetch",
        "scenes", "health", "view", "demo", "swarm init", "swarm issue"}) {
    EXPECT_THAT(all.output, HasSubstr("==== ibr " + command + " =")) << command;
  }
  // Options of commands two levels down, which CLI11's own --help-all leaves out.
  for (const char* option : {"--preset", "--supersample", "--replication", "--neighbours",
                             "--nginx", "--role", "--fault-drop", "--sweep-window"}) {
    EXPECT_THAT(all.output, HasSubstr(option)) << option;
  }
  auto scene = RunCommand(IbrBinary() + " scene --help-all");
  ASSERT_EQ(scene.exit_code, 0) << scene.output;
  EXPECT_THAT(scene.output, HasSubstr("==== ibr scene synth ="));
  EXPECT_THAT(scene.output, ::testing::Not(HasSubstr("==== ibr render")));
}

// One meaning per flag name, and the allowed values of a choice in its help.
TEST(Cli, FlagsMeanOneThingAndChoicesListTheirValues) {
  // --window is the viewer's live window; the plane sweep's is --sweep-window.
  auto render = RunCommand(IbrBinary() + " render --help");
  EXPECT_THAT(render.output, HasSubstr("--sweep-window"));
  EXPECT_THAT(render.output, ::testing::Not(HasSubstr("--window")));
  EXPECT_THAT(render.output, HasSubstr("{sad,zncc,census}"));
  // --name is an identity's (swarm issue); a scene's is --scene-name everywhere.
  auto import = RunCommand(IbrBinary() + " scene import --help");
  EXPECT_THAT(import.output, HasSubstr("--scene-name"));
  EXPECT_THAT(import.output, ::testing::Not(HasSubstr("--name")));
  auto view = RunCommand(IbrBinary() + " view --help");
  EXPECT_THAT(view.output, ::testing::ContainsRegex("--policy TEXT:\\{[a-z,]*lru[a-z,]*\\}"));
  auto bad = RunCommand(IbrBinary() + " view --tracker x --scene-name y --walk seed --out z "
                        "--policy nope");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.output, HasSubstr("nope not in {"));
}

// A renamed flag's old spelling is refused with the new one's name, with a
// value or without, before any other complaint about the command line.
TEST(Cli, ARenamedFlagsOldSpellingNamesTheNewOne) {
  for (const auto& [command, expected] : std::vector<std::pair<std::string, std::string>>{
           {"render --scene . --targets . --out z --window 5",
            "--window is now --sweep-window in `ibr render`"},
           {"render --window", "--window is now --sweep-window in `ibr render`"},
           {"scene import . --out z --name corridor",
            "--name is now --scene-name in `ibr scene import`"},
           {"scene import-colmap --name=corridor",
            "--name is now --scene-name in `ibr scene import-colmap`"},
           {"fetch --scene-name corridor --images 1,2 --out z",
            "--images is now --only in `ibr fetch`"}}) {
    auto refused = RunCommand(IbrBinary() + " " + command);
    EXPECT_NE(refused.exit_code, 0) << command;
    EXPECT_THAT(refused.output, HasSubstr(expected)) << command;
  }
  // The old spellings are in no help.
  EXPECT_THAT(RunCommand(IbrBinary() + " fetch --help").output,
              ::testing::Not(HasSubstr("--images")));
}

TEST(Cli, GlobalVerboseWorksAfterTheCommandToo) {
  TempDir dir;
  const std::string synth = " scene synth --preset corridor --width 32 --height 24 "
                            "--supersample 1 --out ";
  auto after = RunCommand(IbrBinary() + synth + (dir / "a").string() + " -v");
  EXPECT_EQ(after.exit_code, 0) << after.output;
  auto before = RunCommand(IbrBinary() + " -v" + synth + (dir / "b").string());
  EXPECT_EQ(before.exit_code, 0) << before.output;
  auto wrong = RunCommand(IbrBinary() + synth + (dir / "c").string() + " --no-such-flag");
  EXPECT_NE(wrong.exit_code, 0);
  EXPECT_THAT(wrong.output, HasSubstr("--no-such-flag"));
  EXPECT_THAT(wrong.output, ::testing::Not(HasSubstr("did you mean")));
  auto typo = RunCommand(IbrBinary() + synth + (dir / "c").string() + " --widht 32");
  EXPECT_NE(typo.exit_code, 0);
  EXPECT_THAT(typo.output,
              HasSubstr("'--widht' is no option of `ibr scene synth`; did you mean '--width'?"));
  // Every global option: --tls after the command is read as the global one.
  auto tls = RunCommand(IbrBinary() + " scenes --tracker 127.0.0.1:1 --tls " +
                        (dir / "no-identity").string());
  EXPECT_EQ(tls.exit_code, 2) << tls.output;
  EXPECT_THAT(tls.output, HasSubstr("ibr: error: --tls: "));
}

TEST(Cli, SynthInfoAndShard) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  auto synth = RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 "
                          "--supersample 1 --out " + scene);
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  EXPECT_THAT(synth.output, HasSubstr("16 references, 8 targets"));

  auto again = RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 "
                          "--supersample 1 --out " + scene);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.output, HasSubstr("already exists (pass --force"));

  auto info = RunCommand(IbrBinary() + " scene info " + scene);
  ASSERT_EQ(info.exit_code, 0) << info.output;
  EXPECT_THAT(info.output, ::testing::ContainsRegex("scene_id: [0-9a-f]{64}\n"));
  EXPECT_THAT(info.output, HasSubstr("images: 16 (16 present"));
  EXPECT_THAT(info.output, HasSubstr("nearest-neighbour centre distance min 0.5"));

  auto shard = RunCommand(IbrBinary() + " scene shard " + scene + " --peers 3 --replication 2 "
                          "--out " + (dir / "shards").string());
  ASSERT_EQ(shard.exit_code, 0) << shard.output;
  EXPECT_THAT(shard.output, HasSubstr("shard-2:"));
  auto shard_info =
      RunCommand(IbrBinary() + " scene info " + (dir / "shards" / "shard-0").string());
  ASSERT_EQ(shard_info.exit_code, 0) << shard_info.output;
  EXPECT_THAT(shard_info.output, HasSubstr("present in this directory"));
}

// A COLMAP workspace, binary as COLMAP writes it by default: `ibr scene import`
// finds the model and the images, detects the format and says what it read.
TEST(Cli, ImportDetectsAColmapWorkspace) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 " +
                       "--supersample 1 --out " + scene)
                .exit_code,
            0);
  auto model = ReadColmapModel(dir / "corridor" / "targets" / "sparse");
  ASSERT_TRUE(model.ok()) << model.status();
  ASSERT_TRUE(WriteColmapModel(dir / "ws" / "sparse" / "0", *model, ColmapFormat::kBinary).ok());
  std::filesystem::copy(dir / "corridor" / "targets" / "images", dir / "ws" / "images");
  const std::string out = (dir / "imported").string();
  auto import = RunCommand(IbrBinary() + " scene import " + (dir / "ws").string() + " --out " +
                           out + " --depth-range 0.5,20");
  ASSERT_EQ(import.exit_code, 0) << import.output;
  EXPECT_THAT(import.output, HasSubstr("8 references, 0 targets from the COLMAP binary model"));
  EXPECT_THAT(import.output, HasSubstr("sparse/0"));
  auto info = RunCommand(IbrBinary() + " scene info " + out);
  EXPECT_EQ(info.exit_code, 0) << info.output;
  EXPECT_THAT(info.output, HasSubstr("images: 8 (8 present"));

  // Without images beside the model, the error says where it looked and the flag.
  std::filesystem::remove_all(dir / "ws" / "images");
  auto no_images = RunCommand(IbrBinary() + " scene import " + (dir / "ws").string() +
                              " --out " + (dir / "again").string() + " --depth-range 0.5,20");
  EXPECT_EQ(no_images.exit_code, 1);
  EXPECT_THAT(no_images.output, HasSubstr("no images folder was found"));
  EXPECT_THAT(no_images.output, HasSubstr("(on the command line: --images DIR)"));
  EXPECT_FALSE(std::filesystem::exists(dir / "again"));

  auto nothing = RunCommand(IbrBinary() + " scene import " + (dir / "corridor" / "images").string() +
                            " --out " + (dir / "again").string());
  EXPECT_EQ(nothing.exit_code, 1);
  EXPECT_THAT(nothing.output, HasSubstr("no dataset found: looked for poses_bounds.npy (LLFF)"));
}

// A built-in scene written as an LLFF folder (poses_bounds.npy, images/), then
// imported with the standard split and rendered against its held-out views.
TEST(Cli, ImportsAnLlffFolderWithTheStandardSplit) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 " +
                       "--supersample 1 --out " + scene)
                .exit_code,
            0);
  auto synth = LoadScene(dir / "corridor");
  ASSERT_TRUE(synth.ok()) << synth.status();
  NpyMatrix poses{synth->manifest.images.size(), kLlffColumns, {}};
  for (const ReferenceImage& image : synth->manifest.images) {
    const auto row = LlffRowFromCamera(synth->manifest.CameraOf(image), image.depth_range);
    poses.values.insert(poses.values.end(), row.begin(), row.end());
  }
  std::filesystem::create_directories(dir / "llff");
  ASSERT_TRUE(WriteNpyMatrix(dir / "llff" / "poses_bounds.npy", poses).ok());
  std::filesystem::copy(dir / "corridor" / "images", dir / "llff" / "images");

  const std::string out = (dir / "imported").string();
  auto import = RunCommand(IbrBinary() + " scene import " + (dir / "llff").string() +
                           " --split standard --out " + out);
  ASSERT_EQ(import.exit_code, 0) << import.output;
  EXPECT_THAT(import.output, HasSubstr("14 references, 2 targets from the LLFF scene"));
  auto render = RunCommand(IbrBinary() + " render --scene " + out + " --targets " + out +
                           "/targets/sparse --ground-truth " + out + "/targets/images --out " +
                           (dir / "render").string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  auto csv = ReadFile(dir / "render" / "render.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_THAT(*csv, HasSubstr("ref_008.png,"));

  auto depth = RunCommand(IbrBinary() + " scene import " + (dir / "llff").string() +
                          " --depth-range 1,2 --out " + (dir / "again").string());
  EXPECT_EQ(depth.exit_code, 1);
  EXPECT_THAT(depth.output, HasSubstr("depth ranges are the bounds of poses_bounds.npy"));
  auto background = RunCommand(IbrBinary() + " scene import " + (dir / "llff").string() +
                               " --background black --out " + (dir / "again").string());
  EXPECT_EQ(background.exit_code, 1);
  EXPECT_THAT(background.output, HasSubstr("--background: only a NeRF scene's RGBA images"));
  std::filesystem::remove(dir / "llff" / "images" / "ref_003.png");
  auto missing = RunCommand(IbrBinary() + " scene import " + (dir / "llff").string() +
                            " --out " + (dir / "again").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("has 16 rows but"));
  EXPECT_FALSE(std::filesystem::exists(dir / "again"));
}

// A built-in scene written as a NeRF folder (transforms_train.json with the
// references, transforms_test.json with the targets), imported with the
// standard split and rendered against the test views.
TEST(Cli, ImportsANerfFolderWithTheStandardSplit) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 " +
                       "--supersample 1 --out " + scene)
                .exit_code,
            0);
  auto synth = LoadScene(dir / "corridor");
  ASSERT_TRUE(synth.ok()) << synth.status();
  auto targets = ReadColmapModel(dir / "corridor" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  auto target_cameras = ColmapPinholeCameras(*targets);
  ASSERT_TRUE(target_cameras.ok());
  std::vector<std::pair<std::string, Camera>> references;
  for (const ReferenceImage& image : synth->manifest.images) {
    references.emplace_back(image.name, synth->manifest.CameraOf(image));
  }
  for (const auto& [split, cameras, images] :
       {std::tuple{"train", &references, dir / "corridor" / "images"},
        std::tuple{"test", &*target_cameras, dir / "corridor" / "targets" / "images"}}) {
    std::string frames;
    for (const auto& [name, camera] : *cameras) {
      std::filesystem::create_directories(dir / "nerf" / split);
      std::filesystem::copy(images / name, dir / "nerf" / split / name);
      const Eigen::Matrix4d m = NerfTransformFromCamera(camera);
      std::string rows;
      for (int r = 0; r < 4; ++r) {
        absl::StrAppend(&rows, r ? ", " : "", absl::StrFormat("[%.17g, %.17g, %.17g, %.17g]",
                                                              m(r, 0), m(r, 1), m(r, 2), m(r, 3)));
      }
      absl::StrAppend(&frames, frames.empty() ? "" : ", ", "{\"file_path\": \"./", split, "/",
                      std::filesystem::path(name).stem().string(),
                      "\", \"transform_matrix\": [", rows, "]}");
    }
    const Intrinsics& k = cameras->front().second.intrinsics();
    ASSERT_TRUE(WriteFileAtomic(dir / "nerf" / absl::StrCat("transforms_", split, ".json"),
                                absl::StrFormat("{\"fl_x\": %.17g, \"frames\": [%s]}", k.fx,
                                                frames))
                    .ok());
  }

  const std::string out = (dir / "imported").string();
  auto no_depth = RunCommand(IbrBinary() + " scene import " + (dir / "nerf").string() +
                             " --split standard --out " + out);
  EXPECT_EQ(no_depth.exit_code, 1);
  EXPECT_THAT(no_depth.output, HasSubstr("(on the command line: --depth-range NEAR,FAR)"));
  auto import = RunCommand(IbrBinary() + " scene import " + (dir / "nerf").string() +
                           " --split standard --depth-range 0.5,30 --out " + out);
  ASSERT_EQ(import.exit_code, 0) << import.output;
  EXPECT_THAT(import.output, HasSubstr("16 references, 8 targets from the NeRF scene"));
  auto render = RunCommand(IbrBinary() + " render --scene " + out + " --targets " + out +
                           "/targets/sparse --ground-truth " + out + "/targets/images --out " +
                           (dir / "render").string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  auto csv = ReadFile(dir / "render" / "render.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_THAT(*csv, HasSubstr("test/tgt_007.png,nearest,"));  // coincides with a reference
  // The second command of the protocol: the paper table of the held-out views.
  auto eval = RunCommand(IbrBinary() + " eval " + out + " --method nearest --limit 2 --out " +
                         (dir / "eval").string());
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_THAT(eval.output, HasSubstr("| nearest | nearest | 2 |"));
  auto bad = RunCommand(IbrBinary() + " scene import " + (dir / "nerf").string() +
                        " --depth-range 0.5,30 --background pink --out " + out);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("--background 'pink': expected white, black or R,G,B"));
}

TEST(Cli, BadInputIsReportedClearly) {
  TempDir dir;
  auto unknown =
      RunCommand(IbrBinary() + " scene synth --preset moon --out " + (dir / "x").string());
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_THAT(unknown.output, HasSubstr("moon"));
  auto missing = RunCommand(IbrBinary() + " scene info " + (dir / "nothing").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("ibr: error: "));
  EXPECT_THAT(missing.output, HasSubstr("scene.json"));
  auto no_depth = RunCommand(IbrBinary() + " scene import-colmap --model " + dir.path().string() +
                             " --images " + dir.path().string() + " --out " +
                             (dir / "s").string() + " --depth-range 5");
  EXPECT_EQ(no_depth.exit_code, 1);
  EXPECT_THAT(no_depth.output, HasSubstr("--depth-range '5': expected NEAR,FAR"));
}

// The libraries name the options field; the command adds the flag that sets it.
TEST(Cli, LibraryErrorsNameTheFlag) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 " +
                       "--supersample 1 --out " + scene)
                .exit_code,
            0);
  // The targets' model has no 3D points, so every image needs the fallback.
  auto no_points = RunCommand(IbrBinary() + " scene import-colmap --model " + scene +
                              "/targets/sparse --images " + scene + "/targets/images --out " +
                              (dir / "imported").string());
  EXPECT_EQ(no_points.exit_code, 1);
  EXPECT_THAT(no_points.output,
              HasSubstr("ImportColmapOptions.fallback_depth_range is not set (the depth range"));
  EXPECT_THAT(no_points.output, HasSubstr("(on the command line: --depth-range NEAR,FAR)"));
  auto bad_range = RunCommand(IbrBinary() + " scene import-colmap --model " + scene +
                              "/targets/sparse --images " + scene + "/targets/images --out " +
                              (dir / "imported").string() + " --depth-range 2,1");
  EXPECT_EQ(bad_range.exit_code, 1);
  EXPECT_THAT(bad_range.output, HasSubstr("fallback_depth_range 2,1: need 0 < near < far"));
  EXPECT_THAT(bad_range.output, HasSubstr("(on the command line: --depth-range NEAR,FAR)"));
  auto shard = RunCommand(IbrBinary() + " scene shard " + scene +
                          " --peers 2 --replication 3 --out " + (dir / "shards").string());
  EXPECT_EQ(shard.exit_code, 1);
  EXPECT_THAT(shard.output,
              HasSubstr("ShardOptions.replication 3: must be in [1, ShardOptions.peers 2] (on "
                        "the command line: --peers, --replication)"));
}

TEST(Cli, RenderWritesViewsAndTheirQuality) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 96 --height 72 "
                       "--supersample 1 --out " + scene).exit_code, 0);
  auto render = RunCommand(IbrBinary() + " render --scene " + scene + " --targets " + scene +
                           "/targets/sparse --out " + (dir / "out").string() +
                           " --ground-truth " + scene + "/targets/images");
  ASSERT_EQ(render.exit_code, 0) << render.output;
  auto csv = ReadFile(dir / "out" / "render.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 9u);  // header and 8 targets
  EXPECT_EQ(lines[0], "name,method,ms,psnr,ssim,coverage");
  EXPECT_THAT(*csv, HasSubstr("tgt_007.png,nearest,"));  // coincides with a reference
  EXPECT_THAT(*csv, HasSubstr("tgt_000.png,epipolar,"));
  EXPECT_TRUE(ReadFile(dir / "out" / "tgt_000.png").ok());
  auto bad = RunCommand(IbrBinary() + " render --scene " + scene + " --targets " + scene +
                        "/targets/sparse --out " + (dir / "o2").string() + " --method nope");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("unknown method 'nope'"));
}

// A camera path file, as `ibr view --record` writes it, is a set of targets
// too: rendered with the scene's camera, named like the viewer's frames.
TEST(Cli, RenderTakesARecordedPath) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 "
                       "--supersample 1 --out " + scene).exit_code, 0);
  auto targets = ReadColmapModel(dir / "corridor" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  ASSERT_TRUE(WriteCameraPath(dir / "flown.txt", {targets->images[0].cam_from_world,
                                                   targets->images[1].cam_from_world})
                  .ok());
  auto render = RunCommand(IbrBinary() + " render --scene " + scene + " --targets " +
                           (dir / "flown.txt").string() + " --out " + (dir / "out").string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_THAT(render.output, HasSubstr("wrote 2 views"));
  auto csv = ReadFile(dir / "out" / "render.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_THAT(*csv, HasSubstr("\nframe-00000.png,"));
  EXPECT_THAT(*csv, HasSubstr("\nframe-00001.png,"));
  EXPECT_TRUE(ReadFile(dir / "out" / "frame-00001.png").ok());
  ASSERT_TRUE(WriteFileAtomic(dir / "bad.txt", "1 0 0 0 0 0\n").ok());
  auto bad = RunCommand(IbrBinary() + " render --scene " + scene + " --targets " +
                        (dir / "bad.txt").string() + " --out " + (dir / "bad").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("bad.txt:1: expected 7 numbers"));
}

// A tracker and an origin on loopback: `ibr scenes` lists what the tracker
// knows; `ibr fetch` takes a unique prefix of the scene id and images by name
// or 0-based index, as the files are named.
TEST(Cli, ScenesListsATrackerAndFetchTakesIdsInTheUsersTerms) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 32 --height 24 "
                       "--supersample 1 --out " + scene).exit_code, 0);
  auto loaded = LoadScene(scene);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const std::string id = SceneIdOf(loaded->manifest);
  auto tracker = StartServerProcess({IbrBinary(), "tracker", "--listen", "127.0.0.1:0"},
                                    dir.path(), "tracker", 20);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  const std::string address = absl::StrCat("127.0.0.1:", tracker->port);
  auto origin = StartServerProcess({IbrBinary(), "peer", "--origin", "--scene", scene,
                                    "--tracker", address, "--listen", "127.0.0.1:0"},
                                   dir.path(), "origin", 20);
  ASSERT_TRUE(origin.ok()) << origin.status();

  auto scenes = RunCommand(IbrBinary() + " scenes --tracker " + address);
  ASSERT_EQ(scenes.exit_code, 0) << scenes.output;
  EXPECT_THAT(scenes.output, ::testing::ContainsRegex(id + " +corridor +16 +1\n"));

  const std::string fetch = IbrBinary() + " fetch --tracker " + address + " --out " +
                            (dir / "fetched").string();
  auto by_name = RunCommand(fetch + " --scene-id " + id.substr(0, 6) +
                            " --only ref_003.png,0,ref_005");
  ASSERT_EQ(by_name.exit_code, 0) << by_name.output;
  EXPECT_THAT(by_name.output, HasSubstr("fetched 3 of 3 images"));
  for (const char* name : {"ref_000.png", "ref_003.png", "ref_005.png"}) {
    EXPECT_TRUE(fs::exists(dir / "fetched" / name)) << name;
  }
  auto upper = RunCommand(fetch + " --scene-id " + absl::AsciiStrToUpper(id.substr(0, 8)) +
                          " --only 15");
  EXPECT_EQ(upper.exit_code, 0) << upper.output;
  auto no_image = RunCommand(fetch + " --scene-id " + id.substr(0, 6) + " --only 16");
  EXPECT_EQ(no_image.exit_code, 1);
  EXPECT_THAT(no_image.output, HasSubstr("--only: '16' is no image of scene 'corridor'"));
  EXPECT_THAT(no_image.output, HasSubstr("0-based index below 16"));
  const std::string other = std::string(1, id[0] == '0' ? '1' : '0') + id.substr(1, 5);
  auto no_scene = RunCommand(fetch + " --scene-id " + other + " --all");
  EXPECT_EQ(no_scene.exit_code, 1);
  EXPECT_THAT(no_scene.output, HasSubstr("has no scene whose id starts with '" + other + "'"));
  auto not_hex = RunCommand(fetch + " --scene-id corridor --all");
  EXPECT_EQ(not_hex.exit_code, 1);
  EXPECT_THAT(not_hex.output, HasSubstr("expected up to 64 hex digits"));
}

TEST(Cli, SceneDepthThenRenderWarpsTheMapsAndAMissingOneFallsBackToSearch) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 96 --height 72 "
                       "--supersample 1 --out " + scene).exit_code, 0);
  auto depth = RunCommand(IbrBinary() + " scene depth " + scene);
  ASSERT_EQ(depth.exit_code, 0) << depth.output;
  EXPECT_THAT(depth.output, HasSubstr("16 depth maps computed"));
  auto again = RunCommand(IbrBinary() + " scene depth " + scene);
  EXPECT_THAT(again.output, HasSubstr("all 16 depth maps up to date"));
  const std::string render = IbrBinary() + " render --scene " + scene + " --targets " + scene +
                             "/targets/sparse --ground-truth " + scene + "/targets/images --out ";
  auto warped = RunCommand(render + (dir / "warped").string());
  ASSERT_EQ(warped.exit_code, 0) << warped.output;
  auto csv = ReadFile(dir / "warped" / "render.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_THAT(*csv, HasSubstr("tgt_000.png,depth,"));
  // One map corrupted on disk: its reference is used without it, with a warning.
  ASSERT_TRUE(WriteFileAtomic(fs::path(scene) / "depth" / "3.png", "not a png").ok());
  auto fallback = RunCommand(render + (dir / "fallback").string());
  ASSERT_EQ(fallback.exit_code, 0) << fallback.output;
  EXPECT_THAT(fallback.output, HasSubstr("depth/3.png"));
  EXPECT_THAT(fallback.output, HasSubstr("ref_002.png is used without it"));  // image id 3
  auto info = RunCommand(IbrBinary() + " scene info " + scene);
  EXPECT_THAT(info.output, HasSubstr("depth maps: 16 listed, 15 present"));
}

TEST(Cli, EvalScoresEveryTargetAndWritesThePaperTable) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(RunCommand(IbrBinary() + " scene synth --preset corridor --width 64 --height 48 "
                       "--supersample 1 --out " + scene).exit_code, 0);
  const std::string out = (dir / "eval").string();
  auto eval = RunCommand(IbrBinary() + " eval " + scene + " --out " + out + " --save-images");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_THAT(eval.output, HasSubstr("`ibr scene depth"));  // no maps: auto searches depth
  auto csv = ReadFile(dir / "eval" / "eval.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 17u);  // header, then 8 targets for each of auto and nearest
  EXPECT_EQ(lines[0], "scene,method,view,psnr,ssim,ms,psnr_covered,ssim_covered,coverage,used");
  EXPECT_THAT(lines[1], ::testing::StartsWith("corridor,auto,tgt_000.png,"));
  EXPECT_THAT(lines[9], ::testing::StartsWith("corridor,nearest,tgt_000.png,"));
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(fields.size(), 10u) << lines[i];
    double psnr, ssim;
    ASSERT_TRUE(absl::SimpleAtod(fields[3], &psnr) && absl::SimpleAtod(fields[4], &ssim));
    EXPECT_GT(psnr, 5) << lines[i];
    EXPECT_GT(ssim, 0) << lines[i];
    EXPECT_LE(ssim, 1) << lines[i];
  }
  auto md = ReadFile(dir / "eval" / "eval.md");
  ASSERT_TRUE(md.ok());
  EXPECT_THAT(*md, HasSubstr("| auto | epipolar"));
  EXPECT_THAT(*md, HasSubstr("| nearest | nearest | 8 |"));
  EXPECT_THAT(*md, HasSubstr("PSNR over the whole image"));
  EXPECT_TRUE(ReadFile(dir / "eval" / "nearest" / "tgt_003.png").ok());

  auto twice = RunCommand(IbrBinary() + " eval " + scene + " --method auto --method auto");
  EXPECT_EQ(twice.exit_code, 1);
  EXPECT_THAT(twice.output, HasSubstr("--method auto: given twice"));
  auto bogus = RunCommand(IbrBinary() + " eval " + scene + " --method nope");
  EXPECT_THAT(bogus.output, HasSubstr("--method: unknown method 'nope'"));
  fs::remove_all(fs::path(scene) / "targets");
  auto none = RunCommand(IbrBinary() + " eval " + scene + " --out " + out);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_THAT(none.output, HasSubstr("targets/sparse: no held-out targets"));
}

// Each run of a command that writes --out replaces the previous run's output
// whole; a directory that is not an ibr output is left alone unless --force.
TEST(Cli, OutputDirectoriesAreReplacedWholeOrRefused) {
  TempDir dir;
  const fs::path out = dir / "report";
  const std::string bench = IbrBinary() + " bench cache --quick --out ";
  auto first = RunCommand(bench + out.string());
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_THAT(first.output, HasSubstr("ibr bench cache: results in " + out.string()));
  EXPECT_TRUE(fs::exists(out / ".ibr-output"));
  ASSERT_TRUE(WriteFileAtomic(out / "frame-00099.png", "from an earlier run").ok());
  auto second = RunCommand(bench + out.string());
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_FALSE(fs::exists(out / "frame-00099.png"));
  EXPECT_TRUE(fs::exists(out / "requests.csv"));

  const fs::path mine = dir / "mine";
  fs::create_directories(mine);
  ASSERT_TRUE(WriteFileAtomic(mine / "notes.txt", "keep me").ok());
  for (const std::string& command : std::vector<std::string>{
           " bench cache --quick", " bench render --quick", " bench transport --quick",
           " bench soak --quick", " eval " + dir.path().string(),
           " view --scene-name corridor --walk seed --tracker 127.0.0.1:1", " demo"}) {
    auto refused = RunCommand(IbrBinary() + command + " --out " + mine.string());
    EXPECT_EQ(refused.exit_code, 1) << command << ": " << refused.output;
    EXPECT_THAT(refused.output, HasSubstr("is not an ibr output directory")) << command;
    EXPECT_THAT(refused.output, HasSubstr("--force")) << command;
  }
  EXPECT_EQ(*ReadFile(mine / "notes.txt"), "keep me");
  auto forced = RunCommand(bench + mine.string() + " --force");
  ASSERT_EQ(forced.exit_code, 0) << forced.output;
  EXPECT_FALSE(fs::exists(mine / "notes.txt"));
  // Nothing is left beside them.
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  EXPECT_THAT(names, ::testing::ElementsAre("mine", "report"));
}

// Every method of the renderer is accepted by `ibr view` or refused with the
// list of those it accepts.
TEST(Cli, ViewAcceptsEveryMethodButOracleAndListsThem) {
  // The renderer's methods, as it lists them.
  TempDir dir;
  auto eval = RunCommand(IbrBinary() + " eval " + dir.path().string() + " --method none --out " +
                         (dir / "e").string());
  const std::string known = "(known: ";
  const size_t at = eval.output.find(known);
  ASSERT_NE(at, std::string::npos) << eval.output;
  const std::string list =
      eval.output.substr(at + known.size(), eval.output.find(')', at) - at - known.size());
  const std::vector<std::string> methods = absl::StrSplit(list, ", ");
  ASSERT_GE(methods.size(), 7u) << list;
  const std::string allowed = "use auto, depth, epipolar, planesweep, nearest or homography";
  for (const std::string& method : methods) {
    // --scene-id and --scene-name both given: refused after the method's check,
    // before any network.
    auto view = RunCommand(IbrBinary() + " view --scene-id a --scene-name c --walk seed --method " +
                           method + " --out " + (dir / "v").string());
    EXPECT_EQ(view.exit_code, 1) << method;
    if (method == "oracle") {
      EXPECT_THAT(view.output, HasSubstr("--method oracle: not available in the viewer"));
      EXPECT_THAT(view.output, HasSubstr(allowed));
    } else {
      EXPECT_THAT(allowed, HasSubstr(method));
      EXPECT_THAT(view.output, HasSubstr("give exactly one of --scene-id")) << method;
      EXPECT_THAT(view.output, ::testing::Not(HasSubstr("--method"))) << method;
    }
  }
  auto bogus = RunCommand(IbrBinary() + " view --scene-name c --walk seed --method bogus --out " +
                          (dir / "v").string());
  EXPECT_THAT(bogus.output, HasSubstr("--method bogus: unknown method; " + allowed));
  EXPECT_FALSE(fs::exists(dir / "v"));
}

// The smoke test of `ibr bench cache`: its outputs exist and are well formed.
TEST(Cli, BenchCacheQuickWritesItsReport) {
  TempDir dir;
  auto bench = RunCommand(IbrBinary() + " bench cache --quick --out " + dir.path().string());
  ASSERT_EQ(bench.exit_code, 0) << bench.output;
  auto csv = ReadFile(dir / "requests.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  ASSERT_GT(lines.size(), 10u);
  EXPECT_EQ(lines[0],
            "experiment,movement,policy,steps,step_ratio,buffer_multiple,failure_rate,requests,"
            "rank_mean,rank_max,rank_var");
  for (const std::string& line : lines) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 10) << line;
  }
  for (const char* movement : {",walk,", ",translate2d,", ",rotate,", ",random,", ",jump,"}) {
    EXPECT_THAT(*csv, HasSubstr(movement));
  }
  auto tables = ReadFile(dir / "tables.md");
  ASSERT_TRUE(tables.ok());
  EXPECT_THAT(*tables, HasSubstr("## Targets"));
  EXPECT_THAT(*tables, HasSubstr("Table 3.1"));
  for (const char* png : {"failures.png", "movements.png"}) {
    auto bytes = ReadFile(dir / png);
    ASSERT_TRUE(bytes.ok()) << png;
    EXPECT_TRUE(bytes->starts_with("\x89PNG")) << png;
  }
}

// The smoke test of `ibr bench render`: its outputs exist and are well formed.
TEST(Cli, BenchRenderQuickWritesItsReport) {
  TempDir dir;
  auto bench = RunCommand(IbrBinary() + " bench render --quick --out " + dir.path().string());
  ASSERT_EQ(bench.exit_code, 0) << bench.output;
  auto csv = ReadFile(dir / "results.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  EXPECT_EQ(lines[0], "scene,method,params,ms,psnr,ssim,coverage");
  for (const char* method :
       {",nearest,", ",homography,", ",epipolar,", ",planesweep,", ",oracle,"}) {
    for (const char* scene : {"corridor", "orbit", "rotation"}) {
      EXPECT_THAT(*csv, HasSubstr(std::string(scene) + method));
    }
  }
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_EQ(std::count(lines[i].begin(), lines[i].end(), ','), 6) << lines[i];
  }
  auto summary = ReadFile(dir / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("## rotation"));
  EXPECT_THAT(*summary, HasSubstr("oracle (the floor)"));
  auto png = ReadFile(dir / "pareto.png");
  ASSERT_TRUE(png.ok());
  EXPECT_TRUE(png->starts_with("\x89PNG"));
}

// The smoke test of `ibr bench soak`: the swarm under kills, drops and a
// corrupting peer for 20 s; what was delivered is intact and nothing crashed.
TEST(Cli, BenchSoakQuickDeliversOnlyIntactFilesAndWritesItsReport) {
  TempDir dir;
  auto bench = RunCommand(IbrBinary() + " bench soak --quick --out " + dir.path().string());
  ASSERT_EQ(bench.exit_code, 0) << bench.output;
  auto json = ReadFile(dir / "summary.json");
  ASSERT_TRUE(json.ok());
  for (const char* field : {"\"corrupt_delivered\": 0,", "\"crashes\": 0,"}) {
    EXPECT_THAT(*json, HasSubstr(field)) << *json;
  }
  for (const char* field : {"images_delivered", "frames_rendered", "peer_kills"}) {
    EXPECT_THAT(*json, ::testing::ContainsRegex(absl::StrCat("\"", field, "\": [1-9]")))
        << *json;
  }
  for (const char* process : {"tracker", "origin", "peer-0", "bench (fetchers)"}) {
    EXPECT_THAT(*json, HasSubstr(absl::StrCat("{\"process\": \"", process, "\", \"start\": ")));
  }
  auto rss = ReadFile(dir / "rss.csv");
  ASSERT_TRUE(rss.ok());
  std::vector<std::string> lines = absl::StrSplit(*rss, '\n', absl::SkipEmpty());
  ASSERT_GT(lines.size(), 4u * 20);  // 4 processes sampled every 250 ms for 20 s
  EXPECT_EQ(lines[0], "t_s,process,rss_kib");
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_THAT(lines[i], ::testing::MatchesRegex("[0-9.]+,[a-z0-9 ()-]+,[1-9][0-9]*")) << i;
  }
  auto summary = ReadFile(dir / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("0 corrupt images delivered: met; 0 crashes: met"));
  EXPECT_TRUE(fs::exists(dir / "logs" / "tracker.log"));
  EXPECT_FALSE(fs::exists(dir / "work")) << "the scene and identities are removed";
}

// The smoke test of `ibr bench tracker`: ghz against a real tracker.
TEST(Cli, BenchTrackerQuickWritesItsReport) {
  if (RunCommand("command -v ghz || test -x /usr/local/bin/ghz || test -x $HOME/go/bin/ghz")
          .exit_code != 0) {
    GTEST_SKIP() << "ghz is not installed (tools/install-ghz.sh; `make test` runs it)";
  }
  TempDir dir;
  auto bench = RunCommand(IbrBinary() + " bench tracker --quick --out " + dir.path().string());
  ASSERT_EQ(bench.exit_code, 0) << bench.output;
  auto csv = ReadFile(dir / "tracker.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  ASSERT_GE(lines.size(), 3u) << *csv;
  EXPECT_EQ(lines[0],
            "store,trackers,rpc,concurrency,rps,p50_ms,p99_ms,errors,tracker_cpu_us,client_cpu_us");
  EXPECT_THAT(lines[1], ::testing::MatchesRegex(
                            "memory,1,Announce,50,[0-9.]+,[0-9.]+,[0-9.]+,0,[0-9.]+,[0-9.]+"));
  EXPECT_THAT(lines[2], ::testing::MatchesRegex(
                            "memory,1,Locate,50,[0-9.]+,[0-9.]+,[0-9.]+,0,[0-9.]+,[0-9.]+"));
  if (fs::exists("/usr/bin/redis-server")) {  // tools/install-deps.sh installs it
    ASSERT_EQ(lines.size(), 7u) << *csv;
    EXPECT_THAT(lines[3], ::testing::StartsWith("redis,1,Announce,50,"));
    EXPECT_THAT(lines[6], ::testing::StartsWith("redis,2,Locate,50,"));
    // The viewer through the loss of one of two trackers: it went on at the second.
    auto failover = ReadFile(dir / "failover.csv");
    ASSERT_TRUE(failover.ok()) << failover.status();
    EXPECT_THAT(*failover,
                ::testing::MatchesRegex("frames,kill_at_s,steady_ideal_share,failover_ideal_share,"
                                        "failed_over\n30,[0-9.]+,[01][.][0-9]+,[01][.][0-9]+,1\n"));
  }
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(fields.size(), 10u) << lines[i];
    EXPECT_GT(std::stod(fields[4]), 0) << lines[i];
    EXPECT_GT(std::stod(fields[8]), 0) << "no tracker CPU measured: " << lines[i];
    EXPECT_GT(std::stod(fields[9]), 0) << "no ghz CPU measured: " << lines[i];
    EXPECT_LE(std::stod(fields[5]), std::stod(fields[6])) << "p50 above p99: " << lines[i];
  }
  auto png = ReadFile(dir / "tracker.png");
  ASSERT_TRUE(png.ok());
  EXPECT_TRUE(png->starts_with("\x89PNG"));
  auto summary = ReadFile(dir / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("its rates are not measurements"));
}

TEST(Cli, BenchSoakRefusesADurationOutOfRangeAndWritesNothing) {
  TempDir dir;
  for (const char* minutes : {"0", "-1", "2000"}) {
    auto bad = RunCommand(absl::StrCat(IbrBinary(), " bench soak --minutes ", minutes, " --out ",
                                       (dir / "soak").string()));
    EXPECT_EQ(bad.exit_code, 1) << bad.output;
    EXPECT_THAT(bad.output, HasSubstr("--minutes must be in (0, 1440]")) << minutes;
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

// The smoke test of `ibr bench transport`: a real peer and nginx on loopback.
TEST(Cli, BenchTransportQuickWritesItsReport) {
  TempDir dir;
  auto bench = RunCommand(IbrBinary() + " bench transport --quick --out " + dir.path().string());
  ASSERT_EQ(bench.exit_code, 0) << bench.output;
  auto transport = ReadFile(dir / "transport.csv");
  ASSERT_TRUE(transport.ok());
  std::vector<std::string> lines = absl::StrSplit(*transport, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 7u) << *transport;
  EXPECT_EQ(lines[0], "system,parallel,mb_per_s,first_image_ms");
  for (const char* row : {"ibr,1,", "ibr,4,", "ibr,16,", "nginx,1,", "nginx,4,", "nginx,16,"}) {
    EXPECT_THAT(*transport, HasSubstr(std::string("\n") + row));
  }
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(fields.size(), 4u) << lines[i];
    EXPECT_GT(std::stod(fields[2]), 0) << lines[i];
  }
  auto swarm = ReadFile(dir / "swarm.csv");
  ASSERT_TRUE(swarm.ok());
  EXPECT_THAT(*swarm,
              ::testing::MatchesRegex("sources,fetchers,origin_share\n5,8,[01]\\.[0-9]+\n"));
  // Whole-scene fetches without and with 10 fake holders: every image delivered.
  auto fakes = ReadFile(dir / "fakes.csv");
  ASSERT_TRUE(fakes.ok());
  EXPECT_THAT(*fakes, ::testing::MatchesRegex(
                          "fakes,runs,median_s,failed_images\n0,1,[0-9.]+,0\n10,1,[0-9.]+,0\n"));
  auto summary = ReadFile(dir / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("Target, ibr at least 60% of nginx at 4 parallel"));
}

}  // namespace
}  // namespace ibr
