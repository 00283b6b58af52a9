// `ibr demo` end to end: a tracker, an origin and peers as processes, and a
// viewer on the thesis's walk.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <regex>
#include <string>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

double JsonNumber(const std::string& json, const std::string& key) {
  std::smatch match;
  const std::regex pattern("\"" + key + "\": ([0-9.eE+-]+)");
  if (!std::regex_search(json, match, pattern)) return -1;
  double value = -1;
  (void)absl::SimpleAtod(match[1].str(), &value);
  return value;
}

TEST(Demo, RendersTheWalkWithTheIdealSetAndStopsEverythingCleanly) {
  TempDir dir;
  const fs::path out = dir / "demo";
  auto demo =
      RunCommand(absl::StrCat(IbrBinary(), " demo --frames 40 --width 160 --out ", out.string()));
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  EXPECT_THAT(demo.output, HasSubstr("demo: results in"));
  auto summary = ReadFile(out / "summary.json");
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(JsonNumber(*summary, "frames"), 40);
  // How soon the ideal set arrives depends on the machine's load: this bound
  // asserts that the buffer manager works, which leaves most frames without
  // their set if not.
  EXPECT_GE(JsonNumber(*summary, "ideal_set_share"), 0.6) << *summary;
  EXPECT_LE(JsonNumber(*summary, "ideal_share"), JsonNumber(*summary, "ideal_set_share"));
  EXPECT_GE(JsonNumber(*summary, "filled_mean"), 0) << *summary;
  EXPECT_LT(JsonNumber(*summary, "filled_mean"), 1) << *summary;
  EXPECT_EQ(JsonNumber(*summary, "failed"), 0);
  EXPECT_GT(fs::file_size(out / "demo.mp4"), 1000u);
  // Frames as PNGs only when asked for (--save-frames).
  EXPECT_FALSE(fs::exists(out / "frames"));
  // The quality against the ray-cast ground truth, beside the timing figures;
  // the bounds are far below a quiet machine's, leaving room for a loaded one
  // (late references, black frames) but not for a broken renderer.
  EXPECT_GT(JsonNumber(*summary, "psnr_mean"), 15) << *summary;
  EXPECT_GT(JsonNumber(*summary, "ssim_mean"), 0.3) << *summary;
  EXPECT_LE(JsonNumber(*summary, "ssim_mean"), 1) << *summary;
  EXPECT_THAT(*summary, ::testing::ContainsRegex("\"psnr\": \\[([0-9.]+, ){39}[0-9.]+\\]"));
  auto words = ReadFile(out / "summary.md");
  ASSERT_TRUE(words.ok());
  EXPECT_THAT(*words, HasSubstr("Quality against the ground truth"));
  EXPECT_THAT(*words, HasSubstr("A viewer flew 40 frames of the thesis's walk"));
  auto frames = ReadFile(out / "frames.csv");
  ASSERT_TRUE(frames.ok());
  EXPECT_THAT(*frames, ::testing::StartsWith(
                           "frame,ms,ideal,ideal_set,filled,mean_rank,method,texture,reason\n"));
  // No server logged an error (glog's E and F lines) and each stopped on SIGTERM.
  for (const auto& entry : fs::directory_iterator(out / "logs")) {
    if (entry.path().extension() != ".log") continue;
    auto log = ReadFile(entry.path());
    ASSERT_TRUE(log.ok());
    EXPECT_FALSE(std::regex_search(*log, std::regex("(^|\n)[EF][0-9]{8} ")))
        << entry.path() << ":\n"
        << *log;
    EXPECT_THAT(*log, HasSubstr("SIGTERM")) << entry.path();
  }

  // The video plays in browsers: H.264 in yuv420p.
  auto probe = RunCommand(
      "ffprobe -v error -select_streams v:0 -show_entries "
      "stream=codec_name,pix_fmt -of default=noprint_wrappers=1 " +
      (out / "demo.mp4").string());
  if (RunCommand("ffprobe -version").exit_code != 0) {
    std::cout << "[  SKIPPED ] the video's codec: ffprobe is not installed\n";
  } else if (demo.output.find("cannot encode H.264") != std::string::npos) {
    std::cout << "[  SKIPPED ] the video's codec: this FFmpeg has no H.264 encoder\n";
  } else {
    EXPECT_EQ(probe.output, "codec_name=h264\npix_fmt=yuv420p\n");
  }

  // A second, shorter run replaces the first whole: no frame, log or row of
  // the first survives; the scene is carried over, not synthesized again.
  ASSERT_TRUE(WriteFileAtomic(out / "stray.txt", "from before").ok());
  auto again = RunCommand(absl::StrCat(IbrBinary(),
                                       " demo --frames 5 --width 160 --save-frames "
                                       "--out ",
                                       out.string()));
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_THAT(again.output, ::testing::Not(HasSubstr("synthesizing")));
  EXPECT_FALSE(fs::exists(out / "stray.txt"));
  int pngs = 0;
  for (const auto& entry : fs::directory_iterator(out / "frames")) {
    pngs += entry.path().extension() == ".png";
  }
  EXPECT_EQ(pngs, 5);
  auto rows = ReadFile(out / "frames.csv");
  ASSERT_TRUE(rows.ok());
  EXPECT_EQ(std::count(rows->begin(), rows->end(), '\n'), 6);
  // Nothing is left beside it.
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    EXPECT_EQ(entry.path().filename(), "demo") << entry.path();
  }
}

// `ibr demo --scene DIR` flies any scene through the swarm: the scene is
// served as it is (nothing written into it), and nothing is scored.
TEST(Demo, FliesAnyScene) {
  TempDir dir;
  const fs::path scene = dir / "corridor";
  ASSERT_EQ(RunCommand(absl::StrCat(IbrBinary(), " scene synth --preset corridor --width 64 ",
                                    "--height 48 --supersample 1 --out ", scene.string()))
                .exit_code,
            0);
  const fs::path out = dir / "demo";
  auto demo = RunCommand(absl::StrCat(IbrBinary(), " demo --scene ", scene.string(),
                                      " --peers 1 --frames 8 --width 48 --out ", out.string()));
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  EXPECT_THAT(demo.output, HasSubstr("16 references have no depth map"));
  EXPECT_THAT(demo.output, ::testing::Not(HasSubstr("quality against the ground truth")));
  auto summary = ReadFile(out / "summary.json");
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(JsonNumber(*summary, "frames"), 8);
  EXPECT_EQ(JsonNumber(*summary, "failed"), 0);
  EXPECT_THAT(*summary, ::testing::Not(HasSubstr("psnr")));
  auto words = ReadFile(out / "summary.md");
  ASSERT_TRUE(words.ok());
  EXPECT_THAT(*words,
              HasSubstr("A viewer flew 8 frames along the references of " + scene.string()));
  EXPECT_FALSE(fs::exists(scene / "depth"));
  EXPECT_FALSE(fs::exists(out / "scene"));
}

}  // namespace
}  // namespace ibr
