// A full disk under `ibr scene shard` and the file layer, on a tmpfs of 16 KiB
// (needs root and CAP_SYS_ADMIN; skipped without). What must hold: ENOSPC
// (and EDQUOT) is RESOURCE_EXHAUSTED, "no space left on device", naming the
// path, never a bare "Input/output error"; and a failed write leaves nothing.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <system_error>

#include "common/fs.h"
#include "scene/io/shard.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;
using ::testing::HasSubstr;

class FullDiskTest : public ::testing::Test {
 protected:
  void SetUp() override {
    disk_ = dir_ / "disk";
    fs::create_directories(disk_);
    // 16 KiB: four pages, less than a shard of the tiny scene.
    if (mount("tmpfs", disk_.c_str(), "tmpfs", 0, "size=16k") != 0) {
      GTEST_SKIP() << "cannot mount a tmpfs (" << std::strerror(errno) << "): needs root";
    }
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) umount2(disk_.c_str(), MNT_DETACH);
  }

  TempDir dir_;
  fs::path disk_;
  bool mounted_ = false;
};

TEST_F(FullDiskTest, AWriteSaysNoSpaceLeftNamingThePath) {
  const fs::path path = disk_ / "big";
  EXPECT_THAT(WriteFileAtomic(path, std::string(1 << 20, 'x')),
              StatusIs(absl::StatusCode::kResourceExhausted,
                       path.string() + ": write failed: no space left on device"));
  EXPECT_TRUE(fs::is_empty(disk_));  // the temporary file is gone too
}

TEST_F(FullDiskTest, ShardOnAFullDiskSaysSoAndLeavesNothing) {
  WriteTinyScene(dir_ / "scene", 16);
  const auto result = RunCommand(IbrBinary() + " scene shard " + (dir_ / "scene").string() +
                                 " --peers 2 --out " + (disk_ / "shards").string());
  EXPECT_NE(result.exit_code, 0);
  EXPECT_THAT(result.output, HasSubstr("no space left on device"));
  EXPECT_THAT(result.output, HasSubstr(disk_.string()));
  EXPECT_TRUE(fs::is_empty(disk_));
  // The honest path: the same shard where there is room.
  const auto fits = RunCommand(IbrBinary() + " scene shard " + (dir_ / "scene").string() +
                               " --peers 2 --out " + (dir_ / "shards").string());
  EXPECT_EQ(fits.exit_code, 0) << fits.output;
}

TEST(FileError, FullDiskAndQuotaAreResourceExhaustedOthersKeepTheirMeaning) {
  EXPECT_THAT(FileError("/o/s", "write failed", ENOSPC),
              StatusIs(absl::StatusCode::kResourceExhausted,
                       "/o/s: write failed: no space left on device"));
  EXPECT_THAT(FileError("/o/s", "write failed", EDQUOT),
              StatusIs(absl::StatusCode::kResourceExhausted, "no space left on device"));
  EXPECT_THAT(
      FileError("/o/s", "write failed", std::make_error_code(std::errc::no_space_on_device)),
      StatusIs(absl::StatusCode::kResourceExhausted, "/o/s: write failed: no space"));
  EXPECT_THAT(FileError("/o/s", "open", ENOENT), StatusIs(absl::StatusCode::kNotFound, "/o/s"));
  EXPECT_THAT(FileError("/o/s", "open", EACCES),
              StatusIs(absl::StatusCode::kPermissionDenied, "/o/s"));
  EXPECT_THAT(FileError("/o/s", "flush failed", EIO),
              StatusIs(absl::StatusCode::kInternal, "/o/s: flush failed: Input/output error"));
}

}  // namespace
}  // namespace ibr
