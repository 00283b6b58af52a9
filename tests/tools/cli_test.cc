// The `ibr` command line as a user meets it, through the real binary: help,
// unknown commands and flags, errors that name the flag to change, output
// directories, and the ids a user types (scene-id prefixes, image names).
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "common/process.h"
#include "scene/scene.h"
#include "tests/support/ibr_commands.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::RunIbr;
using ::ibr::testing::SynthCorridor;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;
using ::testing::Not;

TEST(Cli, EveryCommandHasHelp) {
  for (const std::string command : {"",
                                    "scene",
                                    "scene synth",
                                    "scene import",
                                    "scene import-colmap",
                                    "scene export",
                                    "scene info",
                                    "scene depth",
                                    "scene shard",
                                    "render",
                                    "path",
                                    "eval",
                                    "bench",
                                    "bench cache",
                                    "bench render",
                                    "bench transport",
                                    "bench soak",
                                    "bench tracker",
                                    "tracker",
                                    "peer",
                                    "fetch",
                                    "scenes",
                                    "health",
                                    "view",
                                    "demo",
                                    "swarm",
                                    "swarm init",
                                    "swarm issue",
                                    "swarm revoke"}) {
    const auto result = RunIbr("" + command + " --help");
    EXPECT_EQ(result.exit_code, 0) << command << ": " << result.output;
    EXPECT_THAT(result.output, HasSubstr("Usage")) << command;
  }
}

TEST(Cli, NamesAnUnknownCommandAndPrintsItsVersion) {
  auto bogus = RunIbr("bogus");
  EXPECT_NE(bogus.exit_code, 0);
  EXPECT_THAT(bogus.output, HasSubstr("unknown command 'bogus' (commands: scene, render"));
  auto nested = RunIbr("-v scene bogus");
  EXPECT_NE(nested.exit_code, 0);
  EXPECT_THAT(nested.output, HasSubstr("unknown command 'scene bogus' (scene commands: synth"));
  EXPECT_THAT(bogus.output, ::testing::Not(HasSubstr("did you mean")));  // nothing is close
  auto typo = RunIbr("rendr --scene x");
  EXPECT_NE(typo.exit_code, 0);
  EXPECT_THAT(typo.output, HasSubstr("unknown command 'rendr'"));
  EXPECT_THAT(typo.output, HasSubstr("did you mean 'render'?"));
  auto prefix = RunIbr("scene synt");
  EXPECT_THAT(prefix.output, HasSubstr("did you mean 'synth'?"));
  auto version = RunIbr("--version");
  EXPECT_EQ(version.exit_code, 0) << version.output;
  EXPECT_THAT(version.output,
              ::testing::ContainsRegex("^ibr 0\\.[0-9]+\\.[0-9]+ \\(git [0-9a-f]{12}\\)"));
}

// --help-all: every command under its full name, with all of its options.
TEST(Cli, HelpAllShowsEveryCommandWithItsOptions) {
  auto all = RunIbr("--help-all");
  ASSERT_EQ(all.exit_code, 0) << all.output;
  for (const std::string command :
       {"scene synth", "scene import", "scene info",  "scene depth",  "scene shard",
        "render",      "eval",         "bench cache", "bench render", "bench transport",
        "tracker",     "peer",         "fetch",       "scenes",       "health",
        "view",        "demo",         "swarm init",  "swarm issue",  "swarm revoke"}) {
    EXPECT_THAT(all.output, HasSubstr("==== ibr " + command + " =")) << command;
  }
  // Options of commands two levels down, which CLI11's own --help-all leaves out.
  for (const char* option : {"--preset", "--supersample", "--replication", "--neighbours",
                             "--nginx", "--role", "--fault-drop", "--sweep-window"}) {
    EXPECT_THAT(all.output, HasSubstr(option)) << option;
  }
  auto scene = RunIbr("scene --help-all");
  ASSERT_EQ(scene.exit_code, 0) << scene.output;
  EXPECT_THAT(scene.output, HasSubstr("==== ibr scene synth ="));
  EXPECT_THAT(scene.output, ::testing::Not(HasSubstr("==== ibr render")));
}

// One meaning per flag name, and the allowed values of a choice in its help.
TEST(Cli, FlagsMeanOneThingAndChoicesListTheirValues) {
  // --window is the viewer's live window; the plane sweep's is --sweep-window.
  auto render = RunIbr("render --help");
  EXPECT_THAT(render.output, HasSubstr("--sweep-window"));
  EXPECT_THAT(render.output, ::testing::Not(HasSubstr("--window")));
  EXPECT_THAT(render.output, HasSubstr("{sad,zncc,census}"));
  // --name is an identity's (swarm issue); a scene's is --scene-name everywhere.
  auto import = RunIbr("scene import --help");
  EXPECT_THAT(import.output, HasSubstr("--scene-name"));
  EXPECT_THAT(import.output, ::testing::Not(HasSubstr("--name")));
  auto view = RunIbr("view --help");
  EXPECT_THAT(view.output, ::testing::ContainsRegex("--policy TEXT:\\{[a-z,]*lru[a-z,]*\\}"));
  auto bad = RunIbr(
      "view --tracker x --scene-name y --walk seed --out z "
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
    auto refused = RunIbr("" + command);
    EXPECT_NE(refused.exit_code, 0) << command;
    EXPECT_THAT(refused.output, HasSubstr(expected)) << command;
  }
  // The old spellings are in no help.
  EXPECT_THAT(RunIbr("fetch --help").output, ::testing::Not(HasSubstr("--images")));
}

TEST(Cli, GlobalVerboseWorksAfterTheCommandToo) {
  TempDir dir;
  const std::string synth =
      "scene synth --preset corridor --width 32 --height 24 --supersample 1 --out ";
  auto after = RunIbr(synth + (dir / "a").string() + " -v");
  EXPECT_EQ(after.exit_code, 0) << after.output;
  auto before = RunIbr("-v " + synth + (dir / "b").string());
  EXPECT_EQ(before.exit_code, 0) << before.output;
  auto wrong = RunIbr(synth + (dir / "c").string() + " --no-such-flag");
  EXPECT_EQ(wrong.exit_code, 2);
  EXPECT_THAT(wrong.output, HasSubstr("ibr: error: "));
  EXPECT_THAT(wrong.output, HasSubstr("--no-such-flag"));
  EXPECT_THAT(wrong.output, ::testing::Not(HasSubstr("did you mean")));
  auto typo = RunIbr(synth + (dir / "c").string() + " --widht 32");
  EXPECT_NE(typo.exit_code, 0);
  EXPECT_THAT(typo.output,
              HasSubstr("'--widht' is no option of `ibr scene synth`; did you mean '--width'?"));
  // Every global option: --tls after the command is read as the global one.
  auto tls = RunIbr("scenes --tracker 127.0.0.1:1 --tls " + (dir / "no-identity").string());
  EXPECT_EQ(tls.exit_code, 2) << tls.output;
  EXPECT_THAT(tls.output, HasSubstr("ibr: error: --tls: "));
}

// Input the command line cannot act on is refused, naming what was wrong.
TEST(Cli, AnUnknownPresetAMissingSceneAndAMalformedRangeAreRefused) {
  TempDir dir;
  auto unknown = RunIbr("scene synth --preset moon --out " + (dir / "x").string());
  EXPECT_NE(unknown.exit_code, 0);
  EXPECT_THAT(unknown.output, HasSubstr("moon"));
  // A value the parser refuses, or a required option left out: a usage error.
  for (const std::string& line :
       {"scene synth --width wide --out " + (dir / "x").string(), std::string("scene synth")}) {
    auto refused = RunIbr(line);
    EXPECT_EQ(refused.exit_code, 2) << line << ": " << refused.output;
    EXPECT_THAT(refused.output, ::testing::StartsWith("ibr: error: ")) << line;
  }
  auto missing = RunIbr("scene info " + (dir / "nothing").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.output, HasSubstr("ibr: error: "));
  EXPECT_THAT(missing.output, HasSubstr("scene.json"));
  auto no_depth =
      RunIbr("scene import-colmap --model " + dir.path().string() + " --images " +
             dir.path().string() + " --out " + (dir / "s").string() + " --depth-range 5");
  EXPECT_EQ(no_depth.exit_code, 1);
  EXPECT_THAT(no_depth.output, HasSubstr("--depth-range '5': expected NEAR,FAR"));
}

// The libraries name the options field; the command names the flag that sets it.
TEST(Cli, LibraryErrorsNameTheFlag) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 64, 48).exit_code, 0);
  // The targets' model has no 3D points, so every image needs the fallback.
  auto no_points = RunIbr("scene import-colmap --model " + scene + "/targets/sparse --images " +
                          scene + "/targets/images --out " + (dir / "imported").string());
  EXPECT_EQ(no_points.exit_code, 1);
  EXPECT_THAT(no_points.output, HasSubstr("and --depth-range is not set (the depth range"));
  EXPECT_THAT(no_points.output, Not(HasSubstr("Options.")));
  auto bad_range =
      RunIbr("scene import-colmap --model " + scene + "/targets/sparse --images " + scene +
             "/targets/images --out " + (dir / "imported").string() + " --depth-range 2,1");
  EXPECT_EQ(bad_range.exit_code, 1);
  EXPECT_THAT(bad_range.output, HasSubstr("--depth-range 2,1: need 0 < near < far"));
  auto shard = RunIbr("scene shard " + scene + " --peers 2 --replication 3 --out " +
                      (dir / "shards").string());
  EXPECT_EQ(shard.exit_code, 1);
  EXPECT_THAT(shard.output, HasSubstr("--replication 3: must be in [1, --peers 2]"));
  auto jobs = RunIbr("scene depth " + scene + " --jobs -1");
  EXPECT_EQ(jobs.exit_code, 1);
  EXPECT_THAT(jobs.output, HasSubstr("--jobs: -1: must be >= 0"));
  auto neighbours = RunIbr("scene depth " + scene + " --neighbours 40");
  EXPECT_EQ(neighbours.exit_code, 1);
  EXPECT_THAT(neighbours.output, HasSubstr("error: --neighbours: must be"));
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
           "bench cache --quick", "bench render --quick", "bench transport --quick",
           "bench soak --quick", "eval " + dir.path().string(),
           "view --scene-name corridor --walk seed --tracker 127.0.0.1:1", "demo"}) {
    auto refused = RunIbr(command + " --out " + mine.string());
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
  auto eval =
      RunIbr("eval " + dir.path().string() + " --method none --out " + (dir / "e").string());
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
    auto view = RunIbr("view --scene-id a --scene-name c --walk seed --method " + method +
                       " --out " + (dir / "v").string());
    EXPECT_EQ(view.exit_code, 1) << method;
    if (method == "oracle") {
      EXPECT_THAT(view.output, HasSubstr("--method oracle: not available in the viewer"));
      EXPECT_THAT(view.output, HasSubstr(allowed));
    } else {
      EXPECT_THAT(allowed, HasSubstr(method));
      EXPECT_THAT(view.output, HasSubstr("give exactly one of --scene DIR")) << method;
      EXPECT_THAT(view.output, ::testing::Not(HasSubstr("--method"))) << method;
    }
  }
  auto bogus =
      RunIbr("view --scene-name c --walk seed --method bogus --out " + (dir / "v").string());
  EXPECT_THAT(bogus.output, HasSubstr("--method bogus: unknown method; " + allowed));
  EXPECT_FALSE(fs::exists(dir / "v"));
}

// `ibr view --scene DIR` flies a scene from disk: no tracker, no server, no
// dev-mode warning, every byte from the disk.
TEST(Cli, ViewFliesASceneFromDiskWithoutASwarm) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 64, 48).exit_code, 0);
  const fs::path out = dir / "view";
  auto view =
      RunIbr("view --scene " + scene + " --walk interpolate --frames 6 --fps 0 --width 48 " +
             "--out " + out.string());
  ASSERT_EQ(view.exit_code, 0) << view.output;
  EXPECT_THAT(view.output, HasSubstr("6 frames"));
  EXPECT_THAT(view.output, ::testing::Not(HasSubstr("dev mode")));
  auto summary = ReadFile(out / "summary.json");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, ::testing::ContainsRegex("\"bytes_per_source\": \\{\"disk\": [1-9]"));
  EXPECT_TRUE(fs::exists(out / "view.mp4"));
  auto both = RunIbr("view --scene " + scene + " --scene-name corridor --walk seed --out " +
                     (dir / "v2").string());
  EXPECT_EQ(both.exit_code, 1);
  EXPECT_THAT(both.output, HasSubstr("give exactly one of --scene DIR"));
}

// A tracker and an origin on loopback: `ibr scenes` lists what the tracker
// knows; `ibr fetch` takes a unique prefix of the scene id and images by name
// or 0-based index, as the files are named.
TEST(Cli, ScenesListsATrackerAndFetchTakesIdsInTheUsersTerms) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 32, 24).exit_code, 0);
  auto loaded = LoadScene(scene);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const std::string id = SceneIdOf(loaded->manifest);
  auto tracker = StartServerProcess({IbrBinary(), "tracker", "--listen", "127.0.0.1:0"}, dir.path(),
                                    "tracker", 20);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  const std::string address = absl::StrCat("127.0.0.1:", tracker->port);
  auto origin = StartServerProcess({IbrBinary(), "peer", "--origin", "--scene", scene, "--tracker",
                                    address, "--listen", "127.0.0.1:0"},
                                   dir.path(), "origin", 20);
  ASSERT_TRUE(origin.ok()) << origin.status();

  auto scenes = RunIbr("scenes --tracker " + address);
  ASSERT_EQ(scenes.exit_code, 0) << scenes.output;
  EXPECT_THAT(scenes.output, ::testing::ContainsRegex(id + " +corridor +16 +1\n"));

  const std::string fetch =
      IbrBinary() + " fetch --tracker " + address + " --out " + (dir / "fetched").string();
  auto by_name =
      RunCommand(fetch + " --scene-id " + id.substr(0, 6) + " --only ref_003.png,0,ref_005");
  ASSERT_EQ(by_name.exit_code, 0) << by_name.output;
  EXPECT_THAT(by_name.output, HasSubstr("fetched 3 of 3 images"));
  for (const char* name : {"ref_000.png", "ref_003.png", "ref_005.png"}) {
    EXPECT_TRUE(fs::exists(dir / "fetched" / name)) << name;
  }
  auto upper =
      RunCommand(fetch + " --scene-id " + absl::AsciiStrToUpper(id.substr(0, 8)) + " --only 15");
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

}  // namespace
}  // namespace ibr
