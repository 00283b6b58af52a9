// The GrpcFetcher without a swarm: its cost model and deadlines (the pure
// functions of peer/internal/source_choice.h), its options, and how it gives
// up when no one holds an image. The swarm tests (tests/net/swarm_test.cc)
// check the transfers themselves with real peers.
#include "peer/grpc_fetcher.h"

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "peer/internal/source_choice.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "tests/support/test_support.h"
#include "tracker/tracker_service.h"

namespace ibr {
namespace {

using ::ibr::internal::ChooseSource;
using ::ibr::internal::CostModel;
using ::ibr::internal::ExpectedSeconds;
using ::ibr::internal::SourceView;
using ::ibr::internal::StreamDeadline;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;
using ::ibr::testing::WriteTinyScene;
using ::testing::DoubleNear;
using ::testing::Optional;

constexpr uint64_t kMegabyte = 1'000'000;
const CostModel kModel{.bytes_per_second = 100e6, .origin_cost = 4.0};

SourceView Peer(double rtt_ms) { return {.rtt_ms = rtt_ms}; }

TEST(ExpectedSeconds, IsRoundTripPlusBytesAtTheMeasuredRate) {
  // 10 ms + 1 MB at 100 MB/s.
  EXPECT_THAT(ExpectedSeconds(Peer(10), kMegabyte, kModel), DoubleNear(0.020, 1e-12));
  // An unmeasured source is assumed 5 ms away.
  EXPECT_THAT(ExpectedSeconds(Peer(0), kMegabyte, kModel), DoubleNear(0.015, 1e-12));
  EXPECT_THAT(ExpectedSeconds(Peer(10), 0, kModel), DoubleNear(0.010, 1e-12));
}

TEST(ExpectedSeconds, ScalesWithOurStreamsAndTheSourcesLoad) {
  SourceView busy = Peer(10);
  busy.in_flight = 1;
  busy.load = 2;
  EXPECT_THAT(ExpectedSeconds(busy, kMegabyte, kModel), DoubleNear(4 * 0.020, 1e-12));
}

TEST(ExpectedSeconds, AnOriginCostsOriginCostTimesMore) {
  SourceView origin = Peer(10);
  origin.origin = true;
  EXPECT_THAT(ExpectedSeconds(origin, kMegabyte, kModel), DoubleNear(4 * 0.020, 1e-12));
  EXPECT_THAT(ExpectedSeconds(origin, kMegabyte, {.bytes_per_second = 100e6, .origin_cost = 1}),
              DoubleNear(0.020, 1e-12));
}

TEST(ChooseSource, TakesTheLeastExpectedTime) {
  EXPECT_THAT(ChooseSource({Peer(30), Peer(10), Peer(20)}, kMegabyte, kModel), Optional(1u));
  EXPECT_EQ(ChooseSource({}, kMegabyte, kModel), std::nullopt);
}

TEST(ChooseSource, TiesGoToTheFirst) {
  EXPECT_THAT(ChooseSource({Peer(10), Peer(10)}, kMegabyte, kModel), Optional(0u));
}

TEST(ChooseSource, ANearButLoadedSourceLosesToAFartherIdleOne) {
  SourceView near_busy = Peer(1);
  near_busy.load = 3;  // (1 ms + 10 ms) x 4 = 44 ms
  // 30 ms + 10 ms = 40 ms.
  EXPECT_THAT(ChooseSource({near_busy, Peer(30)}, kMegabyte, kModel), Optional(1u));
  near_busy.load = 2;  // 33 ms
  EXPECT_THAT(ChooseSource({near_busy, Peer(30)}, kMegabyte, kModel), Optional(0u));
}

TEST(ChooseSource, TheOriginServesOnlyWhatPeersCannotCheaply) {
  SourceView origin = Peer(1);
  origin.origin = true;  // (1 + 10) x 4 = 44 ms
  EXPECT_THAT(ChooseSource({origin, Peer(30)}, kMegabyte, kModel), Optional(1u));  // 40 ms
  EXPECT_THAT(ChooseSource({origin, Peer(40)}, kMegabyte, kModel), Optional(0u));  // 50 ms
  EXPECT_THAT(ChooseSource({origin}, kMegabyte, kModel), Optional(0u));
}

TEST(ChooseSource, TriedAndRestingSourcesOnlyWhenNothingFreshIsLeft) {
  SourceView tried = Peer(1);
  tried.tried = true;
  SourceView resting = Peer(1);
  resting.cooling_down = true;
  EXPECT_THAT(ChooseSource({tried, resting, Peer(100)}, kMegabyte, kModel), Optional(2u));
  // Nothing fresh: the cheapest of the tried and resting ones.
  resting.rtt_ms = 2;
  EXPECT_THAT(ChooseSource({resting, tried}, kMegabyte, kModel), Optional(1u));
}

TEST(ChooseSource, BannedSourcesComeLastEvenBehindTriedOnes) {
  SourceView banned = Peer(1);
  banned.banned = true;
  SourceView tried = Peer(100);
  tried.tried = true;
  tried.cooling_down = true;
  EXPECT_THAT(ChooseSource({banned, tried}, kMegabyte, kModel), Optional(1u));
  // Better a suspect copy, checked by its hash, than none.
  EXPECT_THAT(ChooseSource({banned}, kMegabyte, kModel), Optional(0u));
  SourceView banned_far = banned;
  banned_far.rtt_ms = 50;
  EXPECT_THAT(ChooseSource({banned_far, banned}, kMegabyte, kModel), Optional(1u));
}

TEST(StreamDeadline, IsFourTimesTheExpectedTimeWithinTheFloorAndCap) {
  const absl::Duration floor = absl::Milliseconds(750);
  const absl::Duration cap = absl::Seconds(15);
  // 4 x (50 ms + 100 MB at 100 MB/s) = 4.2 s.
  EXPECT_EQ(StreamDeadline(50, 100 * kMegabyte, 100e6, floor, cap), absl::Milliseconds(4200));
  // A small image from a near source: the floor.
  EXPECT_EQ(StreamDeadline(1, kMegabyte, 100e6, floor, cap), floor);
  // At a slow measured rate: the cap.
  EXPECT_EQ(StreamDeadline(50, 100 * kMegabyte, 1e6, floor, cap), cap);
  // The round trip counts as at least 5 ms: 4 x (5 ms + 250 ms) = 1020 ms.
  EXPECT_EQ(StreamDeadline(0, 25 * kMegabyte, 100e6, floor, cap), absl::Milliseconds(1020));
}

TEST(GrpcFetcherCreate, RefusesOptionsItCannotRunWith) {
  GrpcFetcherOptions options;
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "no tracker address"));
  options.tracker = "127.0.0.1:1";
  options.max_in_flight = 0;
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "max_in_flight"));
  options.max_in_flight = 1;
  options.max_attempts = 0;
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "max_attempts"));
}

// A tracker in process that knows the scene, and no peer holding anything.
class GrpcFetcherWithoutHolders : public ::testing::Test {
 protected:
  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), 2);
    ASSERT_TRUE(directory_
                    .Publish(manifest_.name, SerializeManifest(manifest_),
                             {manifest_.images[0].id, manifest_.images[1].id})
                    .ok());
    grpc::ServerBuilder builder;
    ConfigureServer(builder, kPeerMaxRequestBytes);
    builder.RegisterService(&tracker_service_);
    int port = 0;
    auto server = StartServer(builder, "127.0.0.1:0", &port);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    options_.tracker = "127.0.0.1:" + std::to_string(port);
    options_.manifest = manifest_;
  }
  void TearDown() override { server_->Shutdown(); }

  TempDir dir_;
  SceneManifest manifest_;
  Directory directory_;
  TrackerService tracker_service_{&directory_};
  std::unique_ptr<grpc::Server> server_;
  GrpcFetcherOptions options_;
};

TEST_F(GrpcFetcherWithoutHolders, GivesUpAfterMaxAttemptsSayingNoOneHoldsIt) {
  options_.max_attempts = 2;
  auto fetcher = GrpcFetcher::Create(options_);
  ASSERT_TRUE(fetcher.ok()) << fetcher.status();
  const auto results = (*fetcher)->FetchAll({1});
  ASSERT_EQ(results.size(), 1u);
  EXPECT_THAT(results[0].status(),
              StatusIs(absl::StatusCode::kUnavailable,
                       "image 2 ('img_1.png'): no intact copy after 2 attempts; last: no live "
                       "holder"));
  const FetcherStats stats = (*fetcher)->stats();
  EXPECT_EQ(stats.images, 1);
  EXPECT_EQ(stats.failed, 1);
  EXPECT_EQ(stats.arrived, 0);
  EXPECT_EQ(stats.requests, 0);  // no stream was opened
  EXPECT_TRUE(stats.sources.empty());
}

}  // namespace
}  // namespace ibr
