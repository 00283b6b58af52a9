#include "bench/transport_bench.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <functional>
#include <iostream>
#include <latch>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/process.h"
#include "common/stats.h"
#include "common/status.h"
#include "ibr/v1/peer.grpc.pb.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/grpc_fetcher.h"
#include "proto/rpc.h"
#include "scene/io/shard.h"
#include "scene/io/synth.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kShippedChunkKib = 256;  // `ibr peer --chunk-kib` default

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address));
  socklen_t length = sizeof(address);
  getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  close(fd);
  return ntohs(address.sin_port);
}

int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
    close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return fd;
}

// One connection that fetches whole images into memory. Both kinds do the
// same client-side work: receive every byte into a buffer of the image's
// size; no hashing (the fetcher's SHA-256 is measured apart, in the swarm).
class Client {
 public:
  virtual ~Client() = default;
  virtual absl::StatusOr<uint64_t> Fetch(int image) = 0;
};

struct BenchImage {
  uint32_t id;
  std::string name;
  uint64_t size;
};

class GrpcClient : public Client {
 public:
  GrpcClient(const std::string& address, std::string scene_id,
             const std::vector<BenchImage>& images)
      : channel_(MakeChannel(address)),
        stub_(v1::Peer::NewStub(channel_)),
        scene_id_(std::move(scene_id)),
        images_(images) {}
  bool Connected() {
    return channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5));
  }
  absl::StatusOr<uint64_t> Fetch(int image) override {
    const BenchImage& target = images_[image];
    v1::FetchRequest request;
    request.set_scene_id(scene_id_);
    request.set_image_id(target.id);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    auto reader = stub_->Fetch(&context, request);
    buffer_.clear();
    buffer_.reserve(target.size);
    v1::FetchChunk chunk;
    while (reader->Read(&chunk)) {
      if (buffer_.empty()) {
        buffer_.swap(*chunk.mutable_data());  // the first chunk: no copy
      } else {
        buffer_.append(chunk.data());
      }
    }
    IBR_RETURN_IF_ERROR(Annotate(FromGrpc(reader->Finish()), "Fetch " + target.name));
    if (buffer_.size() != target.size) return absl::DataLossError("short image " + target.name);
    return buffer_.size();
  }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Peer::Stub> stub_;
  std::string scene_id_;
  const std::vector<BenchImage>& images_;
  std::string buffer_;
};

// HTTP/1.1 with keep-alive: GET, headers, Content-Length bytes of body.
class HttpClient : public Client {
 public:
  HttpClient(int port, const std::vector<BenchImage>& images)
      : fd_(Connect(port)), images_(images) {}
  ~HttpClient() override {
    if (fd_ >= 0) close(fd_);
  }
  bool Connected() const { return fd_ >= 0; }
  absl::StatusOr<uint64_t> Fetch(int image) override {
    const BenchImage& target = images_[image];
    const std::string request =
        absl::StrCat("GET /", target.name, " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
    if (send(fd_, request.data(), request.size(), MSG_NOSIGNAL) !=
        static_cast<ssize_t>(request.size())) {
      return absl::UnavailableError("nginx: send failed");
    }
    // Headers (and maybe the start of the body) arrive in `pending_`.
    size_t header_end;
    while ((header_end = pending_.find("\r\n\r\n")) == std::string::npos) {
      IBR_RETURN_IF_ERROR(ReadMore());
    }
    const std::string headers = pending_.substr(0, header_end);
    if (!absl::StartsWith(headers, "HTTP/1.1 200")) {
      return absl::NotFoundError(
          absl::StrCat("nginx: ", headers.substr(0, headers.find('\r')), " for ", target.name));
    }
    uint64_t length = 0;
    for (absl::string_view line : absl::StrSplit(headers, "\r\n")) {
      if (absl::StartsWithIgnoreCase(line, "content-length:")) {
        (void)absl::SimpleAtoi(absl::StripAsciiWhitespace(line.substr(15)), &length);
      }
    }
    buffer_.clear();
    buffer_.reserve(length);
    buffer_.append(pending_, header_end + 4, std::string::npos);
    pending_.clear();
    char chunk[256 << 10];
    while (buffer_.size() < length) {
      const ssize_t n =
          recv(fd_, chunk, std::min<size_t>(sizeof(chunk), length - buffer_.size()), 0);
      if (n <= 0) return absl::UnavailableError("nginx: connection closed mid-body");
      buffer_.append(chunk, n);
    }
    if (length != target.size) return absl::DataLossError("nginx: wrong size for " + target.name);
    return length;
  }

 private:
  absl::Status ReadMore() {
    char chunk[16 << 10];
    const ssize_t n = recv(fd_, chunk, sizeof(chunk), 0);
    if (n <= 0) return absl::UnavailableError("nginx: connection closed");
    pending_.append(chunk, n);
    return absl::OkStatus();
  }

  int fd_;
  const std::vector<BenchImage>& images_;
  std::string pending_;
  std::string buffer_;
};

struct Measurement {
  double mb_per_s = 0;
  double first_image_ms = 0;
};

// `clients` workers (their connections already open) pull image indices from
// one counter until `fetches` images have arrived; the clock starts when all
// are released at once.
absl::StatusOr<Measurement> MeasureOnce(std::vector<std::unique_ptr<Client>>& clients, int fetches,
                                        int images) {
  std::atomic<int> next{0};
  std::atomic<uint64_t> bytes{0};
  std::atomic<int64_t> first_ns{std::numeric_limits<int64_t>::max()};
  std::latch start(1);
  std::mutex error_mutex;
  absl::Status error;
  std::vector<std::thread> workers;
  Clock::time_point t0;
  for (auto& client : clients) {
    workers.emplace_back([&, c = client.get()] {
      start.wait();
      for (int i; (i = next++) < fetches;) {
        absl::StatusOr<uint64_t> got = c->Fetch(i % images);
        if (!got.ok()) {
          std::lock_guard lock(error_mutex);
          error = got.status();
          return;
        }
        bytes += *got;
        const int64_t ns =
            std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
        int64_t seen = first_ns.load();
        while (ns < seen && !first_ns.compare_exchange_weak(seen, ns)) {
        }
      }
    });
  }
  t0 = Clock::now();
  start.count_down();
  for (std::thread& worker : workers) worker.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  IBR_RETURN_IF_ERROR(error);
  return Measurement{bytes / 1e6 / seconds, first_ns.load() / 1e6};
}

// Measurements by the number of parallel fetches.
using ByParallel = std::map<int, Measurement>;

// Opens a client's connection; called once per parallel fetch, before the clock starts.
using ClientFactory = std::function<absl::StatusOr<std::unique_ptr<Client>>()>;

// How much one configuration fetches.
struct Workload {
  int images = 0;   // in the scene: fetches cycle over them
  int fetches = 0;  // images per timed run
  int runs = 0;     // timed runs after a warm-up; the result is their median
};

// `parallel` clients, each with its connection open, fetch the scene once to
// warm up, then `workload.runs` times `workload.fetches` images.
absl::StatusOr<Measurement> Measure(int parallel, const Workload& workload,
                                    const ClientFactory& make_client) {
  std::vector<std::unique_ptr<Client>> clients;
  for (int i = 0; i < parallel; ++i) {
    IBR_ASSIGN_OR_RETURN(std::unique_ptr<Client> client, make_client());
    clients.push_back(std::move(client));
  }
  IBR_RETURN_IF_ERROR(MeasureOnce(clients, workload.images, workload.images).status());  // warm-up
  std::vector<double> rates, firsts;
  for (int run = 0; run < workload.runs; ++run) {
    IBR_ASSIGN_OR_RETURN(Measurement m, MeasureOnce(clients, workload.fetches, workload.images));
    rates.push_back(m.mb_per_s);
    firsts.push_back(m.first_image_ms);
  }
  return Measurement{Median(rates), Median(firsts)};
}

// The servers of the benchmark, as child processes.
class Servers {
 public:
  explicit Servers(fs::path dir) : dir_(std::move(dir)) {}

  absl::Status StartTracker() {
    IBR_ASSIGN_OR_RETURN(int port, Start("tracker", {"tracker", "--listen", "127.0.0.1:0"}));
    tracker_ = absl::StrCat("127.0.0.1:", port);
    return absl::OkStatus();
  }
  // Returns the peer's address.
  absl::StatusOr<std::string> StartPeer(const std::string& id, const fs::path& scene, bool origin,
                                        int chunk_kib) {
    std::vector<std::string> args = {"peer",    "--tracker",    tracker_,
                                     "--scene", scene.string(), "--peer-id",
                                     id,        "--chunk-kib",  absl::StrCat(chunk_kib)};
    if (origin) args.push_back("--origin");
    IBR_ASSIGN_OR_RETURN(int port, Start(id, args));
    return absl::StrCat("127.0.0.1:", port);
  }
  void Stop(const std::string& name) { children_.erase(name); }
  const std::string& tracker() const { return tracker_; }

 private:
  absl::StatusOr<int> Start(const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), fs::read_symlink("/proc/self/exe").string());
    children_.erase(name);
    IBR_ASSIGN_OR_RETURN(ServerProcess server, StartServerProcess(args, dir_, name, 20));
    children_[name] = std::move(server.process);
    return server.port;
  }

  fs::path dir_;
  std::string tracker_;
  std::map<std::string, std::unique_ptr<ChildProcess>> children_;
};

// nginx on a loopback port, serving `root`, with the settings a static file
// server would use (sendfile, keep-alive, no access log).
absl::StatusOr<std::unique_ptr<ChildProcess>> StartNginx(const std::string& binary,
                                                         const fs::path& dir, const fs::path& root,
                                                         int port) {
  if (!fs::exists(binary)) {
    return absl::NotFoundError(absl::StrCat("nginx not found at ", binary,
                                            " (tools/install-deps.sh installs nginx-light)"));
  }
  for (const char* sub : {"tmp/body", "tmp/proxy", "tmp/fastcgi", "tmp/uwsgi", "tmp/scgi"}) {
    fs::create_directories(dir / sub);
  }
  const std::string d = dir.string();
  const std::string conf = absl::StrFormat(
      R"(%sworker_processes 2;
daemon off;
pid %s/nginx.pid;
error_log %s/error.log warn;
events { worker_connections 1024; }
http {
  access_log off;
  sendfile on;
  tcp_nopush on;
  tcp_nodelay on;
  keepalive_requests 1000000;
  keepalive_timeout 300s;
  default_type application/octet-stream;
  client_body_temp_path %s/tmp/body;
  proxy_temp_path %s/tmp/proxy;
  fastcgi_temp_path %s/tmp/fastcgi;
  uwsgi_temp_path %s/tmp/uwsgi;
  scgi_temp_path %s/tmp/scgi;
  server {
    listen 127.0.0.1:%d;
    root %s;
  }
}
)",
      geteuid() == 0 ? "user root;\n" : "", d, d, d, d, d, d, d, port, root.string());
  IBR_RETURN_IF_ERROR(WriteFileAtomic(dir / "nginx.conf", conf));
  auto nginx = std::make_unique<ChildProcess>(
      std::vector<std::string>{binary, "-p", d, "-c", (dir / "nginx.conf").string()},
      dir / "nginx.log");
  for (int i = 0; i < 250; ++i) {
    const int fd = Connect(port);
    if (fd >= 0) {
      close(fd);
      return nginx;
    }
    if (!nginx->running()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::string log = nginx->log();
  auto error_log = ReadFile(dir / "error.log");
  if (error_log.ok()) log += *error_log;
  return absl::UnavailableError(absl::StrCat("nginx did not start on port ", port, ": ", log));
}

// The benchmark's scene: the corridor's references as a scene directory, the
// same split over the swarm's peers, and what the clients fetch of it.
struct BenchScene {
  int width = 0, height = 0;  // of the images, pixels
  fs::path dir;               // the whole scene: the origin's, and nginx's root
  fs::path shards;            // shard-0 ... shard-<kSwarmPeers - 1>
  SceneManifest manifest;
  std::string id;
  std::vector<BenchImage> images;
  uint64_t bytes = 0;  // of all images
};

constexpr int kSwarmPeers = 4;                         // besides the origin
constexpr int kSwarmReplication = 2;                   // shard peers holding each image
constexpr int kSwarmFetchers = 8;                      // GrpcFetchers taking the whole scene
constexpr std::array<int, 3> kParallels = {1, 4, 16};  // parallel fetches against nginx

absl::StatusOr<BenchScene> MakeBenchScene(const fs::path& work, bool quick) {
  std::cerr << "bench transport: building the corridor scene\n";
  SynthOptions synth;
  synth.preset = "corridor";
  synth.width = quick ? 160 : 640;
  synth.height = quick ? 120 : 480;
  synth.supersample = 1;
  synth.out = work / "scene";
  IBR_RETURN_IF_ERROR(WriteSynthScene(synth).status());
  ShardOptions shard;
  shard.scene = synth.out;
  shard.peers = kSwarmPeers;
  shard.replication = kSwarmReplication;
  shard.out = work / "shards";
  IBR_RETURN_IF_ERROR(WriteShards(shard).status());

  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(synth.out));
  BenchScene bench;
  bench.width = synth.width;
  bench.height = synth.height;
  bench.dir = synth.out;
  bench.shards = shard.out;
  bench.manifest = scene.manifest;
  bench.id = SceneIdOf(scene.manifest);
  for (const ReferenceImage& image : bench.manifest.images) {
    bench.images.push_back({image.id.value(), image.name, image.byte_size});
    bench.bytes += image.byte_size;
  }
  return bench;
}

// Whole passes over the scene, about 100 MB per timed run (4 MB when quick).
Workload WorkloadOf(const BenchScene& scene, bool quick, int runs) {
  Workload workload;
  workload.images = static_cast<int>(scene.images.size());
  workload.fetches = std::max(
      workload.images, static_cast<int>(workload.images * ((quick ? 4e6 : 100e6) / scene.bytes)));
  workload.runs = quick ? 1 : runs;
  return workload;
}

ClientFactory GrpcClients(const std::string& address, const BenchScene& scene) {
  return [&scene, address]() -> absl::StatusOr<std::unique_ptr<Client>> {
    auto client = std::make_unique<GrpcClient>(address, scene.id, scene.images);
    if (!client->Connected()) return absl::UnavailableError("cannot connect to " + address);
    return std::unique_ptr<Client>(std::move(client));
  };
}

ClientFactory HttpClients(int port, const BenchScene& scene) {
  return [&scene, port]() -> absl::StatusOr<std::unique_ptr<Client>> {
    auto client = std::make_unique<HttpClient>(port, scene.images);
    if (!client->Connected()) return absl::UnavailableError("cannot connect to nginx");
    return std::unique_ptr<Client>(std::move(client));
  };
}

// One row of chunks.csv.
struct ChunkResult {
  int chunk_kib = 0;
  int parallel = 0;
  Measurement measurement;
};

// The peer's chunk size, swept at 1 and 4 streams, one peer per size.
absl::StatusOr<std::vector<ChunkResult>> MeasureChunkSizes(Servers& servers,
                                                           const BenchScene& scene,
                                                           const std::vector<int>& chunk_sizes,
                                                           const Workload& workload) {
  std::vector<ChunkResult> results;
  for (int chunk_kib : chunk_sizes) {
    IBR_ASSIGN_OR_RETURN(std::string address,
                         servers.StartPeer("sweep", scene.dir, false, chunk_kib));
    for (int parallel : {1, 4}) {
      std::cerr << absl::StrFormat("bench transport: ibr chunk %d KiB, %d parallel\n", chunk_kib,
                                   parallel);
      IBR_ASSIGN_OR_RETURN(Measurement m, Measure(parallel, workload, GrpcClients(address, scene)));
      results.push_back({chunk_kib, parallel, m});
    }
    servers.Stop("sweep");
  }
  return results;
}

// `system`'s clients at each of kParallels; by parallel fetches.
absl::StatusOr<ByParallel> MeasureParallels(const std::string& system, const Workload& workload,
                                            const ClientFactory& make_client) {
  ByParallel results;
  for (int parallel : kParallels) {
    std::cerr << absl::StrFormat("bench transport: %s, %d parallel\n", system, parallel);
    IBR_ASSIGN_OR_RETURN(results[parallel], Measure(parallel, workload, make_client));
  }
  return results;
}

// nginx serving the scene's images, measured like the peer, then stopped.
absl::StatusOr<ByParallel> MeasureNginx(const std::string& binary, const fs::path& dir,
                                        const BenchScene& scene, const Workload& workload) {
  const int port = FreePort();
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<ChildProcess> nginx,
                       StartNginx(binary, dir, scene.dir / kImagesDirName, port));
  IBR_ASSIGN_OR_RETURN(ByParallel results,
                       MeasureParallels("nginx", workload, HttpClients(port, scene)));
  nginx->Signal(SIGTERM);
  nginx->Wait(5);
  return results;
}

// The shard peers of the swarm, one per shard of the scene.
absl::Status StartSwarmPeers(Servers& servers, const BenchScene& scene) {
  for (int k = 0; k < kSwarmPeers; ++k) {
    IBR_RETURN_IF_ERROR(servers
                            .StartPeer(absl::StrCat("peer-", k),
                                       scene.shards / absl::StrCat("shard-", k), false,
                                       kShippedChunkKib)
                            .status());
  }
  return absl::OkStatus();
}

struct SwarmResult {
  int rounds = 0;      // times each fetcher took the whole scene
  double seconds = 0;  // for all of them
  uint64_t total_bytes = 0;
  double origin_share = 0;  // of total_bytes, served by the origin
};

// The swarm: the origin and kSwarmPeers shard peers (already serving),
// kSwarmFetchers fetchers (the viewer's GrpcFetcher, SHA-256 included) each
// taking the whole scene `rounds` times in parallel.
absl::StatusOr<SwarmResult> MeasureSwarm(const std::string& tracker, const BenchScene& scene,
                                         int rounds) {
  std::cerr << absl::StrFormat("bench transport: swarm of 1 origin, %d peers, %d fetchers\n",
                               kSwarmPeers, kSwarmFetchers);
  std::vector<std::unique_ptr<GrpcFetcher>> fetchers;
  for (int f = 0; f < kSwarmFetchers; ++f) {
    GrpcFetcherOptions fo;
    fo.tracker = tracker;
    fo.manifest = scene.manifest;
    IBR_ASSIGN_OR_RETURN(std::unique_ptr<GrpcFetcher> fetcher, GrpcFetcher::Create(fo));
    fetchers.push_back(std::move(fetcher));
  }
  std::vector<int> all(scene.images.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  std::vector<std::thread> threads;
  std::atomic<int> failures{0};
  const Clock::time_point start = Clock::now();
  for (auto& fetcher : fetchers) {
    threads.emplace_back([&, f = fetcher.get()] {
      for (int round = 0; round < rounds; ++round) {
        for (const auto& result : f->FetchAll(all)) failures += !result.ok();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  SwarmResult result;
  result.rounds = rounds;
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (failures > 0) {
    return absl::InternalError(absl::StrCat("swarm: ", failures.load(), " failed fetches"));
  }
  uint64_t origin_bytes = 0;
  for (const auto& fetcher : fetchers) {
    for (const SourceStats& s : fetcher->stats().sources) {
      result.total_bytes += s.bytes;
      if (s.origin) origin_bytes += s.bytes;
    }
  }
  result.origin_share =
      result.total_bytes == 0 ? 0 : static_cast<double>(origin_bytes) / result.total_bytes;
  return result;
}

// Fake holders announced for every image (the security issue's attack 2):
// ports that accept TCP and never answer, and closed ports.
constexpr int kBlackHoles = 8;
constexpr int kClosedPorts = 2;

// A loopback socket bound to a free port: listening (the kernel accepts
// connections into its backlog, no byte is ever answered) or not (connects
// are refused while it holds the port).
class FakeHolder {
 public:
  explicit FakeHolder(bool listening) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address));
    if (listening) listen(fd_, 1024);
    socklen_t length = sizeof(address);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
  }
  ~FakeHolder() { close(fd_); }
  FakeHolder(const FakeHolder&) = delete;
  FakeHolder& operator=(const FakeHolder&) = delete;
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }

 private:
  int fd_;
  int port_ = 0;
};

struct FakesResult {
  int runs = 0;
  double seconds_without = 0;  // median of fresh fetchers taking the whole scene
  double seconds_with = 0;     // the same with the fakes announced
  int failed_without = 0;      // images not delivered, over all runs
  int failed_with = 0;
  int requests_with = 0;  // Fetch streams, over all runs
};

// One fresh GrpcFetcher (as `ibr fetch` makes) taking the whole scene; its
// seconds, and the images it failed and the streams it opened added up.
absl::StatusOr<double> FetchSceneOnce(const std::string& tracker, const BenchScene& scene,
                                      int& failed, int& requests) {
  GrpcFetcherOptions fo;
  fo.tracker = tracker;
  fo.manifest = scene.manifest;
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<GrpcFetcher> fetcher, GrpcFetcher::Create(fo));
  std::vector<int> all(scene.images.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const Clock::time_point start = Clock::now();
  for (const auto& result : fetcher->FetchAll(all)) failed += !result.ok();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  requests += fetcher->stats().requests;
  return seconds;
}

// Announces each fake as a holder of every image (a lease the tracker keeps
// for its TTL: called before each run).
absl::Status AnnounceFakes(v1::Tracker::Stub& tracker, const BenchScene& scene,
                           const std::vector<std::unique_ptr<FakeHolder>>& fakes) {
  for (size_t i = 0; i < fakes.size(); ++i) {
    v1::AnnounceRequest request;
    request.set_scene_id(scene.id);
    request.set_peer_id(absl::StrCat("fake-", i));
    request.set_address(fakes[i]->address());
    request.set_role(v1::ROLE_PEER);
    for (const BenchImage& image : scene.images) request.add_held_image_ids(image.id);
    v1::AnnounceResponse response;
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    IBR_RETURN_IF_ERROR(
        Annotate(FromGrpc(tracker.Announce(&context, request, &response)), "Announce fake"));
  }
  return absl::OkStatus();
}

// The swarm's honest holders (already serving) and `runs` fresh fetchers
// taking the whole scene one after the other; then the same with the fakes
// announced. Runs alternate (without, with) so that a noisy neighbour hits both.
absl::StatusOr<FakesResult> MeasureFakes(const std::string& tracker, const BenchScene& scene,
                                         int runs) {
  std::cerr << absl::StrFormat(
      "bench transport: whole-scene fetches with and without %d fake holders\n",
      kBlackHoles + kClosedPorts);
  std::vector<std::unique_ptr<FakeHolder>> fakes;
  for (int i = 0; i < kBlackHoles + kClosedPorts; ++i) {
    fakes.push_back(std::make_unique<FakeHolder>(/*listening=*/i < kBlackHoles));
  }
  std::unique_ptr<v1::Tracker::Stub> stub = v1::Tracker::NewStub(MakeChannel(tracker));
  FakesResult result;
  result.runs = runs;
  int unused_requests = 0;
  IBR_RETURN_IF_ERROR(
      FetchSceneOnce(tracker, scene, result.failed_without, unused_requests).status());  // warm-up
  result.failed_without = 0;
  std::vector<double> without, with;
  for (int run = 0; run < runs; ++run) {
    // Without: the fakes' leases are dropped (Leave) before, announced again after.
    for (size_t i = 0; i < fakes.size(); ++i) {
      v1::LeaveRequest leave;
      leave.set_scene_id(scene.id);
      leave.set_peer_id(absl::StrCat("fake-", i));
      v1::LeaveResponse response;
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
      IBR_RETURN_IF_ERROR(FromGrpc(stub->Leave(&context, leave, &response)));
    }
    IBR_ASSIGN_OR_RETURN(double s,
                         FetchSceneOnce(tracker, scene, result.failed_without, unused_requests));
    without.push_back(s);
    IBR_RETURN_IF_ERROR(AnnounceFakes(*stub, scene, fakes));
    IBR_ASSIGN_OR_RETURN(s,
                         FetchSceneOnce(tracker, scene, result.failed_with, result.requests_with));
    with.push_back(s);
  }
  result.seconds_without = Median(without);
  result.seconds_with = Median(with);
  return result;
}

// Everything the benchmark measured, for its report.
struct TransportResults {
  Workload workload;
  std::vector<ChunkResult> chunks;
  ByParallel ibr, nginx;  // by parallel fetches
  SwarmResult swarm;
  FakesResult fakes;
};

std::string TransportCsv(const TransportResults& results) {
  std::string csv = "system,parallel,mb_per_s,first_image_ms\n";
  for (const auto& [system, by_parallel] :
       {std::pair{"ibr", &results.ibr}, std::pair{"nginx", &results.nginx}}) {
    for (const auto& [parallel, m] : *by_parallel) {
      absl::StrAppendFormat(&csv, "%s,%d,%.1f,%.3f\n", system, parallel, m.mb_per_s,
                            m.first_image_ms);
    }
  }
  return csv;
}

std::string ChunksCsv(const TransportResults& results) {
  std::string csv = "chunk_kib,parallel,mb_per_s,first_image_ms\n";
  for (const ChunkResult& chunk : results.chunks) {
    absl::StrAppendFormat(&csv, "%d,%d,%.1f,%.3f\n", chunk.chunk_kib, chunk.parallel,
                          chunk.measurement.mb_per_s, chunk.measurement.first_image_ms);
  }
  return csv;
}

std::string FakesCsv(const TransportResults& results) {
  const FakesResult& f = results.fakes;
  return absl::StrFormat("fakes,runs,median_s,failed_images\n0,%d,%.4f,%d\n%d,%d,%.4f,%d\n", f.runs,
                         f.seconds_without, f.failed_without, kBlackHoles + kClosedPorts, f.runs,
                         f.seconds_with, f.failed_with);
}

std::string SwarmCsv(const TransportResults& results) {
  return absl::StrFormat("sources,fetchers,origin_share\n%d,%d,%.4f\n", kSwarmPeers + 1,
                         kSwarmFetchers, results.swarm.origin_share);
}

// The summary: the targets of the P2P issue, measured.
std::string SummaryMarkdown(const BenchScene& scene, const TransportResults& results) {
  const Workload& workload = results.workload;
  const int n = workload.images;
  std::string md = "# Transport benchmark\n\n";
  absl::StrAppendFormat(&md,
                        "Scene: corridor %dx%d, %d images, %.2f MB; %d fetches (%.0f MB) per timed "
                        "run, median of %d runs after a warm-up; %u cores. Loopback; both "
                        "clients receive every byte into memory, neither hashes.\n\n",
                        scene.width, scene.height, n, scene.bytes / 1e6, workload.fetches,
                        workload.fetches * (scene.bytes / 1e6) / n, workload.runs,
                        std::thread::hardware_concurrency());
  md +=
      "| parallel | ibr MB/s | nginx MB/s | ibr / nginx | ibr first image ms | nginx first "
      "image ms |\n";
  md += "|---:|---:|---:|---:|---:|---:|\n";
  for (int parallel : kParallels) {
    const Measurement& a = results.ibr.at(parallel);
    const Measurement& b = results.nginx.at(parallel);
    absl::StrAppendFormat(&md, "| %d | %.0f | %.0f | %.0f%% | %.2f | %.2f |\n", parallel,
                          a.mb_per_s, b.mb_per_s, 100 * a.mb_per_s / b.mb_per_s, a.first_image_ms,
                          b.first_image_ms);
  }
  for (int parallel : {1, 4}) {
    const double ratio = results.ibr.at(parallel).mb_per_s / results.nginx.at(parallel).mb_per_s;
    absl::StrAppendFormat(&md, "\nTarget, ibr at least 60%% of nginx at %d parallel: %.0f%%, %s.",
                          parallel, 100 * ratio, ratio >= 0.6 ? "met" : "NOT met");
  }
  md +=
      "\n\n## Chunk size (ibr peer --chunk-kib)\n\n"
      "| chunk KiB | parallel | MB/s | first image ms |\n|---:|---:|---:|---:|\n";
  for (const ChunkResult& chunk : results.chunks) {
    absl::StrAppendFormat(&md, "| %d | %d | %.1f | %.3f |\n", chunk.chunk_kib, chunk.parallel,
                          chunk.measurement.mb_per_s, chunk.measurement.first_image_ms);
  }
  const SwarmResult& swarm = results.swarm;
  absl::StrAppendFormat(&md,
                        "\n## Swarm\n\n1 origin + %d peers (each image on %d), %d fetchers "
                        "(GrpcFetcher, SHA-256 checked) taking the whole scene %d times each in "
                        "%.2f s: the origin served %.1f%% of %.1f MB. Target at most 25%%: %s.\n",
                        kSwarmPeers, kSwarmReplication, kSwarmFetchers, swarm.rounds, swarm.seconds,
                        100 * swarm.origin_share, swarm.total_bytes / 1e6,
                        swarm.origin_share <= 0.25 ? "met" : "NOT met");
  const FakesResult& fakes = results.fakes;
  const double ratio = fakes.seconds_with / std::max(1e-9, fakes.seconds_without);
  absl::StrAppendFormat(
      &md,
      "\n## Fake holders\n\nA fresh fetcher (as `ibr fetch`) taking the whole scene from the "
      "swarm above, median of %d runs: %.3f s without fakes, %.3f s with %d fake holders of "
      "every image announced (%d ports that accept TCP and never answer, %d closed ports): "
      "%.2fx; images failed %d without, %d with; %.1f streams per image with the fakes. "
      "Target at most 2x and none failed: %s.\n",
      fakes.runs, fakes.seconds_without, fakes.seconds_with, kBlackHoles + kClosedPorts,
      kBlackHoles, kClosedPorts, ratio, fakes.failed_without, fakes.failed_with,
      static_cast<double>(fakes.requests_with) /
          std::max<size_t>(1, fakes.runs * scene.images.size()),
      ratio <= 2 && fakes.failed_with == 0 ? "met" : "NOT met");
  return md;
}

// transport.csv, chunks.csv, swarm.csv and summary.md in `out`; the summary on stdout.
absl::Status WriteResults(const fs::path& out, const BenchScene& scene,
                          const TransportResults& results) {
  const std::string md = SummaryMarkdown(scene, results);
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "transport.csv", TransportCsv(results)));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "chunks.csv", ChunksCsv(results)));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "swarm.csv", SwarmCsv(results)));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "fakes.csv", FakesCsv(results)));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "summary.md", md));
  std::cout << md << "\nwrote transport.csv, swarm.csv, chunks.csv, fakes.csv, summary.md\n";
  return absl::OkStatus();
}

// `out`, and an empty `out/work` for the scene, the shards and the servers' files.
absl::StatusOr<fs::path> MakeWorkDir(const fs::path& out) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return absl::InternalError(absl::StrCat(out.string(), ": ", ec.message()));
  // Absolute: nginx resolves its configuration's path against its prefix (-p),
  // so a relative --out named the file twice.
  const fs::path work = fs::absolute(out / "work", ec);
  if (ec) return absl::InternalError(absl::StrCat(out.string(), ": ", ec.message()));
  fs::remove_all(work);
  fs::create_directories(work);
  return work;
}

}  // namespace

absl::Status RunTransportBench(const TransportBenchOptions& options) {
  if (options.runs < 1) return absl::InvalidArgumentError("--runs must be >= 1");
  IBR_ASSIGN_OR_RETURN(const fs::path work, MakeWorkDir(options.out));
  IBR_ASSIGN_OR_RETURN(const BenchScene scene, MakeBenchScene(work, options.quick));
  TransportResults results;
  results.workload = WorkloadOf(scene, options.quick, options.runs);
  const Workload& workload = results.workload;

  Servers servers(work);
  IBR_RETURN_IF_ERROR(servers.StartTracker());
  const std::vector<int> chunk_sizes = options.quick ? std::vector<int>{kShippedChunkKib}
                                                     : std::vector<int>{64, 128, 256, 512, 1024};
  IBR_ASSIGN_OR_RETURN(results.chunks, MeasureChunkSizes(servers, scene, chunk_sizes, workload));

  // ibr (the shipped chunk size) against nginx, same files, same client work.
  // The origin stays up for the swarm.
  IBR_ASSIGN_OR_RETURN(const std::string origin,
                       servers.StartPeer("origin", scene.dir, true, kShippedChunkKib));
  IBR_ASSIGN_OR_RETURN(results.ibr, MeasureParallels("ibr", workload, GrpcClients(origin, scene)));
  IBR_ASSIGN_OR_RETURN(results.nginx, MeasureNginx(options.nginx, work / "nginx", scene, workload));

  IBR_RETURN_IF_ERROR(StartSwarmPeers(servers, scene));
  IBR_ASSIGN_OR_RETURN(results.swarm,
                       MeasureSwarm(servers.tracker(), scene, options.quick ? 1 : 3));
  IBR_ASSIGN_OR_RETURN(results.fakes,
                       MeasureFakes(servers.tracker(), scene, options.quick ? 1 : options.runs));
  return WriteResults(options.out, scene, results);
}

}  // namespace ibr
