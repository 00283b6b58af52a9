// `ibr demo` end to end: a tracker, an origin and peers as processes, and a
// viewer on the thesis's walk.
#include <filesystem>
#include <regex>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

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
  auto demo = RunCommand(absl::StrCat(IbrBinary(), " demo --frames 40 --width 160 --out ",
                                      out.string()));
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  EXPECT_THAT(demo.output, HasSubstr("demo: results in"));
  auto summary = ReadFile(out / "summary.json");
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(JsonNumber(*summary, "frames"), 40);
  // How soon the ideal set arrives depends on the machine's load (0.8 to 1.0
  // measured; the README's figure is from a quiet run): this asserts that the
  // buffer manager works, which leaves most frames without their set if not.
  EXPECT_GE(JsonNumber(*summary, "ideal_share"), 0.6) << *summary;
  EXPECT_EQ(JsonNumber(*summary, "failed"), 0);
  EXPECT_GT(fs::file_size(out / "demo.mp4"), 1000u);
  EXPECT_TRUE(fs::exists(out / "frames" / "frame-00039.png"));
  auto frames = ReadFile(out / "frames.csv");
  ASSERT_TRUE(frames.ok());
  EXPECT_THAT(*frames, ::testing::StartsWith("frame,ms,ideal,mean_rank,method,texture\n"));
  // No server logged an error (glog's E and F lines) and each stopped on SIGTERM.
  for (const auto& entry : fs::directory_iterator(out / "logs")) {
    if (entry.path().extension() != ".log") continue;
    auto log = ReadFile(entry.path());
    ASSERT_TRUE(log.ok());
    EXPECT_FALSE(std::regex_search(*log, std::regex("(^|\n)[EF][0-9]{8} ")))
        << entry.path() << ":\n" << *log;
    EXPECT_THAT(*log, HasSubstr("SIGTERM")) << entry.path();
  }
}

}  // namespace
}  // namespace ibr
