// Descriptor exhaustion, which needs no certificate: a tracker and an origin
// as real `ibr` processes limited to 192 open descriptors (prlimit), and an
// attacker (this process) opening more TCP connections to each than that and
// never speaking. gRPC's accept then fails with "Too many open files", and
// gRPC stops accepting on that listener for good. What must hold: once the
// attacker's connections close, each server accepts again by itself (its
// RpcServer builds it again on the same port), and an honest `ibr fetch`
// gets every image.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/process.h"
#include "tests/support/ibr_commands.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

using ::ibr::testing::ConnectToLoopback;
using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::SynthCorridor;
using ::ibr::testing::TempDir;

constexpr int kDescriptorLimit = 192;
constexpr int kAttackConnections = 300;  // per server, past the limit

// TCP connections to 127.0.0.1:port that never send a byte; closed when this
// goes.
class SilentConnections {
 public:
  SilentConnections(int port, int count) {
    for (int i = 0; i < count; ++i) fds_.push_back(ConnectToLoopback(port));
  }
  ~SilentConnections() {
    for (const int fd : fds_) close(fd);
  }
  SilentConnections(const SilentConnections&) = delete;
  SilentConnections& operator=(const SilentConnections&) = delete;

 private:
  std::vector<int> fds_;
};

// Waits up to `timeout_s` for `process`'s log to hold `text`.
bool LogShows(ChildProcess& process, const std::string& text, double timeout_s) {
  const absl::Time deadline = absl::Now() + absl::Seconds(timeout_s);
  while (process.log().find(text) == std::string::npos) {
    if (absl::Now() > deadline) return false;
    absl::SleepFor(absl::Milliseconds(100));
  }
  return true;
}

TEST(DescriptorExhaustionTest, ServersAcceptAgainOnceAFloodOfConnectionsCloses) {
  TempDir dir;
  const std::string ibr = IbrBinary();
  const fs::path scene = dir.path() / "scene";
  ASSERT_EQ(SynthCorridor(scene, 160, 120).exit_code, 0);
  const std::vector<std::string> limited = {
      "/usr/bin/prlimit", absl::StrCat("--nofile=", kDescriptorLimit, ":", kDescriptorLimit), "--",
      ibr};
  auto with_limit = [&](std::vector<std::string> args) {
    args.insert(args.begin(), limited.begin(), limited.end());
    return args;
  };
  auto tracker = StartServerProcess(with_limit({"tracker", "--listen", "127.0.0.1:0"}), dir.path(),
                                    "tracker", 15);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  const std::string tracker_address = absl::StrCat("127.0.0.1:", tracker->port);
  auto origin =
      StartServerProcess(with_limit({"peer", "--origin", "--tracker", tracker_address, "--scene",
                                     scene.string(), "--listen", "127.0.0.1:0"}),
                         dir.path(), "origin", 15);
  ASSERT_TRUE(origin.ok()) << origin.status();
  const std::string fetch = absl::StrCat(ibr, " fetch --tracker ", tracker_address,
                                         " --scene-name corridor --all --out ");

  {
    const SilentConnections at_tracker(tracker->port, kAttackConnections);
    const SilentConnections at_origin(origin->port, kAttackConnections);
    // The attack took: each server ran out of descriptors accepting them.
    ASSERT_TRUE(LogShows(*tracker->process, "Too many open files", 15)) << tracker->process->log();
    ASSERT_TRUE(LogShows(*origin->process, "Too many open files", 15)) << origin->process->log();
  }
  // Closed: both accept again, and the honest fetch gets every image.
  EXPECT_TRUE(LogShows(*tracker->process, "built again on the same port", 20))
      << tracker->process->log();
  EXPECT_TRUE(LogShows(*origin->process, "built again on the same port", 20))
      << origin->process->log();
  const auto fetched =
      RunCommand(absl::StrCat("timeout 60 ", fetch, (dir.path() / "out").string()));
  EXPECT_EQ(fetched.exit_code, 0) << fetched.output;
  EXPECT_THAT(fetched.output, ::testing::HasSubstr("fetched 16 of 16 images"));
  EXPECT_TRUE(tracker->process->running());
  EXPECT_TRUE(origin->process->running());
}

}  // namespace
}  // namespace ibr
