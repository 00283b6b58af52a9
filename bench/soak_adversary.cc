#include "bench/soak_adversary.h"

#include <arpa/inet.h>
#include <glog/logging.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <memory>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/fs.h"
#include "common/identity.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"

namespace ibr {

void AdversaryTally::Add(const std::string& attack, bool as_expected, const std::string& answer) {
  std::lock_guard lock(mutex_);
  Counts& c = counts_[attack];
  ++c.tries;
  if (as_expected) {
    ++c.expected;
  } else {
    c.unexpected = answer.substr(0, 160);
  }
}

std::map<std::string, AdversaryTally::Counts> AdversaryTally::counts() const {
  std::lock_guard lock(mutex_);
  return counts_;
}

int64_t AdversaryTally::unexpected() const {
  std::lock_guard lock(mutex_);
  int64_t n = 0;
  for (const auto& [attack, c] : counts_) n += c.tries - c.expected;
  return n;
}

namespace {

using Clock = std::chrono::steady_clock;

std::string Answer(const grpc::Status& status) {
  return status.ok() ? "OK"
                     : absl::StrCat(static_cast<int>(status.error_code()), ": ",
                                    status.error_message().substr(0, 120));
}

std::unique_ptr<grpc::ClientContext> Deadline(double seconds) {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(1000 * seconds)));
  return context;
}

// The attacker: the credentials of its identities, and the attacks.
class Adversary {
 public:
  Adversary(const AdversaryTargets& t, AdversaryTally& tally) : t_(t), tally_(tally) {
    scene_id_ = SceneIdOf(t.manifest);
    auto credentials = [&](const std::string& name) {
      absl::StatusOr<TlsFiles> files = LoadTlsFiles(t.ids / name);
      CHECK(files.ok()) << files.status();
      return ChannelCredentialsFor(&*files);
    };
    mallory_ = credentials("mallory");
    evil_origin_ = credentials("evil-origin");
    TlsFiles anonymous;
    absl::StatusOr<std::string> ca = ReadFile(t.ids / "mallory" / kCaCertFile);
    CHECK(ca.ok()) << ca.status();
    anonymous.ca_pem = *ca;
    anonymous_ = ChannelCredentialsFor(&anonymous);
  }

  void Round() {
    ReplicateDuplicates();
    HalfOpenFlood();
    FakeHolder();
    Impersonate();
    SquatName();
    FillTable();
    KeyInjection();
    StreamFlood();
    LargeRequests();
  }

 private:
  std::unique_ptr<v1::Tracker::Stub> Tracker(
      const std::shared_ptr<grpc::ChannelCredentials>& as) const {
    return v1::Tracker::NewStub(MakeChannel(t_.tracker, as));
  }

  v1::AnnounceRequest AnnounceOf(const std::string& peer_id, const std::string& address) const {
    v1::AnnounceRequest request;
    request.set_scene_id(scene_id_);
    request.set_peer_id(peer_id);
    request.set_address(address);
    request.set_role(v1::ROLE_PEER);
    for (const ReferenceImage& image : t_.manifest.images) {
      request.add_held_image_ids(image.id.value());
    }
    return request;
  }

  // Each id 2,000 times: the peer fetches each once, whatever the request repeats.
  void ReplicateDuplicates() {
    v1::ReplicateRequest request;
    request.set_scene_id(scene_id_);
    for (int k = 0; k < 2000; ++k) {
      for (const ReferenceImage& image : t_.manifest.images)
        request.add_image_ids(image.id.value());
    }
    v1::ReplicateResponse response;
    const grpc::Status status = v1::Peer::NewStub(MakeChannel(t_.steady_peer, mallory_, "peer-0"))
                                    ->Replicate(Deadline(60).get(), request, &response);
    const size_t images = t_.manifest.images.size();
    tally_.Add("replicate-duplicates",
               !status.ok() || response.fetched() + response.already_held() <= images,
               absl::StrCat(Answer(status), " fetched ", response.fetched()));
  }

  // Silent connections, held a second: the servers answer health checks after.
  void HalfOpenFlood() {
    std::vector<int> fds;
    for (const std::string& address : {t_.tracker, t_.origin}) {
      int port = 0;
      (void)absl::SimpleAtoi(address.substr(address.rfind(':') + 1), &port);
      for (int k = 0; k < 100; ++k) {
        const int fd = socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in to{};
        to.sin_family = AF_INET;
        to.sin_port = htons(static_cast<uint16_t>(port));
        to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) == 0) {
          fds.push_back(fd);
        } else if (fd >= 0) {
          close(fd);
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::seconds(1));
    for (const int fd : fds) close(fd);
    v1::ListScenesResponse scenes;
    const grpc::Status status =
        Tracker(anonymous_)->ListScenes(Deadline(5).get(), v1::ListScenesRequest(), &scenes);
    tally_.Add("half-open-flood", status.ok(), Answer(status));
  }

  // The tracker lists it (any address may be advertised); fetchers fail its
  // handshake at that address, and go on with the honest holders.
  void FakeHolder() {
    v1::AnnounceResponse response;
    const grpc::Status status = Tracker(mallory_)->Announce(
        Deadline(5).get(), AnnounceOf("mallory", t_.honest_peer), &response);
    tally_.Add("fake-holder", status.ok() || status.error_code() == grpc::RESOURCE_EXHAUSTED,
               Answer(status));
  }

  void Impersonate() {
    v1::AnnounceResponse announced;
    const grpc::Status announce = Tracker(mallory_)->Announce(
        Deadline(5).get(), AnnounceOf("peer-1", "127.0.0.1:1"), &announced);
    tally_.Add("impersonate", announce.error_code() == grpc::PERMISSION_DENIED, Answer(announce));
    v1::LeaveRequest leave;
    leave.set_scene_id(scene_id_);
    leave.set_peer_id("origin");
    v1::LeaveResponse left;
    const grpc::Status status = Tracker(mallory_)->Leave(Deadline(5).get(), leave, &left);
    tally_.Add("impersonate", status.error_code() == grpc::PERMISSION_DENIED, Answer(status));
  }

  grpc::Status Publish(const SceneManifest& manifest) const {
    v1::PublishSceneRequest request;
    *request.mutable_manifest() = ManifestToProto(manifest);
    v1::PublishSceneResponse response;
    return Tracker(evil_origin_)->PublishScene(Deadline(5).get(), request, &response);
  }

  void SquatName() {
    SceneManifest forged = t_.manifest;
    forged.images[0].sha256 = std::string(64, '0');
    const grpc::Status status = Publish(forged);
    tally_.Add("squat-name", status.error_code() == grpc::PERMISSION_DENIED, Answer(status));
  }

  // Scenes of its own past its quota are refused; those within it are its
  // to own (the same ones again are no-ops).
  void FillTable() {
    for (int k = 0; k < 20; ++k) {
      SceneManifest own = t_.manifest;
      own.name = absl::StrCat("adversary-", k);
      const grpc::Status status = Publish(own);
      const bool within_quota = k < 16;
      tally_.Add("fill-table",
                 within_quota ? status.ok() : status.error_code() == grpc::RESOURCE_EXHAUSTED,
                 absl::StrCat("scene ", k, ": ", Answer(status)));
    }
  }

  void KeyInjection() {
    v1::AnnounceRequest request = AnnounceOf("mallory", "127.0.0.1:1");
    request.set_scene_id(absl::StrCat(scene_id_, ":leases"));
    v1::AnnounceResponse response;
    const grpc::Status status = Tracker(mallory_)->Announce(Deadline(5).get(), request, &response);
    tally_.Add("key-injection", status.error_code() == grpc::INVALID_ARGUMENT, Answer(status));
  }

  // 300 streams over 3 connections (100 each, the per-connection cap) that
  // read one chunk and then nothing: the origin serves at most 256 at once
  // and refuses the rest before reading their requests; every stream gets
  // one answer or the other (the origin's memory is in its RSS).
  void StreamFlood() {
    constexpr int kConnections = 3, kPerConnection = 100;
    struct Stream {
      std::unique_ptr<grpc::ClientContext> context;
      std::unique_ptr<grpc::ClientReader<v1::FetchChunk>> reader;
    };
    std::vector<std::unique_ptr<v1::Peer::Stub>> stubs;
    std::vector<Stream> streams;
    v1::FetchRequest request;
    request.set_scene_id(scene_id_);
    request.set_image_id(t_.manifest.images[0].id.value());
    for (int c = 0; c < kConnections; ++c) {
      stubs.push_back(v1::Peer::NewStub(MakeChannel(t_.origin, anonymous_, "origin")));
      for (int k = 0; k < kPerConnection; ++k) {
        Stream s{Deadline(20), nullptr};
        s.reader = stubs.back()->Fetch(s.context.get(), request);
        streams.push_back(std::move(s));
      }
    }
    int served = 0, refused = 0;
    std::string other;
    for (Stream& s : streams) {
      v1::FetchChunk chunk;
      if (s.reader->Read(&chunk)) {
        ++served;
        continue;
      }
      const grpc::Status status = s.reader->Finish();
      if (status.error_code() == grpc::RESOURCE_EXHAUSTED) {
        ++refused;
      } else {
        other = Answer(status);
      }
    }
    for (Stream& s : streams) s.context->TryCancel();
    for (Stream& s : streams) {
      if (s.reader != nullptr) (void)s.reader->Finish();
    }
    tally_.Add("stream-flood", other.empty(),
               absl::StrCat(served, " served, ", refused, " refused, other: ", other));
  }

  void LargeRequests() {
    const std::string huge(15 << 20, 'a');
    v1::LocateRequest locate;
    locate.set_scene_id(huge);
    v1::LocateResponse located;
    const grpc::Status tracker = Tracker(mallory_)->Locate(Deadline(10).get(), locate, &located);
    tally_.Add("large-request",
               tracker.error_code() == grpc::INVALID_ARGUMENT ||
                   tracker.error_code() == grpc::RESOURCE_EXHAUSTED ||
                   tracker.error_code() == grpc::UNAVAILABLE,
               Answer(tracker));
    v1::FetchRequest fetch;
    fetch.set_scene_id(huge);
    auto context = Deadline(10);
    auto reader =
        v1::Peer::NewStub(MakeChannel(t_.origin, mallory_, "origin"))->Fetch(context.get(), fetch);
    v1::FetchChunk chunk;
    while (reader->Read(&chunk)) {
    }
    const grpc::Status origin = reader->Finish();
    tally_.Add(
        "large-request",
        origin.error_code() == grpc::RESOURCE_EXHAUSTED || origin.error_code() == grpc::UNAVAILABLE,
        Answer(origin));
  }

  const AdversaryTargets& t_;
  AdversaryTally& tally_;
  std::string scene_id_;
  std::shared_ptr<grpc::ChannelCredentials> mallory_, evil_origin_, anonymous_;
};

}  // namespace

void AdversaryLoop(const AdversaryTargets& targets, Clock::time_point end, AdversaryTally& tally) {
  Adversary adversary(targets, tally);
  while (Clock::now() < end) {
    adversary.Round();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

}  // namespace ibr
