// Attacks on the identities of a swarm over mutual TLS: a tracker, an origin
// and two shard peers as real `ibr` processes on loopback, each with its own
// identity of one swarm CA; the attacker is this process with certificates of
// its own (a peer's, an origin's, one of another CA) or none. It impersonates
// a peer, announces fake peers, leaves for others or claims the origin's
// role, and takes a scene's name or fills the tracker's table. Each test
// asserts that the attack fails and that an honest fetch still gets every
// image.
#include <glog/logging.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/identity.h"
#include "common/process.h"
#include "common/sha256.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/grpc_fetcher.h"
#include "peer/tracker_client.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "scene/scene.h"
#include "tests/support/test_support.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

using ::ibr::testing::IbrBinary;
using ::ibr::testing::RunCommand;
using ::ibr::testing::StatusIs;
using ::ibr::testing::TempDir;

// A TCP port that accepts connections and never answers (the kernel
// completes the handshake from the backlog): a black hole.
class BlackHole {
 public:
  BlackHole() {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    CHECK_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    CHECK_EQ(listen(fd_, 64), 0);
    socklen_t size = sizeof addr;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &size);
    port_ = ntohs(addr.sin_port);
  }
  ~BlackHole() { close(fd_); }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }

 private:
  int fd_ = -1;
  int port_ = 0;
};

class TlsAttacksTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    const std::string ibr = IbrBinary();
    const fs::path d = dir_->path();
    ASSERT_EQ(RunCommand(absl::StrCat(ibr,
                                      " scene synth --preset corridor --width 160 "
                                      "--height 120 --supersample 1 --out ",
                                      (d / "scene").string()))
                  .exit_code,
              0);
    ASSERT_EQ(RunCommand(absl::StrCat(ibr, " scene shard ", (d / "scene").string(),
                                      " --peers 2 --replication 1 --out ", (d / "shards").string()))
                  .exit_code,
              0);
    // The swarm's CA and identities, and a rogue CA with an impostor "peer-0".
    ASSERT_EQ(RunCommand(absl::StrCat(ibr, " swarm init --out ", (d / "ca").string())).exit_code,
              0);
    ASSERT_EQ(
        RunCommand(absl::StrCat(ibr, " swarm init --out ", (d / "rogue-ca").string())).exit_code,
        0);
    for (const auto& [name, role, ca] :
         std::vector<std::tuple<std::string, std::string, std::string>>{
             {"tracker", "tracker", "ca"},
             {"origin", "origin", "ca"},
             {"peer-0", "peer", "ca"},
             {"peer-1", "peer", "ca"},
             {"viewer", "viewer", "ca"},
             {"mallory", "peer", "ca"},
             {"evil-origin", "origin", "ca"},
             {"old-tracker", "tracker", "ca"},
             {"impostor", "peer", "rogue-ca"}}) {
      const std::string name_arg = name == "impostor" ? "peer-0" : name;
      ASSERT_EQ(RunCommand(absl::StrCat(ibr, " swarm issue --ca ", (d / ca).string(), " --role ",
                                        role, " --name ", name_arg, " --localhost --out ",
                                        (d / "ids" / name).string()))
                    .exit_code,
                0)
          << name;
    }
    auto scene = LoadScene(d / "scene");
    ASSERT_TRUE(scene.ok()) << scene.status();
    manifest_ = new SceneManifest(scene->manifest);
    // This process fetches as the viewer (the process identity); the attacks
    // use explicit credentials.
    ASSERT_TRUE(UseTls(d / "ids" / "viewer", false).ok());
  }
  static void TearDownTestSuite() {
    delete manifest_;
    delete dir_;
  }

  static fs::path Id(const std::string& name) { return dir_->path() / "ids" / name; }
  static const SceneManifest& manifest() { return *manifest_; }
  static std::string scene_id() { return SceneIdOf(manifest()); }

  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(StartTracker("127.0.0.1:0"));
    origin_address_ = StartPeer("origin", dir_->path() / "scene", {"--origin"});
    peer_addresses_.push_back(StartPeer("peer-0", dir_->path() / "shards" / "shard-0"));
    peer_addresses_.push_back(StartPeer("peer-1", dir_->path() / "shards" / "shard-1"));
  }

  // The tracker on `listen` with the identity directory `identity` (the
  // tracker's when empty), its scenes kept in work_/tracker.state.
  void StartTracker(const std::string& listen, fs::path identity = {}) {
    if (identity.empty()) identity = Id("tracker");
    fs::remove(work_.path() / "tracker.port");  // a restart's, once it listens
    auto tracker = StartServerProcess(
        {IbrBinary(), "--tls", identity.string(), "tracker", "--listen", listen,
         "--announce-interval-ms", "200", "--lease-ttl-ms", "1500", "--max-scenes-per-identity",
         "4", "--state", (work_.path() / "tracker.state").string()},
        work_.path(), "tracker", 10);
    ASSERT_TRUE(tracker.ok()) << tracker.status();
    tracker_ = std::move(tracker->process);
    tracker_address_ = absl::StrCat("127.0.0.1:", tracker->port);
  }

  std::string StartPeer(const std::string& name, const fs::path& scene,
                        std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {IbrBinary(), "--tls",       Id(name).string(),
                                     "peer",      "--tracker",   tracker_address_,
                                     "--scene",   scene.string()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    auto server = StartServerProcess(argv, work_.path(), name, 15);
    CHECK(server.ok()) << server.status();
    peers_.push_back(std::move(server->process));
    return absl::StrCat("127.0.0.1:", server->port);
  }

  // The attacker's credentials: those of identity directory `name`, or of
  // the swarm's CA alone (TLS without a client certificate).
  static std::shared_ptr<grpc::ChannelCredentials> As(const std::string& name) {
    auto files = LoadTlsFiles(Id(name));
    CHECK(files.ok()) << files.status();
    return ChannelCredentialsFor(&*files);
  }
  static std::shared_ptr<grpc::ChannelCredentials> Anonymous() {
    TlsFiles files;
    auto ca = ReadFile(dir_->path() / "ca" / kCaCertFile);
    CHECK(ca.ok());
    files.ca_pem = *ca;
    return ChannelCredentialsFor(&files);
  }
  std::unique_ptr<v1::Tracker::Stub> TrackerAs(
      std::shared_ptr<grpc::ChannelCredentials> credentials) const {
    return v1::Tracker::NewStub(MakeChannel(tracker_address_, std::move(credentials)));
  }

  static grpc::Status Announce(v1::Tracker::Stub& stub, const std::string& peer_id,
                               const std::string& address, v1::Role role = v1::ROLE_PEER) {
    v1::AnnounceRequest request;
    request.set_scene_id(scene_id());
    request.set_peer_id(peer_id);
    request.set_address(address);
    request.set_role(role);
    for (const ReferenceImage& image : manifest().images) {
      request.add_held_image_ids(image.id.value());
    }
    v1::AnnounceResponse response;
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    return stub.Announce(&context, request, &response);
  }
  static grpc::Status Leave(v1::Tracker::Stub& stub, const std::string& peer_id) {
    v1::LeaveRequest request;
    request.set_scene_id(scene_id());
    request.set_peer_id(peer_id);
    v1::LeaveResponse response;
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    return stub.Leave(&context, request, &response);
  }
  static grpc::Status Publish(v1::Tracker::Stub& stub, const SceneManifest& manifest) {
    v1::PublishSceneRequest request;
    *request.mutable_manifest() = ManifestToProto(manifest);
    v1::PublishSceneResponse response;
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(5)));
    return stub.PublishScene(&context, request, &response);
  }

  // The holders the tracker lists for the scene's first image, by peer id.
  std::map<std::string, std::string> HoldersOfFirstImage() const {
    auto stub = TrackerAs(As("viewer"));
    v1::LocateRequest request;
    request.set_scene_id(scene_id());
    request.add_image_ids(manifest().images[0].id.value());
    v1::LocateResponse response;
    grpc::ClientContext context;
    EXPECT_TRUE(stub->Locate(&context, request, &response).ok());
    std::map<std::string, std::string> holders;
    for (const v1::Holder& h : response.locations(0).holders()) holders[h.peer_id()] = h.address();
    return holders;
  }

  // The scene id the tracker gives the viewer for `name` (GetScene by name);
  // the status's message where it gives none.
  std::string SceneIdOfName(const std::string& name) const {
    v1::GetSceneRequest get;
    get.set_name(name);
    v1::GetSceneResponse got;
    grpc::ClientContext context;
    const grpc::Status status = TrackerAs(As("viewer"))->GetScene(&context, get, &got);
    return status.ok() ? got.scene_id() : status.error_message();
  }

  // The honest fetch: every image, intact, as the viewer.
  void ExpectHonestFetchSucceeds() const {
    GrpcFetcherOptions options;
    options.tracker = tracker_address_;
    options.manifest = manifest();
    auto fetcher = GrpcFetcher::Create(options);
    ASSERT_TRUE(fetcher.ok()) << fetcher.status();
    std::vector<int> all;
    for (size_t i = 0; i < manifest().images.size(); ++i) all.push_back(static_cast<int>(i));
    const auto results = (*fetcher)->FetchAll(all);
    for (size_t i = 0; i < all.size(); ++i) {
      ASSERT_TRUE(results[i].ok()) << results[i].status();
      EXPECT_EQ(Sha256Hex(*results[i]->image), manifest().images[i].sha256);
    }
  }

  TempDir work_;
  std::unique_ptr<ChildProcess> tracker_;
  std::vector<std::unique_ptr<ChildProcess>> peers_;
  std::string tracker_address_;
  std::string origin_address_;
  std::vector<std::string> peer_addresses_;

  static TempDir* dir_;
  static SceneManifest* manifest_;
};

TempDir* TlsAttacksTest::dir_ = nullptr;
SceneManifest* TlsAttacksTest::manifest_ = nullptr;

// Impersonation: announcing an existing peer_id with another address.
TEST_F(TlsAttacksTest, AnnouncingAnotherPeersIdIsRefused) {
  BlackHole hole;
  // A swarm member naming another peer's id.
  auto mallory = TrackerAs(As("mallory"));
  EXPECT_EQ(Announce(*mallory, "peer-0", hole.address()).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  // TLS without a certificate.
  auto anonymous = TrackerAs(Anonymous());
  EXPECT_EQ(Announce(*anonymous, "peer-0", hole.address()).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  // A certificate named peer-0 from another CA: the handshake fails.
  auto impostor = TrackerAs(As("impostor"));
  EXPECT_EQ(Announce(*impostor, "peer-0", hole.address()).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  // No TLS at all.
  auto plain =
      v1::Tracker::NewStub(MakeChannel(tracker_address_, grpc::InsecureChannelCredentials()));
  EXPECT_EQ(Announce(*plain, "peer-0", hole.address()).error_code(), grpc::StatusCode::UNAVAILABLE);

  const auto holders = HoldersOfFirstImage();
  for (const auto& [peer_id, address] : holders) EXPECT_NE(address, hole.address()) << peer_id;
  ExpectHonestFetchSucceeds();
}

// Fake peers pointing at a black hole, or at another peer's port; Replicate
// asked by anyone.
TEST_F(TlsAttacksTest, FakePeersAreRefusedOrFailTheirHandshake) {
  BlackHole hole;
  auto mallory = TrackerAs(As("mallory"));
  // Ten invented peer ids: none is mallory's name.
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(Announce(*mallory, absl::StrCat("fake-", k), hole.address()).error_code(),
              grpc::StatusCode::PERMISSION_DENIED);
  }
  auto anonymous = TrackerAs(Anonymous());
  EXPECT_EQ(Announce(*anonymous, "fake", hole.address()).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  // Mallory may announce as itself only (one lease), here at peer-1's port:
  // dialled as "mallory", peer-1's certificate fails the handshake at once
  // (UNAVAILABLE, not a deadline).
  ASSERT_TRUE(Announce(*mallory, "", peer_addresses_[1]).ok());
  EXPECT_EQ(HoldersOfFirstImage().count("mallory"), 1u);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(HoldersOfFirstImage().count(absl::StrCat("fake-", k)), 0u);
  auto as_mallory = v1::Peer::NewStub(MakeChannelToPeer(peer_addresses_[1], "mallory"));
  grpc::ClientContext ping_context;
  ping_context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(20)));
  v1::PingResponse pong;
  EXPECT_EQ(as_mallory->Ping(&ping_context, v1::PingRequest(), &pong).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  auto as_peer1 = v1::Peer::NewStub(MakeChannelToPeer(peer_addresses_[1], "peer-1"));
  grpc::ClientContext ping_ok;
  EXPECT_TRUE(as_peer1->Ping(&ping_ok, v1::PingRequest(), &pong).ok());

  // Replicate makes a peer dial: not for a client without a certificate, nor
  // for a viewer.
  v1::ReplicateRequest replicate;
  replicate.set_scene_id(scene_id());
  replicate.add_image_ids(manifest().images[0].id.value());
  v1::ReplicateResponse replicated;
  auto anonymous_peer = v1::Peer::NewStub(MakeChannel(peer_addresses_[0], Anonymous(), "peer-0"));
  grpc::ClientContext c1;
  EXPECT_EQ(anonymous_peer->Replicate(&c1, replicate, &replicated).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  auto viewer_peer = v1::Peer::NewStub(MakeChannel(peer_addresses_[0], As("viewer"), "peer-0"));
  grpc::ClientContext c2;
  EXPECT_EQ(viewer_peer->Replicate(&c2, replicate, &replicated).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);

  ExpectHonestFetchSucceeds();
}

// Holders of their own names at honest holders' addresses, names that sort
// before the honest ones (the tracker lists holders by name): every image of
// shard 0 has a fake beside each of its holders, the origin and peer-0. A
// fetcher that keyed its sources by address dialled those addresses expecting
// the fakes' names and failed every handshake; keyed by name and address, the
// fakes fail their own and the honest holders still serve.
TEST_F(TlsAttacksTest, FakeHoldersAtHonestAddressesDoNotStopAFetch) {
  auto mallory = TrackerAs(As("mallory"));
  auto evil = TrackerAs(As("evil-origin"));
  ASSERT_TRUE(Announce(*mallory, "", origin_address_).ok());
  ASSERT_TRUE(Announce(*evil, "", peer_addresses_[0]).ok());
  const std::map<std::string, std::string> holders = HoldersOfFirstImage();
  ASSERT_EQ(holders.count("mallory"), 1u);
  ASSERT_EQ(holders.count("evil-origin"), 1u);
  ExpectHonestFetchSucceeds();
}

// Replicate repeating every id: a peer fetches each missing image once,
// not once per repetition (which multiplied its memory by the request).
TEST_F(TlsAttacksTest, ReplicateFetchesEachImageOnceHoweverOftenAsked) {
  v1::ReplicateRequest replicate;
  replicate.set_scene_id(scene_id());
  for (int k = 0; k < 1000; ++k) {
    for (const ReferenceImage& image : manifest().images) replicate.add_image_ids(image.id.value());
  }
  auto stub = v1::Peer::NewStub(MakeChannel(peer_addresses_[0], As("mallory"), "peer-0"));
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + absl::Seconds(60)));
  v1::ReplicateResponse response;
  const grpc::Status status = stub->Replicate(&context, replicate, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_GT(response.fetched(), 0u);
  EXPECT_EQ(response.fetched() + response.already_held(),
            static_cast<uint32_t>(manifest().images.size()));
  ExpectHonestFetchSucceeds();
}

// A tracker run with a viewer's certificate (every swarm certificate is valid
// for loopback) and the real scene published there under its name: a client
// refuses its answers, and still gets the scene from the real tracker.
TEST_F(TlsAttacksTest, AServerWithoutATrackersCertificateIsNotBelievedAsTheTracker) {
  auto rogue = StartServerProcess(
      {IbrBinary(), "--tls", Id("viewer").string(), "tracker", "--listen", "127.0.0.1:0"},
      work_.path(), "rogue-tracker", 10);
  ASSERT_TRUE(rogue.ok()) << rogue.status();
  const std::string address = absl::StrCat("127.0.0.1:", rogue->port);
  auto stub = v1::Tracker::NewStub(MakeChannel(address, As("evil-origin")));
  ASSERT_TRUE(Publish(*stub, manifest()).ok());
  const auto believed = GetSceneFromTracker(address, "", manifest().name);
  EXPECT_EQ(believed.status().code(), absl::StatusCode::kUnauthenticated) << believed.status();
  EXPECT_THAT(believed.status().message(), ::testing::HasSubstr("'viewer', a viewer"));
  const auto honest = GetSceneFromTracker(tracker_address_, scene_id(), "");
  ASSERT_TRUE(honest.ok()) << honest.status();
  EXPECT_EQ(honest->first, scene_id());
  ExpectHonestFetchSucceeds();
}

// Revocation: the identity directory `name`, copied into the test's work
// directory with the CA's revocation list beside its ca.crt.
fs::path WithRevocationList(const fs::path& identity, const fs::path& ca, const fs::path& into) {
  fs::copy(identity, into, fs::copy_options::recursive);
  fs::copy_file(ca / kCrlFile, into / kCrlFile);
  return into;
}

// Certificates revoked with `ibr swarm revoke`: a tracker given the list
// refuses their writes, a client given it drops a tracker's answer signed by
// one, and a node whose own certificate is listed does not start; honest
// fetches go on.
TEST_F(TlsAttacksTest, RevokedCertificatesAreRefusedWhereverAnIdentityCounts) {
  ASSERT_TRUE(Announce(*TrackerAs(As("mallory")), "mallory", "127.0.0.1:1").ok());
  const fs::path ca = dir_->path() / "ca";
  const auto revoke = RunCommand(absl::StrCat(
      IbrBinary(), " swarm revoke --ca ", ca.string(), " ",
      (Id("mallory") / kNodeCertFile).string(), " ", (Id("evil-origin") / kNodeCertFile).string(),
      " ", (Id("old-tracker") / kNodeCertFile).string()));
  ASSERT_EQ(revoke.exit_code, 0) << revoke.output;
  EXPECT_THAT(revoke.output, ::testing::HasSubstr("3 certificate(s) revoked"));
  tracker_->Signal(SIGKILL);
  ASSERT_GE(tracker_->Wait(10), 0);
  ASSERT_NO_FATAL_FAILURE(StartTracker(
      tracker_address_, WithRevocationList(Id("tracker"), ca, work_.path() / "tracker-id")));

  const grpc::Status announce = Announce(*TrackerAs(As("mallory")), "mallory", "127.0.0.1:1");
  EXPECT_EQ(announce.error_code(), grpc::StatusCode::UNAUTHENTICATED) << announce.error_message();
  EXPECT_THAT(announce.error_message(), ::testing::HasSubstr("'mallory' is revoked"));
  SceneManifest forged = manifest();
  forged.name = "evil-scene";
  EXPECT_EQ(Publish(*TrackerAs(As("evil-origin")), forged).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);

  // A tracker run with a revoked tracker certificate (it has no list) is not
  // believed by a client that has one.
  auto rogue = StartServerProcess(
      {IbrBinary(), "--tls", Id("old-tracker").string(), "tracker", "--listen", "127.0.0.1:0"},
      work_.path(), "old-tracker", 10);
  ASSERT_TRUE(rogue.ok()) << rogue.status();
  const fs::path viewer = WithRevocationList(Id("viewer"), ca, work_.path() / "viewer-id");
  const auto listed = RunCommand(absl::StrCat(
      IbrBinary(), " --tls ", viewer.string(), " scenes --tracker 127.0.0.1:", rogue->port));
  EXPECT_NE(listed.exit_code, 0) << listed.output;
  EXPECT_THAT(listed.output, ::testing::HasSubstr("'old-tracker' is revoked"));

  // A node whose own certificate is revoked refuses to start, naming it.
  const fs::path mallory = WithRevocationList(Id("mallory"), ca, work_.path() / "mallory-id");
  const auto started = RunCommand(
      absl::StrCat("timeout 20 ", IbrBinary(), " --tls ", mallory.string(), " peer --tracker ",
                   tracker_address_, " --scene ", (dir_->path() / "scene").string()));
  EXPECT_NE(started.exit_code, 0);
  EXPECT_THAT(started.output, ::testing::HasSubstr("the certificate of 'mallory' is revoked"));

  // A list the CA did not sign stops a node too.
  const fs::path forged_list = work_.path() / "rogue-id";
  fs::copy(Id("viewer"), forged_list, fs::copy_options::recursive);
  ASSERT_TRUE(RevokeIdentities(dir_->path() / "rogue-ca", {Id("impostor") / kNodeCertFile}).ok());
  fs::copy_file(dir_->path() / "rogue-ca" / kCrlFile, forged_list / kCrlFile);
  EXPECT_THAT(LoadTlsFiles(forged_list).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, "not a revocation list signed by"));

  absl::SleepFor(absl::Seconds(3));  // the peers find the restarted tracker
  ExpectHonestFetchSucceeds();
}

// Dev mode listens on loopback only, by the address, not its spelling.
TEST(IsLoopbackListen, ParsesTheHost) {
  for (const char* loopback : {"127.0.0.1:80", "127.9.8.7:0", "[::1]:5", "localhost:1"}) {
    EXPECT_TRUE(IsLoopbackListen(loopback)) << loopback;
  }
  for (const char* other :
       {"127.evil.example:80", "127.0.0.1.example:80", "0.0.0.0:80", "[::]:80",
        "[::ffff:10.0.0.1]:80", "10.0.0.1:80", "127.0.0.1", "localhost.example:1", "[::1:80"}) {
    EXPECT_FALSE(IsLoopbackListen(other)) << other;
  }
}

// Leave for another peer's id; claiming ROLE_ORIGIN.
TEST_F(TlsAttacksTest, LeavingForAnotherPeerOrClaimingTheOriginRoleIsRefused) {
  auto mallory = TrackerAs(As("mallory"));
  auto anonymous = TrackerAs(Anonymous());
  for (const std::string victim : {"peer-0", "peer-1", "origin"}) {
    EXPECT_EQ(Leave(*mallory, victim).error_code(), grpc::StatusCode::PERMISSION_DENIED);
    EXPECT_EQ(Leave(*anonymous, victim).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  EXPECT_EQ(Announce(*mallory, "", "127.0.0.1:9", v1::ROLE_ORIGIN).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Announce(*mallory, "mallory", "127.0.0.1:9", v1::ROLE_ORIGIN).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  const auto holders = HoldersOfFirstImage();
  EXPECT_EQ(holders.count("origin"), 1u);
  EXPECT_EQ(holders.count("mallory"), 0u);
  ExpectHonestFetchSucceeds();
}

// Publishing under someone else's scene name; filling the table.
TEST_F(TlsAttacksTest, PublishingUnderAnotherOwnersNameOrFillingTheTableIsRefused) {
  SceneManifest forged = manifest();
  forged.images[0].sha256 = std::string(64, '0');  // same name, another manifest
  auto mallory = TrackerAs(As("mallory"));
  EXPECT_EQ(Publish(*mallory, forged).error_code(), grpc::StatusCode::PERMISSION_DENIED)
      << "a peer does not publish";
  auto anonymous = TrackerAs(Anonymous());
  EXPECT_EQ(Publish(*anonymous, forged).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  auto evil = TrackerAs(As("evil-origin"));
  EXPECT_EQ(Publish(*evil, forged).error_code(), grpc::StatusCode::PERMISSION_DENIED)
      << "the name belongs to the origin that published it first";
  // Junk scenes: the publisher's quota (4 at this tracker) ends it.
  int published = 0;
  grpc::Status last;
  for (int k = 0; k < 10; ++k) {
    SceneManifest junk = manifest();
    junk.name = absl::StrCat("junk-", k);
    last = Publish(*evil, junk);
    if (!last.ok()) break;
    ++published;
  }
  EXPECT_EQ(published, 4);
  EXPECT_EQ(last.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  // The real origin still publishes, and the name still means its scene.
  auto origin = TrackerAs(As("origin"));
  SceneManifest second = manifest();
  second.name = "corridor-2";
  EXPECT_TRUE(Publish(*origin, second).ok());
  EXPECT_EQ(SceneIdOfName(manifest().name), scene_id());
  ExpectHonestFetchSucceeds();
}

// A tracker restart: the scenes come back from its state file with their
// owners, so the name is still the origin's when another origin publishes
// first after the restart, and the peers, announcing again, are found.
TEST_F(TlsAttacksTest, ANameStaysWithItsOwnerAcrossATrackerRestart) {
  tracker_->Signal(SIGKILL);
  ASSERT_GE(tracker_->Wait(10), 0);
  ASSERT_NO_FATAL_FAILURE(StartTracker(tracker_address_));
  SceneManifest forged = manifest();
  forged.images[0].sha256 = std::string(64, '0');
  auto evil = TrackerAs(As("evil-origin"));
  EXPECT_EQ(Publish(*evil, forged).error_code(), grpc::StatusCode::PERMISSION_DENIED)
      << tracker_->log();
  EXPECT_EQ(SceneIdOfName(manifest().name), scene_id());
  EXPECT_THAT(tracker_->log(), ::testing::HasSubstr("tracker state: 1 scenes from"));
  // The peers find the restarted tracker on the same port within a few
  // announce intervals (their reconnect backoff is capped at 2 s).
  absl::SleepFor(absl::Seconds(3));
  ExpectHonestFetchSucceeds();
}

// Reads need no client certificate; dev mode refuses a non-loopback listen.
TEST_F(TlsAttacksTest, ReadsWorkForAnyTlsClientAndPlainServersStayOnLoopback) {
  v1::ListScenesResponse listed;
  grpc::ClientContext context;
  ASSERT_TRUE(TrackerAs(Anonymous())->ListScenes(&context, v1::ListScenesRequest(), &listed).ok());
  EXPECT_EQ(listed.scenes_size(), 1);
  const auto refused = RunCommand(absl::StrCat(IbrBinary(), " tracker --listen 0.0.0.0:0 2>&1"));
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_THAT(refused.output, ::testing::HasSubstr("without TLS"));
}

}  // namespace
}  // namespace ibr
