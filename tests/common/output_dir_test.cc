#include "common/output_dir.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "common/fs.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

TEST(OutputDir, ReplacesAPreviousRunWhole) {
  TempDir dir;
  {
    auto first = OutputDir::Create(dir / "out", "test", /*force=*/false);
    ASSERT_TRUE(first.ok()) << first.status();
    ASSERT_TRUE(WriteFileAtomic(first->path() / "frame-1.png", "1").ok());
    fs::create_directories(first->path() / "cache");
    ASSERT_TRUE(WriteFileAtomic(first->path() / "cache" / "kept", "k").ok());
    ASSERT_TRUE(first->Commit().ok());
  }
  EXPECT_TRUE(fs::exists(dir / "out" / kOutputMarkerName));
  // Not mkdtemp's 0700: the umask's, as for any directory.
  const mode_t mask = umask(0);
  umask(mask);
  EXPECT_EQ(static_cast<unsigned>(fs::status(dir / "out").permissions()), 0777u & ~mask);
  auto second = OutputDir::Create(dir / "out", "test", /*force=*/false);
  ASSERT_TRUE(second.ok()) << second.status();
  ASSERT_TRUE(second->Keep("cache").ok());
  ASSERT_TRUE(second->Keep("absent").ok());
  ASSERT_TRUE(WriteFileAtomic(second->path() / "summary.json", "{}").ok());
  // Until Commit the previous run is untouched.
  EXPECT_TRUE(fs::exists(dir / "out" / "frame-1.png"));
  ASSERT_TRUE(second->Commit().ok());
  EXPECT_FALSE(fs::exists(dir / "out" / "frame-1.png"));
  EXPECT_TRUE(fs::exists(dir / "out" / "summary.json"));
  EXPECT_EQ(*ReadFile(dir / "out" / "cache" / "kept"), "k");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(OutputDir, RefusesSomeoneElsesDirectoryUnlessForced) {
  TempDir dir;
  fs::create_directories(dir / "home");
  ASSERT_TRUE(WriteFileAtomic(dir / "home" / "thesis.tex", "precious").ok());
  EXPECT_THAT(OutputDir::Create(dir / "home", "test", /*force=*/false).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "--force"));
  EXPECT_TRUE(fs::exists(dir / "home" / "thesis.tex"));
  ASSERT_TRUE(WriteFileAtomic(dir / "file", "x").ok());
  EXPECT_THAT(OutputDir::Create(dir / "file", "test", /*force=*/true).status(),
              StatusIs(absl::StatusCode::kFailedPrecondition, "is a file"));
  // An empty directory is free to use.
  fs::create_directories(dir / "empty");
  EXPECT_TRUE(OutputDir::Create(dir / "empty", "test", /*force=*/false).ok());
  auto forced = OutputDir::Create(dir / "home", "test", /*force=*/true);
  ASSERT_TRUE(forced.ok()) << forced.status();
  ASSERT_TRUE(forced->Commit().ok());
  EXPECT_FALSE(fs::exists(dir / "home" / "thesis.tex"));
}

TEST(OutputDir, AFailedRunLeavesThePreviousOutput) {
  TempDir dir;
  {
    auto first = OutputDir::Create(dir / "out", "test", /*force=*/false);
    ASSERT_TRUE(first.ok());
    ASSERT_TRUE(WriteFileAtomic(first->path() / "old", "old").ok());
    ASSERT_TRUE(first->Commit().ok());
  }
  {
    auto failed = OutputDir::Create(dir / "out", "test", /*force=*/false);
    ASSERT_TRUE(failed.ok());
    ASSERT_TRUE(WriteFileAtomic(failed->path() / "half", "h").ok());
  }
  EXPECT_TRUE(fs::exists(dir / "out" / "old"));
  EXPECT_FALSE(fs::exists(dir / "out" / "half"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

}  // namespace
}  // namespace ibr
