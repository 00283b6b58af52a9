// `ibr render` and `ibr eval` through the real binary, on the synthetic
// corridor: the views and their quality against the held-out images, a
// recorded camera path as targets, depth maps warped where `ibr scene depth`
// wrote them, and the paper table of every target.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "scene/image_header.h"
#include "scene/io/camera_path.h"
#include "scene/io/colmap.h"
#include "tests/support/ibr_commands.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::RenderTargets;
using ::ibr::testing::RunIbr;
using ::ibr::testing::SynthCorridor;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

TEST(RenderCommand, WritesViewsAndTheirQuality) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 96, 72).exit_code, 0);
  auto render = RenderTargets(scene, dir / "out");
  ASSERT_EQ(render.exit_code, 0) << render.output;
  auto csv = ReadFile(dir / "out" / "render.csv");
  ASSERT_TRUE(csv.ok());
  std::vector<std::string> lines = absl::StrSplit(*csv, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 9u);  // header and 8 targets
  EXPECT_EQ(lines[0], "name,method,ms,psnr,psnr_covered,ssim,coverage");
  // psnr is the whole image's, as in eval: never above the covered pixels' alone
  // where some pixel is uncovered.
  for (size_t i = 1; i < lines.size(); ++i) {
    std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(fields.size(), 7u) << lines[i];
    double psnr, covered, coverage;
    ASSERT_TRUE(absl::SimpleAtod(fields[3], &psnr) && absl::SimpleAtod(fields[4], &covered) &&
                absl::SimpleAtod(fields[6], &coverage));
    if (coverage < 1) {
      EXPECT_LE(psnr, covered) << lines[i];
    }
  }
  EXPECT_THAT(*csv, HasSubstr("tgt_007.png,nearest,"));  // coincides with a reference
  EXPECT_THAT(*csv, HasSubstr("tgt_000.png,epipolar,"));
  EXPECT_TRUE(ReadFile(dir / "out" / "tgt_000.png").ok());
  auto bad = RunIbr("render --scene " + scene + " --targets " + scene + "/targets/sparse --out " +
                    (dir / "o2").string() + " --method nope");
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("unknown method 'nope'"));
}

// A camera path file, as `ibr view --record` writes it, is a set of targets
// too: rendered with the scene's camera, named like the viewer's frames.
TEST(RenderCommand, TakesARecordedPath) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 64, 48).exit_code, 0);
  auto targets = ReadColmapModel(dir / "corridor" / "targets" / "sparse");
  ASSERT_TRUE(targets.ok()) << targets.status();
  ASSERT_TRUE(WriteCameraPath(dir / "flown.txt", {targets->images[0].cam_from_world,
                                                  targets->images[1].cam_from_world})
                  .ok());
  auto render = RunIbr("render --scene " + scene + " --targets " + (dir / "flown.txt").string() +
                       " --out " + (dir / "out").string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_THAT(render.output, HasSubstr("wrote 2 views"));
  auto csv = ReadFile(dir / "out" / "render.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_THAT(*csv, HasSubstr("\nframe-00000.png,"));
  EXPECT_THAT(*csv, HasSubstr("\nframe-00001.png,"));
  EXPECT_TRUE(ReadFile(dir / "out" / "frame-00001.png").ok());
  ASSERT_TRUE(WriteFileAtomic(dir / "bad.txt", "1 0 0 0 0 0\n").ok());
  auto bad = RunIbr("render --scene " + scene + " --targets " + (dir / "bad.txt").string() +
                    " --out " + (dir / "bad").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("bad.txt:1: expected 7 numbers"));
}

// `ibr path` writes a camera path over the references, and `ibr render
// --path` renders it, at --width, into a video beside the frames.
TEST(RenderCommand, RendersAGeneratedPathIntoAVideo) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 64, 48).exit_code, 0);
  const fs::path path = dir / "paths" / "spline.txt";
  auto made = RunIbr("path " + scene + " --kind interpolate --frames 6 --out " + path.string());
  ASSERT_EQ(made.exit_code, 0) << made.output;
  EXPECT_THAT(made.output, HasSubstr("wrote 6 poses (interpolate over 16 references)"));
  auto poses = ReadCameraPath(path);
  ASSERT_TRUE(poses.ok()) << poses.status();
  EXPECT_EQ(poses->size(), 6u);
  const fs::path video = dir / "videos" / "fly.mp4";
  auto render = RunIbr("render --scene " + scene + " --path " + path.string() + " --out " +
                       (dir / "out").string() + " --width 32 --video " + video.string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_THAT(render.output, HasSubstr("wrote " + video.string()));
  EXPECT_GT(fs::file_size(video), 0u);
  EXPECT_FALSE(fs::exists(dir / "videos" / ".fly.mp4.tmp.mp4"));
  auto frame = ReadFile(dir / "out" / "frame-00005.png");
  ASSERT_TRUE(frame.ok());
  auto header = ReadImageHeader(*frame);
  ASSERT_TRUE(header.ok());
  EXPECT_EQ(header->width, 32);
  EXPECT_EQ(header->height, 24);

  auto both = RunIbr("render --scene " + scene + " --path " + path.string() + " --targets " +
                     path.string() + " --out " + (dir / "o2").string());
  EXPECT_EQ(both.exit_code, 2) << both.output;
  auto neither = RunIbr("render --scene " + scene + " --out " + (dir / "o3").string());
  EXPECT_EQ(neither.exit_code, 1);
  EXPECT_THAT(neither.output, HasSubstr("give the targets as --targets MODEL or --path FILE"));
  auto avi = RunIbr("render --scene " + scene + " --path " + path.string() + " --out " +
                    (dir / "o4").string() + " --video x.avi");
  EXPECT_THAT(avi.output, HasSubstr("--video x.avi --fps 30: need a .mp4 file"));
  auto kind = RunIbr("path " + scene + " --kind circle --out " + (dir / "c.txt").string());
  EXPECT_EQ(kind.exit_code, 2);
  EXPECT_THAT(kind.output, HasSubstr("--kind"));
}

TEST(RenderCommand, WarpsTheMapsOfSceneDepthAndAMissingOneFallsBackToSearch) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 96, 72).exit_code, 0);
  auto depth = RunIbr("scene depth " + scene);
  ASSERT_EQ(depth.exit_code, 0) << depth.output;
  EXPECT_THAT(depth.output, HasSubstr("16 depth maps computed"));
  // A line per map: its density by provenance, texture and reprojection error.
  EXPECT_THAT(depth.output, HasSubstr("id  dense  estimated  fused  completed  textured"));
  EXPECT_THAT(depth.output, ::testing::ContainsRegex("\n +1 +[0-9]+% .* px  ref_000.png\n"));
  auto patch_match = RunIbr("scene depth --estimator patchmatch --max-size 64 " + scene);
  ASSERT_EQ(patch_match.exit_code, 0) << patch_match.output;
  EXPECT_THAT(patch_match.output, HasSubstr("16 depth maps computed"));
  auto bad = RunIbr("scene depth --max-size 8 " + scene);
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.output, HasSubstr("--max-size: 8: must be 0 (full size) or >= 32"));
  ASSERT_EQ(RunIbr("scene depth " + scene).exit_code, 0);
  auto again = RunIbr("scene depth " + scene);
  EXPECT_THAT(again.output, HasSubstr("all 16 depth maps up to date"));
  auto warped = RenderTargets(scene, dir / "warped");
  ASSERT_EQ(warped.exit_code, 0) << warped.output;
  auto csv = ReadFile(dir / "warped" / "render.csv");
  ASSERT_TRUE(csv.ok());
  EXPECT_THAT(*csv, HasSubstr("tgt_000.png,depth,"));
  // One map corrupted on disk: its reference is used without it, with a warning.
  ASSERT_TRUE(WriteFileAtomic(fs::path(scene) / "depth" / "3.png", "not a png").ok());
  auto fallback = RenderTargets(scene, dir / "fallback");
  ASSERT_EQ(fallback.exit_code, 0) << fallback.output;
  EXPECT_THAT(fallback.output, HasSubstr("depth/3.png"));
  EXPECT_THAT(fallback.output, HasSubstr("ref_002.png is used without it"));  // image id 3
  auto info = RunIbr("scene info " + scene);
  EXPECT_THAT(info.output, HasSubstr("depth maps: 16 listed, 15 present"));
}

TEST(EvalCommand, ScoresEveryTargetAndWritesThePaperTable) {
  TempDir dir;
  const std::string scene = (dir / "corridor").string();
  ASSERT_EQ(SynthCorridor(scene, 64, 48).exit_code, 0);
  const std::string out = (dir / "eval").string();
  auto eval = RunIbr("eval " + scene + " --out " + out + " --save-images");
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

  auto twice = RunIbr("eval " + scene + " --method auto --method auto");
  EXPECT_EQ(twice.exit_code, 1);
  EXPECT_THAT(twice.output, HasSubstr("--method auto: given twice"));
  auto bogus = RunIbr("eval " + scene + " --method nope");
  EXPECT_THAT(bogus.output, HasSubstr("--method: unknown method 'nope'"));
  fs::remove_all(fs::path(scene) / "targets" / "depth");
  auto oracle = RunIbr("eval " + scene + " --method oracle --out " + out);
  EXPECT_EQ(oracle.exit_code, 1);
  EXPECT_THAT(oracle.output, HasSubstr("--method oracle needs the targets' true depth in"));
  fs::remove_all(fs::path(scene) / "targets");
  auto none = RunIbr("eval " + scene + " --out " + out);
  EXPECT_EQ(none.exit_code, 1);
  EXPECT_THAT(none.output, HasSubstr("targets/sparse: no held-out targets"));
}

}  // namespace
}  // namespace ibr
