// The smoke tests of `ibr bench ...` through the real binary, each in its
// --quick form: the run succeeds and its report (CSV, Markdown, charts) exists
// and is well formed. The figures are not checked against targets here.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "common/fs.h"
#include "tests/support/ibr_commands.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::CommandResult;
using ::ibr::testing::RunCommand;
using ::ibr::testing::RunIbr;
using ::ibr::testing::TempDir;
using ::testing::HasSubstr;

// Whether `path` is a file that starts with the PNG signature.
bool IsPng(const fs::path& path) {
  const auto bytes = ReadFile(path);
  return bytes.ok() && bytes->starts_with("\x89PNG");
}

// Each test runs one bench into a directory of its own and reads its report.
class BenchCommandsTest : public ::testing::Test {
 protected:
  // `ibr bench NAME --quick --out DIR`, then the text of the report's `file`;
  // an error with the command's output where it failed.
  absl::StatusOr<std::string> RunQuick(const std::string& name, const std::string& file) {
    const CommandResult bench = RunIbr("bench " + name + " --quick --out " + dir_.path().string());
    if (bench.exit_code != 0) {
      return absl::InternalError(
          absl::StrCat("ibr bench ", name, " exited ", bench.exit_code, ": ", bench.output));
    }
    return ReadFile(dir_ / file);
  }

  TempDir dir_;
};

// The smoke test of `ibr bench cache`: its outputs exist and are well formed.
TEST_F(BenchCommandsTest, CacheQuickWritesItsReport) {
  const absl::StatusOr<std::string> csv = RunQuick("cache", "requests.csv");
  ASSERT_TRUE(csv.ok()) << csv.status();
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
  auto tables = ReadFile(dir_ / "tables.md");
  ASSERT_TRUE(tables.ok());
  EXPECT_THAT(*tables, HasSubstr("## Targets"));
  EXPECT_THAT(*tables, HasSubstr("Table 3.1"));
  for (const char* png : {"failures.png", "movements.png"}) EXPECT_TRUE(IsPng(dir_ / png)) << png;
}

// The smoke test of `ibr bench render`: its outputs exist and are well formed.
TEST_F(BenchCommandsTest, RenderQuickWritesItsReport) {
  const absl::StatusOr<std::string> csv = RunQuick("render", "results.csv");
  ASSERT_TRUE(csv.ok()) << csv.status();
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
  auto summary = ReadFile(dir_ / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("## rotation"));
  EXPECT_THAT(*summary, HasSubstr("oracle (the floor)"));
  EXPECT_TRUE(IsPng(dir_ / "pareto.png"));
  // The contention rows: this process's policy, then a child `ibr` with
  // libgomp's default, each a render and a precompute, quiet and contended.
  auto contention = ReadFile(dir_ / "contention.csv");
  ASSERT_TRUE(contention.ok()) << contention.status();
  lines = absl::StrSplit(*contention, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 5u) << *contention;
  EXPECT_EQ(lines[0], "policy,process,work,scene,size,busy_processes,quiet_ms,contended_ms,ratio");
  const std::string number = ",[0-9]+\\.[0-9]+";
  const std::string rest = absl::StrCat(",corridor,160x120,[1-9][0-9]*", number, number, number);
  // This process's policy is whatever the test's environment gives `ibr`
  // (tests/tools/main_test.cc checks which that is).
  EXPECT_THAT(lines[1], ::testing::MatchesRegex(absl::StrCat("[^,]+,this,render", rest)));
  EXPECT_THAT(lines[2], ::testing::MatchesRegex(absl::StrCat("[^,]+,this,precompute", rest)));
  EXPECT_THAT(lines[3],
              ::testing::MatchesRegex(absl::StrCat("GOMP_SPINCOUNT=300000,child,render", rest)));
  EXPECT_THAT(lines[4], ::testing::MatchesRegex(
                            absl::StrCat("GOMP_SPINCOUNT=300000,child,precompute", rest)));
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> fields = absl::StrSplit(lines[i], ',');
    EXPECT_GT(std::stod(fields[6]), 0) << lines[i];
    EXPECT_GT(std::stod(fields[7]), 0) << lines[i];
  }
  EXPECT_THAT(*summary, HasSubstr("## Under contention"));
  EXPECT_THAT(*summary, HasSubstr("| GOMP_SPINCOUNT=300000 | child | precompute |"));
  EXPECT_THAT(*summary, ::testing::ContainsRegex("target, render and precompute at most 2.5x"));
  EXPECT_FALSE(fs::exists(dir_ / "contention-children")) << "the children's outputs are removed";
}

// The smoke test of `ibr bench soak --adversary`: the swarm under kills,
// drops, a corrupting peer and the adversary's attacks for 20 s; what was
// delivered is intact, nothing crashed, and every attack met its defence.
TEST_F(BenchCommandsTest, SoakQuickDeliversOnlyIntactFilesAndWritesItsReport) {
  const absl::StatusOr<std::string> json = RunQuick("soak --adversary", "summary.json");
  ASSERT_TRUE(json.ok()) << json.status();
  for (const char* field : {"\"corrupt_delivered\": 0,", "\"crashes\": 0,"}) {
    EXPECT_THAT(*json, HasSubstr(field)) << *json;
  }
  EXPECT_THAT(*json, ::testing::ContainsRegex("\"complete_fetch_share\": [01]\\.[0-9]+,"));
  for (const char* attack :
       {"replicate-duplicates", "half-open-flood", "fake-holder", "impersonate", "squat-name",
        "fill-table", "key-injection", "stream-flood", "large-request"}) {
    // Tried; that each try met its defence is the verdict below (and the
    // exit status: one that did not fails the run).
    EXPECT_THAT(*json, ::testing::ContainsRegex(
                           absl::StrCat("\\{\"attack\": \"", attack, "\", \"tries\": [1-9]")))
        << attack;
  }
  for (const char* field : {"images_delivered", "frames_rendered", "peer_kills"}) {
    EXPECT_THAT(*json, ::testing::ContainsRegex(absl::StrCat("\"", field, "\": [1-9]"))) << *json;
  }
  for (const char* process : {"tracker", "origin", "peer-0", "bench (fetchers)"}) {
    EXPECT_THAT(*json, HasSubstr(absl::StrCat("{\"process\": \"", process, "\", \"start\": ")));
  }
  auto rss = ReadFile(dir_ / "rss.csv");
  ASSERT_TRUE(rss.ok());
  std::vector<std::string> lines = absl::StrSplit(*rss, '\n', absl::SkipEmpty());
  ASSERT_GT(lines.size(), 4u * 20);  // 4 processes sampled every 250 ms for 20 s
  EXPECT_EQ(lines[0], "t_s,process,rss_kib");
  for (size_t i = 1; i < lines.size(); ++i) {
    EXPECT_THAT(lines[i], ::testing::MatchesRegex("[0-9.]+,[a-z0-9 ()-]+,[1-9][0-9]*")) << i;
  }
  auto summary = ReadFile(dir_ / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("0 corrupt images delivered: met; 0 crashes: met"));
  EXPECT_THAT(*summary, HasSubstr("every attack answered as the defence does: met"));
  EXPECT_TRUE(fs::exists(dir_ / "logs" / "tracker.log"));
  EXPECT_FALSE(fs::exists(dir_ / "work")) << "the scene and identities are removed";
}

TEST_F(BenchCommandsTest, SoakRefusesADurationOutOfRangeAndWritesNothing) {
  for (const char* minutes : {"0", "-1", "2000"}) {
    auto bad =
        RunIbr(absl::StrCat("bench soak --minutes ", minutes, " --out ", (dir_ / "soak").string()));
    EXPECT_EQ(bad.exit_code, 1) << bad.output;
    EXPECT_THAT(bad.output, HasSubstr("--minutes must be in (0, 1440]")) << minutes;
  }
  EXPECT_TRUE(fs::is_empty(dir_.path()));
}

// The smoke test of `ibr bench tracker`: ghz against a real tracker.
TEST_F(BenchCommandsTest, TrackerQuickWritesItsReport) {
  if (RunCommand("command -v ghz || test -x /usr/local/bin/ghz || test -x $HOME/go/bin/ghz")
          .exit_code != 0) {
    GTEST_SKIP() << "ghz is not installed (tools/install-ghz.sh; `make test` runs it)";
  }
  const absl::StatusOr<std::string> csv = RunQuick("tracker", "tracker.csv");
  ASSERT_TRUE(csv.ok()) << csv.status();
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
    auto failover = ReadFile(dir_ / "failover.csv");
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
  EXPECT_TRUE(IsPng(dir_ / "tracker.png"));
  auto summary = ReadFile(dir_ / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("its rates are not measurements"));
}

// The smoke test of `ibr bench transport`: a real peer and nginx on loopback.
TEST_F(BenchCommandsTest, TransportQuickWritesItsReport) {
  const absl::StatusOr<std::string> transport = RunQuick("transport", "transport.csv");
  ASSERT_TRUE(transport.ok()) << transport.status();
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
  auto swarm = ReadFile(dir_ / "swarm.csv");
  ASSERT_TRUE(swarm.ok());
  EXPECT_THAT(*swarm,
              ::testing::MatchesRegex("sources,fetchers,origin_share\n5,8,[01]\\.[0-9]+\n"));
  // Whole-scene fetches without and with 10 fake holders: every image delivered.
  auto fakes = ReadFile(dir_ / "fakes.csv");
  ASSERT_TRUE(fakes.ok());
  EXPECT_THAT(*fakes, ::testing::MatchesRegex(
                          "fakes,runs,median_s,failed_images\n0,1,[0-9.]+,0\n10,1,[0-9.]+,0\n"));
  auto summary = ReadFile(dir_ / "summary.md");
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(*summary, HasSubstr("Target, ibr at least 60% of nginx at 4 parallel"));
}

}  // namespace
}  // namespace ibr
