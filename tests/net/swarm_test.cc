// The P2P service end to end: a tracker, an origin and peers as real `ibr`
// processes on loopback, and the fetcher in this process, with faults; over
// mutual TLS, each process with its identity of one swarm CA; this process is
// the peer "tester".
#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "buffer/buffer_service.h"
#include "common/fs.h"
#include "common/process.h"
#include "common/sha256.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/grpc_fetcher.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "scene/ranking.h"
#include "scene/scene.h"
#include "tests/support/directory_stores.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::TempDir;

using Fetched = FetchedImage;

// One scene for the whole suite: the corridor at 320x240 (16 references of
// 60-100 KB) with its depth maps, sharded over 3 peers with every image on 2
// of them.
class SwarmTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const std::string ibr = IbrBinary();
    ASSERT_EQ(RunCommand(absl::StrCat(ibr,
                                      " scene synth --preset corridor --width 320 "
                                      "--height 240 --supersample 1 --out ",
                                      (dir_->path() / "scene").string()))
                  .exit_code,
              0);
    ASSERT_EQ(
        RunCommand(absl::StrCat(ibr, " scene depth ", (dir_->path() / "scene").string())).exit_code,
        0);
    ASSERT_EQ(RunCommand(absl::StrCat(ibr, " scene shard ", (dir_->path() / "scene").string(),
                                      " --peers 3 --replication 2 --out ",
                                      (dir_->path() / "shards").string()))
                  .exit_code,
              0);
    auto scene = LoadScene(dir_->path() / "scene");
    ASSERT_TRUE(scene.ok()) << scene.status();
    manifest_ = new SceneManifest(scene->manifest);
    const fs::path ca = dir_->path() / "ca";
    ASSERT_EQ(RunCommand(absl::StrCat(ibr, " swarm init --out ", ca.string())).exit_code, 0);
    for (const std::string name : {"tracker", "origin", "peer-0", "peer-1", "peer-2", "liar",
                                   "staller", "victim", "slow", "tester", "viewer"}) {
      const std::string role = name == "tracker"                    ? "tracker"
                               : name == "origin" || name == "slow" ? "origin"
                               : name == "viewer"                   ? "viewer"
                                                                    : "peer";
      ASSERT_EQ(RunCommand(absl::StrCat(ibr, " swarm issue --ca ", ca.string(), " --role ", role,
                                        " --name ", name, " --localhost --out ", Id(name).string()))
                    .exit_code,
                0)
          << name;
    }
    ASSERT_TRUE(UseTls(Id("tester"), false).ok());
  }
  static void TearDownTestSuite() {
    delete manifest_;
    delete dir_;
  }

  static fs::path Scene() { return dir_->path() / "scene"; }
  // The identity directory of `name` (--tls).
  static fs::path Id(const std::string& name) { return dir_->path() / "ids" / name; }
  static std::string Tls(const std::string& name) {
    return absl::StrCat(" --tls ", Id(name).string());
  }
  static fs::path Shard(int k) { return dir_->path() / "shards" / absl::StrCat("shard-", k); }
  static const SceneManifest& manifest() { return *manifest_; }

  fs::path Work(const std::string& name) const { return work_.path() / name; }

  // `extra`: more `ibr tracker` flags (--store).
  void StartTracker(int port = 0, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {IbrBinary(),
                                     "--tls",
                                     Id("tracker").string(),
                                     "tracker",
                                     "--listen",
                                     absl::StrCat("127.0.0.1:", port),
                                     "--announce-interval-ms",
                                     "200",
                                     "--lease-ttl-ms",
                                     "1500"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto server = StartServerProcess(argv, work_.path(), absl::StrCat("tracker-", ++trackers_), 10);
    ASSERT_TRUE(server.ok()) << server.status();
    tracker_ = std::move(server->process);
    tracker_port_ = server->port;
  }
  // What peers and fetchers are given: the last tracker, or tracker_list_.
  std::string tracker() const {
    return tracker_list_.empty() ? absl::StrCat("127.0.0.1:", tracker_port_) : tracker_list_;
  }

  // `verbose`: `ibr -v peer`, which logs every request.
  ChildProcess& StartPeer(const std::string& id, const fs::path& scene,
                          std::vector<std::string> extra = {}, bool verbose = false) {
    std::vector<std::string> argv = {IbrBinary(), "--tls",   Id(id).string(), "peer",
                                     "--tracker", tracker(), "--scene",       scene.string(),
                                     "--peer-id", id};
    if (verbose) argv.insert(argv.begin() + 1, "-v");  // before --tls DIR
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto server = StartServerProcess(argv, work_.path(), id, 15);
    CHECK(server.ok()) << server.status();  // a test cannot go on without its peer
    peers_.push_back(std::move(server->process));
    return *peers_.back();
  }
  ChildProcess& StartOrigin(std::vector<std::string> extra = {}) {
    extra.push_back("--origin");
    return StartPeer("origin", Scene(), extra);
  }
  void StartShardPeers(std::vector<std::string> extra = {}) {
    for (int k = 0; k < 3; ++k) StartPeer(absl::StrCat("peer-", k), Shard(k), extra);
  }

  std::unique_ptr<GrpcFetcher> MakeFetcher(int in_flight = 4) {
    GrpcFetcherOptions options;
    options.tracker = tracker();
    options.manifest = manifest();
    options.max_in_flight = in_flight;
    auto fetcher = GrpcFetcher::Create(options);
    EXPECT_TRUE(fetcher.ok()) << fetcher.status();
    return *std::move(fetcher);
  }

  static std::vector<int> AllImages() {
    std::vector<int> all;
    for (size_t i = 0; i < manifest().images.size(); ++i) all.push_back(static_cast<int>(i));
    return all;
  }
  static uint64_t SceneBytes() {
    uint64_t total = 0;
    for (const ReferenceImage& image : manifest().images) {
      total += image.byte_size + (image.depth ? image.depth->byte_size : 0);
    }
    return total;
  }

  // Every image arrived with its depth map, and their bytes hash to the
  // manifest's SHA-256.
  static void ExpectAllIntact(const std::vector<absl::StatusOr<Fetched>>& results,
                              const std::vector<int>& images) {
    ASSERT_EQ(results.size(), images.size());
    for (size_t i = 0; i < images.size(); ++i) {
      const ReferenceImage& image = manifest().images[images[i]];
      ASSERT_TRUE(results[i].ok()) << results[i].status();
      EXPECT_EQ(Sha256Hex(*results[i]->image), image.sha256) << image.name;
      ASSERT_TRUE(image.depth.has_value()) << image.name;
      ASSERT_NE(results[i]->depth, nullptr) << image.name;
      EXPECT_EQ(Sha256Hex(*results[i]->depth), image.depth->sha256) << image.name;
    }
  }

  static const SourceStats* FindSource(const FetcherStats& stats, const std::string& peer_id) {
    for (const SourceStats& s : stats.sources) {
      if (s.peer_id == peer_id) return &s;
    }
    return nullptr;
  }

  // The run's report: requests, retries and bytes per source.
  static void Report(const std::string& what, const FetcherStats& stats) {
    std::string line = absl::StrCat(what, ": ", stats.requests, " requests, ", stats.retries,
                                    " retries, ", stats.bytes, " bytes;");
    for (const SourceStats& s : stats.sources) {
      absl::StrAppend(&line, " ", s.peer_id, "=", s.bytes, s.banned ? "(banned)" : "");
    }
    std::cout << line << std::endl;
  }

  TempDir work_;
  std::unique_ptr<ChildProcess> tracker_;
  std::vector<std::unique_ptr<ChildProcess>> peers_;
  int tracker_port_ = 0;
  int trackers_ = 0;
  std::string tracker_list_;  // "A,B" when a test runs several trackers

  static TempDir* dir_;
  static SceneManifest* manifest_;
};

TempDir* SwarmTest::dir_ = nullptr;
SceneManifest* SwarmTest::manifest_ = nullptr;

// A sink that records arrivals, for the buffer-service walk.
TEST_F(SwarmTest, WalkGetsTheIdealSetAtEveryStepWithIntactBytesMostlyFromPeers) {
  StartTracker();
  StartOrigin();
  StartShardPeers();
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();

  BufferServiceOptions options;
  options.buffer.texture_slots = 2;
  options.buffer.communication_slots = 4;
  for (const ReferenceImage& image : manifest().images) {
    options.references.push_back(ReferencePoseOf(image.cam_from_world));
  }
  auto service = BufferService::Create(options, fetcher.get());
  ASSERT_TRUE(service.ok()) << service.status();

  // The walk of the thesis: along the line of reference cameras, end to end.
  const std::vector<ReferencePose>& refs = options.references;
  int steps = 0;
  for (size_t i = 0; i + 1 < refs.size(); ++i) {
    for (double t : {0.0, 0.5}) {
      Viewpoint view;
      view.position = (1 - t) * refs[i].centre + t * refs[i + 1].centre;
      view.forward = refs[i].forward;
      (*service)->SetViewpoint(view);
      std::shared_ptr<const TextureSet> texture;
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      do {
        (*service)->WaitIdle();
        texture = (*service)->Texture();
        if (texture->ideal) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      } while (std::chrono::steady_clock::now() < deadline);
      ASSERT_TRUE(texture->ideal) << "step " << steps;
      for (size_t k = 0; k < texture->images.size(); ++k) {
        const auto* fetched = static_cast<const FetchedImage*>(texture->payloads[k].get());
        ASSERT_NE(fetched, nullptr);
        EXPECT_EQ(Sha256Hex(*fetched->image), manifest().images[texture->images[k].value()].sha256);
      }
      (*service)->Rendered();
      ++steps;
    }
  }
  const FetcherStats stats = fetcher->stats();
  Report("walk", stats);
  EXPECT_EQ(stats.failed, 0);
  EXPECT_GE(stats.arrived, static_cast<int>(refs.size()) - 1);
  const SourceStats* origin = FindSource(stats, "origin");
  const uint64_t origin_bytes = origin == nullptr ? 0 : origin->bytes;
  EXPECT_LT(origin_bytes, stats.bytes / 4) << "the origin is the source of last resort";
}

TEST_F(SwarmTest, ThirtyPercentDroppedStreamsResumeWithFewExtraBytes) {
  StartTracker();
  StartOrigin({"--fault-drop", "0.3", "--fault-seed", "7"});
  StartShardPeers({"--fault-drop", "0.3", "--fault-seed", "11"});
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  const std::vector<int> all = AllImages();
  ExpectAllIntact(fetcher->FetchAll(all), all);
  const FetcherStats stats = fetcher->stats();
  Report("30% drops", stats);
  EXPECT_GT(stats.retries, 0) << "no stream was dropped: the fault flag did nothing";
  EXPECT_LE(stats.bytes, SceneBytes() * 1.10);
}

TEST_F(SwarmTest, CorruptingPeerIsBannedAndEveryImageArrivesIntact) {
  StartTracker();
  StartOrigin();
  // Holds everything and is cheaper than the origin, so it is tried first.
  StartPeer("liar", Scene(), {"--fault-corrupt", "1"});
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  const std::vector<int> all = AllImages();
  ExpectAllIntact(fetcher->FetchAll(all), all);
  const FetcherStats stats = fetcher->stats();
  Report("corrupting peer", stats);
  const SourceStats* liar = FindSource(stats, "liar");
  ASSERT_NE(liar, nullptr);
  EXPECT_TRUE(liar->banned);
  EXPECT_GE(liar->corrupt, 1);
  // Banned after its first bad image: at most the streams in flight then.
  EXPECT_LE(liar->streams, 4);
}

TEST_F(SwarmTest, StallingPeerTimesOutAndImagesComeFromElsewhere) {
  StartTracker();
  StartOrigin();
  StartPeer("staller", Scene(), {"--fault-stall", "1"});
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  const std::vector<int> all = AllImages();
  ExpectAllIntact(fetcher->FetchAll(all), all);
  const FetcherStats stats = fetcher->stats();
  Report("stalling peer", stats);
  const SourceStats* staller = FindSource(stats, "staller");
  ASSERT_NE(staller, nullptr);
  EXPECT_GE(staller->failures, 1);
}

TEST_F(SwarmTest, KilledPeersImagesAreFetchedElsewhere) {
  StartTracker();
  StartOrigin();
  // The victim is slow to start each stream, so streams are open when it dies.
  ChildProcess& victim = StartPeer("victim", Scene(), {"--fault-latency-ms", "300"});
  StartPeer("peer-1", Shard(1), {"--fault-latency-ms", "300"});
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  const std::vector<int> all = AllImages();
  std::vector<absl::StatusOr<Fetched>> results;
  std::thread fetching([&] { results = fetcher->FetchAll(all); });
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  victim.Signal(SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  fetching.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  ExpectAllIntact(results, all);
  const FetcherStats stats = fetcher->stats();
  Report(absl::StrCat("killed peer (all in ", seconds, " s after the kill)"), stats);
  EXPECT_GE(FindSource(stats, "victim")->failures, 1) << "no stream was open at the kill";
}

TEST_F(SwarmTest, PeersRepublishAndReannounceToARestartedTracker) {
  StartTracker();
  StartOrigin();
  StartShardPeers();
  const int port = tracker_port_;
  tracker_->Signal(SIGKILL);
  tracker_->Wait(5);
  StartTracker(port);  // empty: no scene, no lease
  // Within a few announce intervals (200 ms) the scene and the holders are back.
  auto stub = v1::Tracker::NewStub(MakeChannel(tracker()));
  int live_peers = 0;
  for (int i = 0; i < 100 && live_peers < 4; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    grpc::ClientContext context;
    v1::ListScenesResponse response;
    ASSERT_TRUE(stub->ListScenes(&context, v1::ListScenesRequest(), &response).ok());
    live_peers = response.scenes_size() == 1 ? response.scenes(0).live_peers() : 0;
  }
  EXPECT_EQ(live_peers, 4);
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  const std::vector<int> all = AllImages();
  ExpectAllIntact(fetcher->FetchAll(all), all);
}

// Two trackers on one Redis, and every server and client given both: the
// first is killed; the leases are renewed at the second, so after twice their
// TTL the whole scene still arrives, from the shard peers, and the CLI's
// calls fail over too.
TEST_F(SwarmTest, TwoTrackersOnOneRedisRideOutTheLossOfEither) {
  if (::ibr::testing::RedisServer::Binary().empty()) {
    GTEST_SKIP() << "redis-server is not installed (tools/install-deps.sh installs it)";
  }
  ::ibr::testing::RedisServer redis;
  StartTracker(0, {"--store", redis.store()});
  std::unique_ptr<ChildProcess> first = std::move(tracker_);
  const std::string first_address = absl::StrCat("127.0.0.1:", tracker_port_);
  StartTracker(0, {"--store", redis.store()});
  std::unique_ptr<ChildProcess> second = std::move(tracker_);
  const std::string second_address = absl::StrCat("127.0.0.1:", tracker_port_);
  tracker_list_ = absl::StrCat(first_address, ",", second_address);
  StartOrigin();
  StartShardPeers();
  const std::vector<int> all = AllImages();
  ExpectAllIntact(MakeFetcher()->FetchAll(all), all);

  first->Signal(SIGKILL);
  first->Wait(5);
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // 2 lease TTLs
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  ExpectAllIntact(fetcher->FetchAll(all), all);
  const FetcherStats stats = fetcher->stats();
  Report("first tracker killed", stats);
  uint64_t from_peers = 0;
  for (const SourceStats& source : stats.sources) {
    if (!source.origin) from_peers += source.bytes;
  }
  EXPECT_GT(from_peers, 0u) << "the shard peers' leases lapsed: they did not fail over";
  const ::ibr::testing::CommandResult scenes = RunCommand(
      absl::StrCat(IbrBinary(), Tls("viewer"), " scenes --tracker ", tracker_list_, " 2>&1"));
  EXPECT_EQ(scenes.exit_code, 0) << scenes.output;
  EXPECT_THAT(scenes.output, ::testing::HasSubstr(manifest().name));

  // The first back (on its port), the second killed: back to the first.
  StartTracker(std::stoi(first_address.substr(first_address.rfind(':') + 1)),
               {"--store", redis.store()});
  second->Signal(SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  ExpectAllIntact(MakeFetcher()->FetchAll(all), all);
}

TEST_F(SwarmTest, PeerStartedBeforeItsOriginWaitsForItThenServes) {
  StartTracker();
  // Under TLS only the origin may publish: alone, a peer gives up after
  // --tracker-wait-s and says why.
  ChildProcess lonely(
      {IbrBinary(), "--tls", Id("peer-1").string(), "peer", "--tracker", tracker(), "--scene",
       Shard(1).string(), "--peer-id", "peer-1", "--tracker-wait-s", "1"},
      Work("lonely.log"));
  EXPECT_NE(lonely.Wait(15), 0) << lonely.log();
  EXPECT_THAT(lonely.log(), ::testing::HasSubstr("only its origin may publish it"));

  // Started first, it waits; the origin comes up; it announces and serves.
  const fs::path port_file = Work("early.port");
  ChildProcess early(
      {IbrBinary(), "--tls", Id("peer-0").string(), "peer", "--tracker", tracker(), "--scene",
       Shard(0).string(), "--peer-id", "peer-0", "--port-file", port_file.string()},
      Work("early.log"));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_TRUE(early.running()) << early.log();
  EXPECT_FALSE(fs::exists(port_file)) << "announced before the scene was published";
  StartOrigin();
  EXPECT_NE(WaitForFile(port_file, 15), "") << early.log();
  EXPECT_THAT(early.log(), ::testing::HasSubstr("waiting up to 10s for it"));
  auto stub = v1::Tracker::NewStub(MakeChannel(tracker()));
  grpc::ClientContext context;
  v1::ListScenesResponse response;
  ASSERT_TRUE(stub->ListScenes(&context, v1::ListScenesRequest(), &response).ok());
  ASSERT_EQ(response.scenes_size(), 1);
  EXPECT_EQ(response.scenes(0).live_peers(), 2u);
}

// A peer whose identity is over its announce rate when it starts (another
// process of the same identity announced a burst) waits for the rate, then
// announces and serves.
TEST_F(SwarmTest, PeerStartedOverItsAnnounceRateWaitsForIt) {
  StartTracker(0, {"--announces-per-second", "1"});
  StartOrigin();
  absl::StatusOr<TlsFiles> peer_0 = LoadTlsFiles(Id("peer-0"));
  ASSERT_TRUE(peer_0.ok()) << peer_0.status();
  auto stub = v1::Tracker::NewStub(MakeChannel(tracker(), ChannelCredentialsFor(&*peer_0)));
  v1::AnnounceRequest burst;
  burst.set_scene_id(SceneIdOf(manifest()));
  burst.set_peer_id("peer-0");
  burst.set_address("127.0.0.1:1");
  grpc::Status status;
  for (int k = 0; k < 10 && status.error_code() != grpc::RESOURCE_EXHAUSTED; ++k) {
    grpc::ClientContext context;
    v1::AnnounceResponse response;
    status = stub->Announce(&context, burst, &response);
  }
  ASSERT_EQ(status.error_code(), grpc::RESOURCE_EXHAUSTED) << status.error_message();
  ChildProcess& peer = StartPeer("peer-0", Shard(0));
  EXPECT_THAT(peer.log(), ::testing::HasSubstr("announces a second; waiting up to"));
  EXPECT_TRUE(peer.running()) << peer.log();
}

TEST_F(SwarmTest, PeerLeavesOnSigtermAndExitsCleanly) {
  StartTracker();
  ChildProcess& origin = StartOrigin();
  origin.Signal(SIGTERM);
  EXPECT_EQ(origin.Wait(10), 0) << origin.log();
  EXPECT_THAT(origin.log(), ::testing::HasSubstr("SIGTERM, leaving"));
  auto stub = v1::Tracker::NewStub(MakeChannel(tracker()));
  grpc::ClientContext context;
  v1::ListScenesResponse response;
  ASSERT_TRUE(stub->ListScenes(&context, v1::ListScenesRequest(), &response).ok());
  ASSERT_EQ(response.scenes_size(), 1);
  EXPECT_EQ(response.scenes(0).live_peers(), 0u) << "the lease outlived the peer";
  tracker_->Signal(SIGTERM);
  EXPECT_EQ(tracker_->Wait(10), 0);
}

TEST_F(SwarmTest, VerbosePeerLogsEachFetchAndItsOutcome) {
  StartTracker();
  ChildProcess& origin = StartPeer("origin", Scene(), {"--origin"}, /*verbose=*/true);
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  ExpectAllIntact(fetcher->FetchAll({0}), {0});
  origin.Signal(SIGTERM);
  ASSERT_EQ(origin.Wait(10), 0) << origin.log();
  const ReferenceImage& image = manifest().images[0];
  EXPECT_THAT(origin.log(),
              ::testing::HasSubstr(absl::StrCat("Fetch of image ", image.id.value(), " by ")));
  EXPECT_THAT(origin.log(),
              ::testing::HasSubstr(absl::StrCat("from byte 0: sent ", image.byte_size, " of ",
                                                image.byte_size, " bytes, OK")));
}

TEST_F(SwarmTest, ReplicateFetchesWhatAPeerLacksAndTheTrackerThenListsIt) {
  StartTracker();
  StartOrigin();
  StartPeer("peer-0", Shard(0));
  auto shard = LoadScene(Shard(0), {.require_all_images = false, .verify_images = false});
  ASSERT_TRUE(shard.ok());
  const auto& present = shard->present;
  ImageId missing;
  for (const ReferenceImage& image : manifest().images) {
    if (std::find(present.begin(), present.end(), image.id) == present.end()) missing = image.id;
  }
  auto peer = v1::Peer::NewStub(
      MakeChannel(absl::StrCat("127.0.0.1:", std::stoi(WaitForFile(Work("peer-0.port"), 1)))));
  v1::ReplicateRequest request;
  request.set_scene_id(SceneIdOf(manifest()));
  request.add_image_ids(missing.value());
  request.add_image_ids(present[0].value());
  v1::ReplicateResponse response;
  grpc::ClientContext context;
  ASSERT_TRUE(peer->Replicate(&context, request, &response).ok());
  EXPECT_EQ(response.fetched(), 1u);
  EXPECT_EQ(response.already_held(), 1u);
  // The peer announces at once; the tracker then lists it as a holder.
  auto tracker_stub = v1::Tracker::NewStub(MakeChannel(tracker()));
  bool listed = false;
  for (int i = 0; i < 50 && !listed; ++i) {
    v1::LocateRequest locate;
    locate.set_scene_id(SceneIdOf(manifest()));
    locate.add_image_ids(missing.value());
    v1::LocateResponse located;
    grpc::ClientContext c;
    ASSERT_TRUE(tracker_stub->Locate(&c, locate, &located).ok());
    for (const v1::Holder& holder : located.locations(0).holders()) {
      listed |= holder.peer_id() == "peer-0";
    }
    if (!listed) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(listed);
  // It fetched the image's depth map with it.
  v1::HoldingsRequest holdings;
  holdings.set_scene_id(SceneIdOf(manifest()));
  v1::HoldingsResponse held;
  grpc::ClientContext c;
  ASSERT_TRUE(peer->Holdings(&c, holdings, &held).ok());
  EXPECT_THAT(held.depth_image_ids(), ::testing::Contains(missing.value()));
}

TEST_F(SwarmTest, MissingOrCorruptDepthMapsLeaveTheirImagesUsable) {
  // The origin's copy of the scene lacks one depth map and has another
  // corrupted: it serves those images without them, with a warning.
  const fs::path copy = Work("scene");
  fs::copy(Scene(), copy, fs::copy_options::recursive);
  const ReferenceImage& lacking = manifest().images[0];
  const ReferenceImage& corrupt = manifest().images[1];
  fs::remove(copy / "depth" / DepthMapName(lacking.id));
  ASSERT_TRUE(WriteFileAtomic(copy / "depth" / DepthMapName(corrupt.id), "not a png").ok());
  StartTracker();
  ChildProcess& origin = StartPeer("origin", copy, {"--origin"});
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  const std::vector<int> all = AllImages();
  const auto results = fetcher->FetchAll(all);
  for (size_t i = 0; i < all.size(); ++i) {
    const ReferenceImage& image = manifest().images[all[i]];
    ASSERT_TRUE(results[i].ok()) << results[i].status();
    EXPECT_EQ(Sha256Hex(*results[i]->image), image.sha256) << image.name;
    const bool served = image.id != lacking.id && image.id != corrupt.id;
    EXPECT_EQ(results[i]->depth != nullptr, served) << image.name;
  }
  const FetcherStats stats = fetcher->stats();
  EXPECT_EQ(stats.arrived, static_cast<int>(all.size()));
  EXPECT_EQ(stats.depth_arrived, static_cast<int>(all.size()) - 2);
  EXPECT_EQ(stats.depth_missed, 2);
  origin.Signal(SIGTERM);
  ASSERT_EQ(origin.Wait(10), 0) << origin.log();
  EXPECT_THAT(origin.log(), ::testing::HasSubstr(
                                absl::StrCat(DepthMapName(lacking.id), " (scene.json images[0]")));
  EXPECT_THAT(origin.log(), ::testing::HasSubstr("depth map is missing"));
  EXPECT_THAT(origin.log(), ::testing::HasSubstr(".depth.byte_size: manifest says"));
}

TEST_F(SwarmTest, CancelStopsAStreamAndNothingArrives) {
  StartTracker();
  // Each stream (and Ping) waits 1.5 s before its first byte.
  StartPeer("slow", Scene(), {"--origin", "--fault-latency-ms", "1500"});
  std::unique_ptr<GrpcFetcher> fetcher = MakeFetcher();
  struct Sink : FetchSink {
    void OnProgress(RefIndex, uint64_t, uint64_t) override {}
    void OnArrived(RefIndex, ImagePayload) override { ++arrived; }
    void OnFailed(RefIndex) override { ++failed; }
    std::atomic<int> arrived{0}, failed{0};
  };
  auto sink = std::make_shared<Sink>();
  fetcher->Start(RefIndex(0), sink);
  fetcher->Start(RefIndex(1), sink);
  for (int i = 0; i < 500 && fetcher->stats().requests < 2; ++i) {  // both streams open
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(fetcher->stats().requests, 2);
  const auto start = std::chrono::steady_clock::now();
  fetcher->Cancel(RefIndex(0));
  fetcher->Cancel(RefIndex(1));
  for (int i = 0; i < 100 && fetcher->stats().cancels < 2; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(fetcher->stats().cancels, 2);
  EXPECT_LT(seconds, 1.0) << "the streams were not cancelled, they ran out";
  EXPECT_EQ(sink->arrived, 0);
  EXPECT_EQ(sink->failed, 0);
}

TEST_F(SwarmTest, ViewerWarpsDepthMapsAndSearchesWhereOneIsMissing) {
  // The origin lacks the depth map of every other image: frames whose
  // references all have theirs are warped, the others searched; none fails.
  const fs::path copy = Work("scene");
  fs::copy(Scene(), copy, fs::copy_options::recursive);
  for (size_t i = 0; i < manifest().images.size(); i += 2) {
    fs::remove(copy / "depth" / DepthMapName(manifest().images[i].id));
  }
  StartTracker();
  StartPeer("origin", copy, {"--origin"});
  const fs::path out = Work("view");
  auto view = RunCommand(absl::StrCat(IbrBinary(), Tls("viewer"), " view --tracker ", tracker(),
                                      " --scene-name corridor --walk seed --frames 12 --width 96 "
                                      "--fps 0 --method depth --out ",
                                      out.string()));
  ASSERT_EQ(view.exit_code, 0) << view.output;
  auto summary = ReadFile(out / "summary.json");
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_THAT(*summary, ::testing::Not(::testing::HasSubstr("\"none\"")));
  EXPECT_THAT(*summary, ::testing::HasSubstr("\"epipolar\": "));
  EXPECT_THAT(view.output, ::testing::HasSubstr("is used without it"));
}

TEST_F(SwarmTest, FetchCommandWritesVerifiedFilesAndFailsWhenAnImageIsNowhere) {
  StartTracker();
  // Two thirds of the scene, and no origin: the scene published by the origin
  // identity (under TLS a peer does not publish).
  {
    auto origin = LoadTlsFiles(Id("origin"));
    ASSERT_TRUE(origin.ok()) << origin.status();
    auto stub = v1::Tracker::NewStub(MakeChannel(tracker(), ChannelCredentialsFor(&*origin)));
    v1::PublishSceneRequest request;
    *request.mutable_manifest() = ManifestToProto(manifest());
    v1::PublishSceneResponse response;
    grpc::ClientContext context;
    ASSERT_TRUE(stub->PublishScene(&context, request, &response).ok());
  }
  StartPeer("peer-0", Shard(0));
  const fs::path out = Work("fetched");
  const std::string fetch = absl::StrCat(IbrBinary(), Tls("viewer"), " fetch --tracker ", tracker(),
                                         " --scene-name corridor --out ", out.string());
  // Images of shard 0 (by name) and of another shard only.
  auto shard = LoadScene(Shard(0), {.require_all_images = false, .verify_images = false});
  ASSERT_TRUE(shard.ok());
  const ReferenceImage& held = *manifest().FindImage(shard->present[0]);
  auto ok = RunCommand(absl::StrCat(fetch, " --only ", held.name));
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_THAT(ok.output, ::testing::HasSubstr("fetched 1 of 1 images"));
  EXPECT_THAT(ok.output, ::testing::HasSubstr("and 1 depth maps"));
  EXPECT_TRUE(fs::exists(out / held.name));
  EXPECT_TRUE(fs::exists(out / "depth" / DepthMapName(held.id)));

  auto all = RunCommand(fetch + " --all");
  EXPECT_NE(all.exit_code, 0);
  EXPECT_THAT(all.output, ::testing::HasSubstr("could not be fetched intact"));
  EXPECT_THAT(all.output, ::testing::HasSubstr("no live holder"));
}

TEST_F(SwarmTest, BadFlagsAndAnUnreachableTrackerAreReportedClearly) {
  const std::string ibr = IbrBinary();
  auto bad = RunCommand(absl::StrCat(ibr, " peer --scene ", Scene().string(), " --fault-drop 1.5"));
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.output, ::testing::HasSubstr("--fault-drop: 1.5 is not in [0, 1]"));
  auto unreachable = RunCommand(absl::StrCat(ibr, " peer --scene ", Scene().string(),
                                             " --tracker 127.0.0.1:1 --tracker-wait-s 1"));
  EXPECT_NE(unreachable.exit_code, 0);
  EXPECT_THAT(unreachable.output, ::testing::HasSubstr("cannot reach the tracker at 127.0.0.1:1"));
  auto missing = RunCommand(
      absl::StrCat(ibr, " peer --origin --scene ", Shard(0).string(), " --tracker 127.0.0.1:1"));
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_THAT(missing.output, ::testing::HasSubstr("images/"));
}

}  // namespace
}  // namespace ibr
