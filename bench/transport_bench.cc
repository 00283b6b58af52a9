#include "bench/transport_bench.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/bench_scene.h"
#include "bench/report.h"
#include "bench/transport_clients.h"
#include "common/fs.h"
#include "common/process.h"
#include "common/stats.h"
#include "common/status.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "peer/grpc_fetcher.h"
#include "proto/rpc.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kShippedChunkKib = 256;  // `ibr peer --chunk-kib` default

// Measurements by the number of parallel fetches.
using ByParallel = std::map<int, Measurement>;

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

// The benchmark's scene: the corridor as a scene directory (the origin's,
// and nginx's root), split over the swarm's peers, and what the clients
// fetch of it.
struct TransportScene : BenchScene {
  std::vector<BenchImage> images;
  uint64_t bytes = 0;  // of all images
};

constexpr int kSwarmPeers = 4;                         // besides the origin
constexpr int kSwarmReplication = 2;                   // shard peers holding each image
constexpr int kSwarmFetchers = 8;                      // GrpcFetchers taking the whole scene
constexpr std::array<int, 3> kParallels = {1, 4, 16};  // parallel fetches against nginx

absl::StatusOr<TransportScene> MakeTransportScene(const fs::path& work, bool quick) {
  std::cerr << "bench transport: building the corridor scene\n";
  TransportScene scene;
  IBR_ASSIGN_OR_RETURN(static_cast<BenchScene&>(scene),
                       WriteBenchScene(SwarmSceneOptions(work, quick ? 160 : 640, quick ? 120 : 480,
                                                         kSwarmPeers, kSwarmReplication)));
  for (const ReferenceImage& image : scene.manifest.images) {
    scene.images.push_back({image.id.value(), image.name, image.byte_size});
    scene.bytes += image.byte_size;
  }
  return scene;
}

// Whole passes over the scene, about 100 MB per timed run (4 MB when quick).
Workload WorkloadOf(const TransportScene& scene, bool quick, int runs) {
  Workload workload;
  workload.images = static_cast<int>(scene.images.size());
  workload.fetches = std::max(
      workload.images, static_cast<int>(workload.images * ((quick ? 4e6 : 100e6) / scene.bytes)));
  workload.runs = quick ? 1 : runs;
  return workload;
}

ClientFactory GrpcClients(const std::string& address, const TransportScene& scene) {
  return [&scene, address]() -> absl::StatusOr<std::unique_ptr<Client>> {
    auto client = std::make_unique<GrpcClient>(address, scene.id, scene.images);
    if (!client->Connected()) return absl::UnavailableError("cannot connect to " + address);
    return std::unique_ptr<Client>(std::move(client));
  };
}

ClientFactory HttpClients(int port, const TransportScene& scene) {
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
                                                           const TransportScene& scene,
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
                                        const TransportScene& scene, const Workload& workload) {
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
absl::Status StartSwarmPeers(Servers& servers, const TransportScene& scene) {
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
absl::StatusOr<SwarmResult> MeasureSwarm(const std::string& tracker, const TransportScene& scene,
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

// Fake holders announced for every image: ports that accept TCP and never
// answer, and closed ports.
constexpr int kBlackHoles = 8;
constexpr int kClosedPorts = 2;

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
absl::StatusOr<double> FetchSceneOnce(const std::string& tracker, const TransportScene& scene,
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
absl::Status AnnounceFakes(v1::Tracker::Stub& tracker, const TransportScene& scene,
                           const std::vector<std::unique_ptr<LoopbackSocket>>& fakes) {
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
absl::StatusOr<FakesResult> MeasureFakes(const std::string& tracker, const TransportScene& scene,
                                         int runs) {
  std::cerr << absl::StrFormat(
      "bench transport: whole-scene fetches with and without %d fake holders\n",
      kBlackHoles + kClosedPorts);
  std::vector<std::unique_ptr<LoopbackSocket>> fakes;
  for (int i = 0; i < kBlackHoles + kClosedPorts; ++i) {
    fakes.push_back(std::make_unique<LoopbackSocket>(/*listening=*/i < kBlackHoles));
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

// A measurement's two columns, as the CSV files write them.
std::vector<std::string> MeasurementCells(const Measurement& m) {
  return {absl::StrFormat("%.1f", m.mb_per_s), absl::StrFormat("%.3f", m.first_image_ms)};
}

std::string TransportCsv(const TransportResults& results) {
  Table table({"system", "parallel", "mb_per_s", "first_image_ms"});
  for (const auto& [system, by_parallel] :
       {std::pair{"ibr", &results.ibr}, std::pair{"nginx", &results.nginx}}) {
    for (const auto& [parallel, m] : *by_parallel) {
      std::vector<std::string> row = {system, absl::StrCat(parallel)};
      for (std::string& cell : MeasurementCells(m)) row.push_back(std::move(cell));
      table.AddRow(row);
    }
  }
  return table.Csv();
}

// The chunk sizes' rows, for chunks.csv and the summary's table.
Table ChunksTable(const TransportResults& results, const std::vector<std::string>& header,
                  std::vector<Table::Align> align) {
  Table table(header, std::move(align));
  for (const ChunkResult& chunk : results.chunks) {
    std::vector<std::string> row = {absl::StrCat(chunk.chunk_kib), absl::StrCat(chunk.parallel)};
    for (std::string& cell : MeasurementCells(chunk.measurement)) row.push_back(std::move(cell));
    table.AddRow(row);
  }
  return table;
}

std::string FakesCsv(const TransportResults& results) {
  const FakesResult& f = results.fakes;
  Table table({"fakes", "runs", "median_s", "failed_images"});
  table.AddRow({"0", absl::StrCat(f.runs), absl::StrFormat("%.4f", f.seconds_without),
                absl::StrCat(f.failed_without)});
  table.AddRow({absl::StrCat(kBlackHoles + kClosedPorts), absl::StrCat(f.runs),
                absl::StrFormat("%.4f", f.seconds_with), absl::StrCat(f.failed_with)});
  return table.Csv();
}

std::string SwarmCsv(const TransportResults& results) {
  Table table({"sources", "fetchers", "origin_share"});
  table.AddRow({absl::StrCat(kSwarmPeers + 1), absl::StrCat(kSwarmFetchers),
                absl::StrFormat("%.4f", results.swarm.origin_share)});
  return table.Csv();
}

// The summary: the transport's targets, each met or not.
std::string SummaryMarkdown(const TransportScene& scene, const TransportResults& results) {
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
  const Table::Align kRight = Table::Align::kRight;
  Table parallels({"parallel", "ibr MB/s", "nginx MB/s", "ibr / nginx", "ibr first image ms",
                   "nginx first image ms"},
                  std::vector<Table::Align>(6, kRight));
  for (int parallel : kParallels) {
    const Measurement& a = results.ibr.at(parallel);
    const Measurement& b = results.nginx.at(parallel);
    parallels.AddRow({absl::StrCat(parallel), absl::StrFormat("%.0f", a.mb_per_s),
                      absl::StrFormat("%.0f", b.mb_per_s),
                      absl::StrFormat("%.0f%%", 100 * a.mb_per_s / b.mb_per_s),
                      absl::StrFormat("%.2f", a.first_image_ms),
                      absl::StrFormat("%.2f", b.first_image_ms)});
  }
  md += parallels.Markdown();
  for (int parallel : {1, 4}) {
    const double ratio = results.ibr.at(parallel).mb_per_s / results.nginx.at(parallel).mb_per_s;
    absl::StrAppendFormat(&md, "\nTarget, ibr at least 60%% of nginx at %d parallel: %.0f%%, %s.",
                          parallel, 100 * ratio, ratio >= 0.6 ? "met" : "NOT met");
  }
  md += "\n\n## Chunk size (ibr peer --chunk-kib)\n\n" +
        ChunksTable(results, {"chunk KiB", "parallel", "MB/s", "first image ms"},
                    std::vector<Table::Align>(4, kRight))
            .Markdown();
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
absl::Status WriteResults(const fs::path& out, const TransportScene& scene,
                          const TransportResults& results) {
  const std::string md = SummaryMarkdown(scene, results);
  const std::string chunks =
      ChunksTable(results, {"chunk_kib", "parallel", "mb_per_s", "first_image_ms"}, {}).Csv();
  IBR_RETURN_IF_ERROR(WriteReportFiles(out, {{"transport.csv", TransportCsv(results)},
                                             {"chunks.csv", chunks},
                                             {"swarm.csv", SwarmCsv(results)},
                                             {"fakes.csv", FakesCsv(results)},
                                             {"summary.md", md}}));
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
  IBR_ASSIGN_OR_RETURN(const TransportScene scene, MakeTransportScene(work, options.quick));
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
