#include "common/fs.h"

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

TEST(ReadFile, MissingFileNamesThePath) {
  TempDir dir;
  EXPECT_THAT(ReadFile(dir / "nope.txt").status(),
              StatusIs(absl::StatusCode::kNotFound, "nope.txt"));
}

TEST(WriteFileAtomic, WritesAndReplacesLeavingNoTemporaryFile) {
  TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "a.txt", "first").ok());
  ASSERT_TRUE(WriteFileAtomic(dir / "a.txt", "second").ok());
  EXPECT_EQ(*ReadFile(dir / "a.txt"), "second");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(StagingDir, UncommittedLeavesNothing) {
  TempDir dir;
  fs::path staged;
  {
    auto staging = StagingDir::Create(dir / "out");
    ASSERT_TRUE(staging.ok());
    staged = staging->path();
    ASSERT_TRUE(WriteFileAtomic(staged / "x", "x").ok());
  }
  EXPECT_FALSE(fs::exists(staged));
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(StagingDir, CommitRefusesToReplaceUnlessAsked) {
  TempDir dir;
  fs::create_directories(dir / "out");
  ASSERT_TRUE(WriteFileAtomic(dir / "out" / "old", "old").ok());
  {
    auto staging = StagingDir::Create(dir / "out");
    ASSERT_TRUE(staging.ok());
    ASSERT_TRUE(WriteFileAtomic(staging->path() / "new", "new").ok());
    EXPECT_THAT(staging->Commit(/*replace=*/false),
                StatusIs(absl::StatusCode::kAlreadyExists, "--force"));
  }
  EXPECT_TRUE(fs::exists(dir / "out" / "old"));
  auto staging = StagingDir::Create(dir / "out");
  ASSERT_TRUE(staging.ok());
  ASSERT_TRUE(WriteFileAtomic(staging->path() / "new", "new").ok());
  ASSERT_TRUE(staging->Commit(/*replace=*/true).ok());
  EXPECT_TRUE(fs::exists(dir / "out" / "new"));
  EXPECT_FALSE(fs::exists(dir / "out" / "old"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

}  // namespace
}  // namespace ibr
