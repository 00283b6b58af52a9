// Oversized requests against memory, which need no certificate: a tracker
// and an origin as real `ibr` processes, and an attacker (this process)
// sending 15 MB requests from 12 threads at once, 60 in all, from a client
// that sends messages of any size. What must hold: each is refused
// (RESOURCE_EXHAUSTED), the server's resident memory grows by no more than
// kMaxGrowthBytes, and honest requests still work.
#include <glog/logging.h>
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/process.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "tests/support/ibr_commands.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::SynthCorridor;
using ::ibr::testing::TempDir;

constexpr size_t kAttackBytes = 15'000'000;
constexpr int kThreads = 24;
constexpr int kRequestsPerThread = 3;
constexpr long kMaxGrowthBytes = 160L << 20;

// A channel that sends messages of any size: the attacker's client.
std::shared_ptr<grpc::Channel> UnlimitedChannel(int port) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port),
                                   grpc::InsecureChannelCredentials(), args);
}

// The resident set of process `pid`, in bytes (VmRSS).
long ResidentBytes(int pid) {
  std::ifstream status(absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) != 0) continue;
    long kib = 0;
    std::string digits;
    for (const char c : line) {
      if (c >= '0' && c <= '9') digits += c;
    }
    CHECK(absl::SimpleAtoi(digits, &kib)) << line;
    return kib << 10;
  }
  return -1;
}

// `send` from kThreads threads, kRequestsPerThread times each, each on a
// channel of its own: how many came back refused (RESOURCE_EXHAUSTED: too
// large; UNAVAILABLE: the connection closed to get memory back) and how many
// came back OK.
struct Outcomes {
  int refused = 0;
  int ok = 0;
};
template <typename Send>
Outcomes Flood(int port, Send send) {
  std::atomic<int> refused{0}, ok{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      const auto channel = UnlimitedChannel(port);
      for (int i = 0; i < kRequestsPerThread; ++i) {
        const grpc::StatusCode code = send(channel).error_code();
        if (code == grpc::StatusCode::RESOURCE_EXHAUSTED || code == grpc::StatusCode::UNAVAILABLE) {
          ++refused;
        }
        if (code == grpc::StatusCode::OK) ++ok;
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  return {refused, ok};
}

class RequestMemoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string ibr = IbrBinary();
    ASSERT_EQ(SynthCorridor(dir_.path() / "scene", 160, 120).exit_code, 0);
    auto tracker =
        StartServerProcess({ibr, "tracker", "--listen", "127.0.0.1:0"}, dir_.path(), "tracker", 15);
    ASSERT_TRUE(tracker.ok()) << tracker.status();
    tracker_ = std::move(*tracker);
    auto origin = StartServerProcess(
        {ibr, "peer", "--origin", "--tracker", absl::StrCat("127.0.0.1:", tracker_.port), "--scene",
         (dir_.path() / "scene").string(), "--listen", "127.0.0.1:0"},
        dir_.path(), "origin", 15);
    ASSERT_TRUE(origin.ok()) << origin.status();
    origin_ = std::move(*origin);
  }

  // `ibr fetch` of every image through the tracker.
  void ExpectHonestFetchSucceeds() {
    const auto fetched = RunCommand(
        absl::StrCat("timeout 60 ", IbrBinary(), " fetch --tracker 127.0.0.1:", tracker_.port,
                     " --scene-name corridor --all --out ", (dir_.path() / "fetched").string()));
    EXPECT_EQ(fetched.exit_code, 0) << fetched.output;
    EXPECT_THAT(fetched.output, ::testing::HasSubstr("fetched 16 of 16 images"));
  }

  TempDir dir_;
  ServerProcess tracker_;
  ServerProcess origin_;
};

TEST_F(RequestMemoryTest, FifteenMegabyteLocatesLeaveTheTrackersMemoryBounded) {
  const long before = ResidentBytes(tracker_.process->pid());
  const Outcomes outcomes = Flood(tracker_.port, [](const std::shared_ptr<grpc::Channel>& channel) {
    v1::LocateRequest request;
    request.set_scene_id(std::string(kAttackBytes, 'a'));
    v1::LocateResponse response;
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(30)));
    return v1::Tracker::NewStub(channel)->Locate(&context, request, &response);
  });
  const long grown = ResidentBytes(tracker_.process->pid()) - before;
  // Under the tracker's limit (a manifest's), so some are parsed; none
  // locates anything.
  EXPECT_EQ(outcomes.ok, 0);
  EXPECT_GT(outcomes.refused, 0);
  EXPECT_LE(grown, kMaxGrowthBytes) << "the tracker grew by " << (grown >> 20) << " MiB";
  std::cout << "the tracker grew by " << (grown >> 20) << " MiB\n";
  ExpectHonestFetchSucceeds();
}

TEST_F(RequestMemoryTest, FifteenMegabyteFetchesLeaveAPeersMemoryBounded) {
  const long before = ResidentBytes(origin_.process->pid());
  const Outcomes outcomes = Flood(origin_.port, [](const std::shared_ptr<grpc::Channel>& channel) {
    v1::FetchRequest request;
    request.set_scene_id(std::string(kAttackBytes, 'a'));
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(30)));
    auto reader = v1::Peer::NewStub(channel)->Fetch(&context, request);
    v1::FetchChunk chunk;
    while (reader->Read(&chunk)) {
    }
    return reader->Finish();
  });
  const long grown = ResidentBytes(origin_.process->pid()) - before;
  EXPECT_EQ(outcomes.refused, kThreads * kRequestsPerThread);
  EXPECT_LE(grown, kMaxGrowthBytes) << "the origin grew by " << (grown >> 20) << " MiB";
  std::cout << "the origin grew by " << (grown >> 20) << " MiB\n";
  ExpectHonestFetchSucceeds();
}

}  // namespace
}  // namespace ibr
