// The GrpcFetcher: its cost model, deadlines and failure handling (the pure
// functions of peer/internal/source_choice.h, on times the tests give), its
// options, how it gives up when no one holds an image, and a fetch among
// fake holders. The swarm tests (tests/net/swarm_test.cc) check the
// transfers themselves with real peer processes.
#include "peer/grpc_fetcher.h"

#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/fs.h"
#include "peer/image_store.h"
#include "peer/internal/source_choice.h"
#include "peer/peer_service.h"
#include "peer/tracker_set.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_scene.h"
#include "tracker/memory_directory.h"
#include "tracker/tracker_service.h"

namespace ibr {
namespace {

using ::ibr::internal::ChooseSource;
using ::ibr::internal::ClassOf;
using ::ibr::internal::CostModel;
using ::ibr::internal::ExpectedSeconds;
using ::ibr::internal::FailedRecently;
using ::ibr::internal::NextAttemptAt;
using ::ibr::internal::RecordSourceFailure;
using ::ibr::internal::RecordSourceSuccess;
using ::ibr::internal::Resting;
using ::ibr::internal::RestPolicy;
using ::ibr::internal::SourceClass;
using ::ibr::internal::SourceHealth;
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

TEST(ChooseSource, AConnectedHolderGoesBeforeCheaperOnesStillConnecting) {
  // The fakes of a swarm: never measured, never up.
  SourceView connecting = Peer(0);
  connecting.connected = false;
  SourceView honest = Peer(10);
  honest.load = 3;  // (10 ms + 10 ms) x 4 = 80 ms against 15 ms
  EXPECT_EQ(ClassOf(connecting), SourceClass::kConnecting);
  EXPECT_EQ(ClassOf(honest), SourceClass::kFresh);
  EXPECT_THAT(ChooseSource({connecting, connecting, honest}, kMegabyte, kModel), Optional(2u));
  // Nothing is up yet: the cheapest of those connecting.
  SourceView far = connecting;
  far.rtt_ms = 50;
  EXPECT_THAT(ChooseSource({far, connecting}, kMegabyte, kModel), Optional(1u));
}

TEST(ChooseSource, HoldersThatFailedRecentlyComeAfterFreshOnes) {
  SourceView failed = Peer(1);
  failed.failed_recently = true;  // its rest is over
  SourceView connecting = Peer(100);
  connecting.connected = false;
  EXPECT_EQ(ClassOf(failed), SourceClass::kFailedRecently);
  EXPECT_THAT(ChooseSource({failed, connecting}, kMegabyte, kModel), Optional(1u));
  EXPECT_THAT(ChooseSource({failed, Peer(100)}, kMegabyte, kModel), Optional(1u));
  // Still ahead of the tried and the resting ones.
  SourceView resting = Peer(1);
  resting.cooling_down = true;
  resting.failed_recently = true;
  SourceView failed_far = failed;
  failed_far.rtt_ms = 100;
  EXPECT_THAT(ChooseSource({resting, failed_far}, kMegabyte, kModel), Optional(1u));
}

TEST(ChooseSource, WithinAClassConnectedHoldersGoFirst) {
  SourceView failed_down = Peer(0);
  failed_down.failed_recently = true;
  failed_down.connected = false;
  SourceView failed_up = Peer(50);
  failed_up.failed_recently = true;
  EXPECT_THAT(ChooseSource({failed_down, failed_up}, kMegabyte, kModel), Optional(1u));
}

const RestPolicy kRest{.first = absl::Milliseconds(500), .cap = absl::Seconds(8)};
const absl::Time kT0 = absl::FromUnixSeconds(1'000'000);

TEST(RecordSourceFailure, RestsHalfASecondDoublingUpToTheCap) {
  SourceHealth health;
  EXPECT_FALSE(FailedRecently(health));
  EXPECT_FALSE(Resting(health, kT0));
  std::vector<absl::Duration> rests;
  absl::Time now = kT0;
  for (int i = 0; i < 8; ++i) {
    rests.push_back(RecordSourceFailure(health, now, kRest));
    EXPECT_TRUE(Resting(health, now));
    EXPECT_TRUE(Resting(health, now + rests.back() - absl::Milliseconds(1)));
    EXPECT_FALSE(Resting(health, now + rests.back()));
    now += rests.back();
  }
  EXPECT_THAT(rests, ::testing::ElementsAre(absl::Milliseconds(500), absl::Seconds(1),
                                            absl::Seconds(2), absl::Seconds(4), absl::Seconds(8),
                                            absl::Seconds(8), absl::Seconds(8), absl::Seconds(8)));
  EXPECT_TRUE(FailedRecently(health));  // its rest over, it still ranks behind the others
  EXPECT_EQ(health.failures_in_row, 8);
}

TEST(RecordSourceFailure, ALongRunOfFailuresStaysAtTheCap) {
  SourceHealth health{.failures_in_row = 1'000'000, .rest_until = absl::InfinitePast()};
  EXPECT_EQ(RecordSourceFailure(health, kT0, kRest), absl::Seconds(8));
  EXPECT_EQ(health.rest_until, kT0 + absl::Seconds(8));
}

TEST(RecordSourceSuccess, EndsTheRestAndStartsTheCountAgain) {
  SourceHealth health;
  RecordSourceFailure(health, kT0, kRest);
  RecordSourceFailure(health, kT0, kRest);
  RecordSourceSuccess(health);
  EXPECT_FALSE(FailedRecently(health));
  EXPECT_FALSE(Resting(health, kT0));
  EXPECT_EQ(RecordSourceFailure(health, kT0, kRest), absl::Milliseconds(500));
}

TEST(NextAttemptAt, AllowsPerSecondAttemptsInAnySecond) {
  std::vector<absl::Time> starts;
  EXPECT_EQ(NextAttemptAt(starts, 4, kT0), kT0);
  for (int i = 0; i < 4; ++i) starts.push_back(kT0 + absl::Milliseconds(10 * i));
  // The fifth waits for a second after the first.
  EXPECT_EQ(NextAttemptAt(starts, 4, kT0 + absl::Milliseconds(40)), kT0 + absl::Seconds(1));
  // Later than that: at once.
  EXPECT_EQ(NextAttemptAt(starts, 4, kT0 + absl::Seconds(2)), kT0 + absl::Seconds(2));
  // The sixth waits for a second after the second.
  starts.push_back(kT0 + absl::Seconds(1));
  EXPECT_EQ(NextAttemptAt(starts, 4, kT0 + absl::Seconds(1)), kT0 + absl::Milliseconds(1010));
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
  options.max_attempts = 1;
  options.max_attempts_per_second = 0;
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "max_attempts_per_second"));
  options.max_attempts_per_second = 1;
  options.failure_cooldown_cap = absl::Milliseconds(100);
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "failure_cooldown_cap"));
  options.failure_cooldown_cap = absl::Seconds(8);
  options.connect_timeout = absl::ZeroDuration();
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "connect_timeout"));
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
    StartTracker();
  }
  void StartTracker() {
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
  MemoryDirectory directory_;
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

// A loopback port that accepts TCP connections (the kernel completes the
// handshake into the backlog) and never answers a byte.
class BlackHole {
 public:
  BlackHole() : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    CHECK_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
    CHECK_EQ(listen(fd_, 128), 0);
    socklen_t length = sizeof(address);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
  }
  ~BlackHole() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_;
  int port_ = 0;
};

// A loopback port nothing listens on (bound, so that no one else takes it
// during the test, but not listening: connects are refused).
class ClosedPort {
 public:
  ClosedPort() : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    CHECK_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)), 0);
    socklen_t length = sizeof(address);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
  }
  ~ClosedPort() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_;
  int port_ = 0;
};

// The tracker of GrpcFetcherWithoutHolders, one honest peer holding the whole
// scene, and fake holders announced for every image: black holes and closed
// ports, more of them than the fetcher's attempts per image, so that a fetch
// that tried holders blindly would give up on some images.
class GrpcFetcherAmongFakeHolders : public GrpcFetcherWithoutHolders {
 protected:
  static constexpr int kImages = 8;
  static constexpr int kBlackHoles = 6;
  static constexpr int kClosedPorts = 4;

  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), kImages);
    std::vector<ImageId> ids;
    for (const ReferenceImage& image : manifest_.images) ids.push_back(image.id);
    auto published = directory_.Publish(manifest_.name, SerializeManifest(manifest_), ids);
    ASSERT_TRUE(published.ok()) << published.status();
    scene_id_ = *published;
    StartTracker();

    auto store = ImageStore::Open(dir_.path(), /*require_all=*/true);
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
    PeerServiceOptions peer_options;
    peer_options.peer_id = "honest";
    peer_service_ = std::make_unique<PeerService>(store_.get(), std::move(peer_options));
    grpc::ServerBuilder builder;
    ConfigureServer(builder, kPeerMaxRequestBytes);
    builder.RegisterService(peer_service_.get());
    int port = 0;
    auto server = StartServer(builder, "127.0.0.1:0", &port);
    ASSERT_TRUE(server.ok()) << server.status();
    peer_server_ = *std::move(server);
    honest_address_ = "127.0.0.1:" + std::to_string(port);
    Announce("honest", honest_address_, ids);
    for (int i = 0; i < kBlackHoles; ++i) {
      black_holes_.push_back(std::make_unique<BlackHole>());
      Announce("hole-" + std::to_string(i),
               "127.0.0.1:" + std::to_string(black_holes_.back()->port()), ids);
    }
    for (int i = 0; i < kClosedPorts; ++i) {
      closed_ports_.push_back(std::make_unique<ClosedPort>());
      Announce("closed-" + std::to_string(i),
               "127.0.0.1:" + std::to_string(closed_ports_.back()->port()), ids);
    }
  }
  void TearDown() override {
    peer_server_->Shutdown();
    GrpcFetcherWithoutHolders::TearDown();
  }
  void Announce(const std::string& peer_id, const std::string& address,
                const std::vector<ImageId>& ids) {
    const absl::Status status = directory_.Announce({.scene_id = scene_id_,
                                                     .peer_id = peer_id,
                                                     .address = address,
                                                     .role = PeerRole::kPeer,
                                                     .held = ids,
                                                     .load = 0});
    ASSERT_TRUE(status.ok()) << status;
  }

  std::string scene_id_;
  std::unique_ptr<ImageStore> store_;
  std::unique_ptr<PeerService> peer_service_;
  std::unique_ptr<grpc::Server> peer_server_;
  std::string honest_address_;
  std::vector<std::unique_ptr<BlackHole>> black_holes_;
  std::vector<std::unique_ptr<ClosedPort>> closed_ports_;
};

TEST_F(GrpcFetcherAmongFakeHolders, DeliversEveryImageVerifiedFromTheHonestHolder) {
  // Far beyond what the honest holder needs to connect on a loaded machine:
  // no fake is ever given up on while it could still pass for a slow one,
  // and the honest holder is never taken for a fake.
  options_.connect_timeout = absl::Seconds(5);
  auto fetcher = GrpcFetcher::Create(options_);
  ASSERT_TRUE(fetcher.ok()) << fetcher.status();
  std::vector<int> all;
  for (int i = 0; i < kImages; ++i) all.push_back(i);
  // Bounded: a fetcher that waited on the fakes' connects without end fails
  // the test rather than hanging it. The bound is no timing claim (that is
  // `ibr bench transport`'s): it is far beyond any rest or connect deadline.
  auto fetching = std::async(std::launch::async, [&] { return (*fetcher)->FetchAll(all); });
  ASSERT_EQ(fetching.wait_for(std::chrono::seconds(60)), std::future_status::ready);
  const auto results = fetching.get();
  ASSERT_EQ(results.size(), all.size());
  for (int i = 0; i < kImages; ++i) {
    ASSERT_TRUE(results[i].ok()) << results[i].status();
    auto file = ReadFile(dir_.path() / kImagesDirName / manifest_.images[i].name);
    ASSERT_TRUE(file.ok()) << file.status();
    EXPECT_EQ(*results[i]->image, *file) << manifest_.images[i].name;
  }
  const FetcherStats stats = (*fetcher)->stats();
  EXPECT_EQ(stats.arrived, kImages);
  EXPECT_EQ(stats.failed, 0);
  // Every byte came from the honest holder; no stream waited on a fake.
  for (const SourceStats& source : stats.sources) {
    if (source.address == honest_address_) {
      EXPECT_EQ(source.streams, kImages);
      EXPECT_EQ(source.failures, 0);
    } else {
      EXPECT_EQ(source.bytes, 0u) << source.address;
      EXPECT_EQ(source.streams, 0) << source.address;
    }
  }
  EXPECT_EQ(stats.requests, kImages);
}

// ---- Several trackers (TrackerSet) ----------------------------------------

TEST(TrackerSet, RefusesABadListNamingTheEntry) {
  EXPECT_THAT(TrackerSet::Create("").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "tracker list"));
  EXPECT_THAT(TrackerSet::Create("127.0.0.1:7700,").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "tracker list '127.0.0.1:7700,'"));
  EXPECT_THAT(TrackerSet::Create("127.0.0.1:7700,tracker").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "tracker"));
  EXPECT_THAT(TrackerSet::Create("a:1, a:1").status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "names a:1 twice"));
  auto set = TrackerSet::Create("a:1, b:2");
  ASSERT_TRUE(set.ok()) << set.status();
  EXPECT_EQ((*set)->size(), 2u);
  EXPECT_EQ((*set)->current(), "a:1");
}

// Two trackers in process, each with its own directory that knows the scene
// (as two trackers on one Redis would).
class TrackerSetTest : public ::testing::Test {
 protected:
  struct Server {
    MemoryDirectory directory;
    TrackerService service{&directory};
    std::unique_ptr<grpc::Server> server;
    std::string address;
  };
  void SetUp() override {
    manifest_ = WriteTinyScene(dir_.path(), 2);
    for (Server& s : servers_) {
      auto id = s.directory.Publish(manifest_.name, SerializeManifest(manifest_),
                                    {manifest_.images[0].id, manifest_.images[1].id});
      ASSERT_TRUE(id.ok()) << id.status();
      scene_id_ = *id;
      grpc::ServerBuilder builder;
      ConfigureServer(builder, kPeerMaxRequestBytes);
      builder.RegisterService(&s.service);
      int port = 0;
      auto server = StartServer(builder, "127.0.0.1:0", &port);
      ASSERT_TRUE(server.ok()) << server.status();
      s.server = *std::move(server);
      s.address = "127.0.0.1:" + std::to_string(port);
    }
  }
  void TearDown() override {
    for (Server& s : servers_) {
      if (s.server != nullptr) s.server->Shutdown();
    }
  }
  // GetScene of `scene_id` through `set`; the address that answered.
  static grpc::Status GetScene(TrackerSet& set, const std::string& scene_id,
                               std::string* answered) {
    v1::GetSceneRequest request;
    request.set_scene_id(scene_id);
    v1::GetSceneResponse response;
    return set.Call(&v1::Tracker::Stub::GetScene, absl::Milliseconds(500), request, &response,
                    answered);
  }

  TempDir dir_;
  SceneManifest manifest_;
  std::string scene_id_;
  Server servers_[2];
};

TEST_F(TrackerSetTest, StaysWithTheFirstUntilItStopsAnsweringThenUsesTheNext) {
  auto set = TrackerSet::Create(servers_[0].address + "," + servers_[1].address);
  ASSERT_TRUE(set.ok()) << set.status();
  ASSERT_TRUE((*set)->WaitForAny(absl::Seconds(5)));
  std::string answered;
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(GetScene(**set, scene_id_, &answered).ok());
    EXPECT_EQ(answered, servers_[0].address);
  }
  servers_[0].server->Shutdown();
  servers_[0].server.reset();
  EXPECT_TRUE(GetScene(**set, scene_id_, &answered).ok());
  EXPECT_EQ(answered, servers_[1].address);
  EXPECT_EQ((*set)->current(), servers_[1].address);  // and stays there
  servers_[1].server->Shutdown();
  servers_[1].server.reset();
  EXPECT_EQ(GetScene(**set, scene_id_, &answered).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(TrackerSetTest, AnAnswerIsNotFailedOverOnlyASilence) {
  auto set = TrackerSet::Create(servers_[0].address + "," + servers_[1].address);
  ASSERT_TRUE(set.ok()) << set.status();
  std::string answered;
  EXPECT_EQ(GetScene(**set, std::string(64, 'a'), &answered).error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(answered, servers_[0].address);
}

TEST_F(TrackerSetTest, AHungTrackerCostsOneDeadlineThenTheNextAnswers) {
  BlackHole hung;
  auto set =
      TrackerSet::Create("127.0.0.1:" + std::to_string(hung.port()) + "," + servers_[1].address);
  ASSERT_TRUE(set.ok()) << set.status();
  std::string answered;
  EXPECT_TRUE(GetScene(**set, scene_id_, &answered).ok());
  EXPECT_EQ(answered, servers_[1].address);
}

TEST_F(TrackerSetTest, TheFetcherTakesAListAndRefusesABadOne) {
  GrpcFetcherOptions options;
  options.manifest = manifest_;
  options.tracker = servers_[0].address + ",,";
  EXPECT_THAT(GrpcFetcher::Create(options).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "tracker list"));
}

}  // namespace
}  // namespace ibr
