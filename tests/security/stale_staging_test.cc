// Stale staging directories: `kill -9` during `ibr scene synth` (or an
// import) leaves its `OUT.tmp-XXXXXX` staging directory behind. What must
// hold: every staging directory carries a marker with its writer's pid, and
// the next run for the same OUT removes those whose writer is gone; a
// directory without the marker, of another OUT, or of a live writer is never
// touched.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::TempDir;
using ::testing::ElementsAre;
using ::testing::IsEmpty;

// The names in `dir` that start with `prefix`, sorted.
std::vector<std::string> Named(const fs::path& dir, const std::string& prefix) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

// A pid that was ours and is gone.
pid_t DeadPid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  return child;
}

void MakeStaging(const fs::path& dir, pid_t pid) {
  fs::create_directories(dir / "images");
  ASSERT_TRUE(WriteFileAtomic(dir / "images" / "r.png", "half an image").ok());
  if (pid != 0) {
    ASSERT_TRUE(WriteFileAtomic(dir / kStagingMarkerName, absl::StrCat("pid ", pid, "\n")).ok());
  }
}

TEST(StaleStaging, OnlyMarkedDirectoriesOfAGoneWriterForThisPathAreRemoved) {
  TempDir dir;
  MakeStaging(dir / "out.tmp-dead01", DeadPid());
  MakeStaging(dir / "out.tmp-nomark", 0);          // not ours: no marker
  MakeStaging(dir / "out.tmp-alive1", getppid());  // its writer still runs
  MakeStaging(dir / "other.tmp-dead02", DeadPid());
  absl::StatusOr<StagingDir> staging = StagingDir::Create(dir / "out");
  ASSERT_TRUE(staging.ok()) << staging.status();
  EXPECT_TRUE(fs::exists(staging->path() / kStagingMarkerName));
  ASSERT_TRUE(WriteFileAtomic(staging->path() / "result", "done").ok());
  ASSERT_TRUE(staging->Commit(/*replace=*/false).ok());
  EXPECT_THAT(Named(dir.path(), "out"), ElementsAre("out", "out.tmp-alive1", "out.tmp-nomark"));
  EXPECT_THAT(Named(dir.path(), "other"), ElementsAre("other.tmp-dead02"));
  EXPECT_FALSE(fs::exists(dir / "out" / kStagingMarkerName));  // not part of the result
  EXPECT_TRUE(fs::exists(dir / "out" / "result"));
}

// The real thing: `ibr scene synth` killed with SIGKILL while it writes, then
// run again.
TEST(StaleStaging, ASynthKilledMidwayIsCleanedUpByTheNextRun) {
  TempDir dir;
  const fs::path out = dir / "scene";
  const pid_t child = fork();
  if (child == 0) {
    const std::string binary = IbrBinary();
    execl(binary.c_str(), binary.c_str(), "scene", "synth", "--width", "1280", "--height", "960",
          "--out", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Until its staging directory has the marker and a first image.
  bool writing = false;
  for (int i = 0; i < 600 && !writing; ++i) {
    for (const std::string& name : Named(dir.path(), "scene.tmp-")) {
      std::error_code ec;
      writing = writing || (fs::exists(dir / name / kStagingMarkerName, ec) &&
                            !fs::is_empty(dir / name / kImagesDirName, ec));
    }
    if (!writing) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(writing) << "synth never wrote an image";
  ASSERT_TRUE(WIFSIGNALED(status)) << "synth finished before it was killed";
  ASSERT_EQ(Named(dir.path(), "scene.tmp-").size(), 1u);
  EXPECT_FALSE(fs::exists(out));

  const auto again =
      RunCommand(IbrBinary() + " scene synth --width 64 --height 48 --out " + out.string());
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_THAT(Named(dir.path(), "scene.tmp-"), IsEmpty());
  EXPECT_TRUE(LoadScene(out).ok());
}

}  // namespace
}  // namespace ibr
