#include "bench/tracker_bench.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "bench/bench_scene.h"
#include "bench/plot.h"
#include "bench/report.h"
#include "common/fs.h"
#include "common/process.h"
#include "common/status.h"
#include "ibr/v1/tracker.grpc.pb.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"
#include "scene/scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

constexpr int kHolders = 4;  // leases besides the one Announce renews

// ghz: --ghz, else on PATH, /usr/local/bin, ~/go/bin (where `go install` puts it).
absl::StatusOr<std::string> FindGhz(const std::string& given) {
  if (!given.empty()) {
    if (access(given.c_str(), X_OK) == 0) return given;
    return absl::NotFoundError(absl::StrCat("--ghz ", given, ": not an executable"));
  }
  std::vector<fs::path> places;
  if (const char* path = std::getenv("PATH")) {
    for (absl::string_view dir : absl::StrSplit(path, ':', absl::SkipEmpty())) {
      places.push_back(fs::path(std::string(dir)) / "ghz");
    }
  }
  places.push_back("/usr/local/bin/ghz");
  if (const char* home = std::getenv("HOME")) places.push_back(fs::path(home) / "go/bin/ghz");
  for (const fs::path& place : places) {
    if (access(place.c_str(), X_OK) == 0) return place.string();
  }
  return absl::NotFoundError(
      "ghz not found (on PATH, /usr/local/bin or ~/go/bin): tools/install-ghz.sh installs it "
      "with `go install`, or pass --ghz");
}

// `taskset -c CPU` where this machine has a second core and taskset: the
// tracker on core 0, ghz on core 1, so that they do not take each other's.
std::vector<std::string> PinTo(int cpu) {
  if (std::thread::hardware_concurrency() < 2 || access("/usr/bin/taskset", X_OK) != 0) return {};
  return {"/usr/bin/taskset", "-c", absl::StrCat(cpu)};
}

struct Row {
  std::string store;
  int trackers = 1;
  std::string rpc;
  int concurrency = 0;
  double rps = 0;
  double p50_ms = 0;
  double p99_ms = 0;
  int64_t errors = 0;  // calls that did not end OK
  int64_t calls = 0;
  // CPU time per call (user + system) of the trackers and of ghz: which side
  // a rate is bound by.
  double tracker_cpu_us = 0;
  double client_cpu_us = 0;
};

// The CPU seconds (user + system) process `pid` has used, from /proc/PID/stat
// (readable until the process is reaped); 0 when it is not there.
double CpuSeconds(int pid) {
  const absl::StatusOr<std::string> text = ReadFile(absl::StrCat("/proc/", pid, "/stat"));
  if (!text.ok()) return 0;
  // The fields after the command's ")": state (field 3) first; utime and stime are 14 and 15.
  const size_t close = text->rfind(')');
  if (close == std::string::npos) return 0;
  const std::vector<std::string> fields =
      absl::StrSplit(text->substr(close + 2), ' ', absl::SkipEmpty());
  double utime = 0, stime = 0;
  if (fields.size() < 13 || !absl::SimpleAtod(fields[11], &utime) ||
      !absl::SimpleAtod(fields[12], &stime)) {
    return 0;
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Waits (up to `timeout_s`) for `pid` to exit without reaping it, so that
// its CPU time can still be read.
void AwaitExit(int pid, double timeout_s) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < give_up) {
    const absl::StatusOr<std::string> text = ReadFile(absl::StrCat("/proc/", pid, "/stat"));
    const size_t close = text.ok() ? text->rfind(')') : std::string::npos;
    if (close == std::string::npos || text->substr(close + 2, 1) == "Z") return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// The figures of a ghz --format json report.
absl::StatusOr<Row> ParseGhzReport(const fs::path& path, Row row) {
  IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  const nlohmann::json report = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (report.is_discarded() || !report.contains("rps")) {
    return absl::DataLossError(absl::StrCat(path.string(), ": not a ghz JSON report"));
  }
  row.rps = report["rps"].get<double>();
  const nlohmann::json latencies = report.value("latencyDistribution", nlohmann::json::array());
  for (const nlohmann::json& bucket : latencies) {
    const int percentage = bucket.value("percentage", 0);
    const double ms = bucket.value("latency", 0.0) / 1e6;  // Go durations: ns
    if (percentage == 50) row.p50_ms = ms;
    if (percentage == 99) row.p99_ms = ms;
  }
  const nlohmann::json codes = report.value("statusCodeDistribution", nlohmann::json::object());
  // ghz -z ends the calls in flight when its time is up (Canceled, or
  // Unavailable "transport is closing"): the harness's, not the tracker's.
  int64_t cut = codes.value("Canceled", int64_t{0});
  const nlohmann::json errors = report.value("errorDistribution", nlohmann::json::object());
  for (const auto& [message, count] : errors.items()) {
    if (absl::StrContains(message, "transport is closing")) cut += count.get<int64_t>();
  }
  row.calls = report.value("count", int64_t{0});
  row.errors = row.calls - codes.value("OK", int64_t{0}) - cut;
  return row;
}

// redis-server on a unix socket in `dir`, no persistence, on the servers'
// core; NOT_FOUND where it is not installed.
absl::StatusOr<std::unique_ptr<ChildProcess>> StartRedis(const fs::path& dir,
                                                         const fs::path& logs) {
  const char* binary = "/usr/bin/redis-server";
  if (access(binary, X_OK) != 0) {
    return absl::NotFoundError("redis-server is not installed (tools/install-deps.sh)");
  }
  std::vector<std::string> args = PinTo(0);
  args.insert(args.end(), {binary, "--port", "0", "--unixsocket", (dir / "redis.sock").string(),
                           "--save", "", "--appendonly", "no", "--dir", dir.string()});
  auto redis = std::make_unique<ChildProcess>(args, logs / "redis.log");
  for (int i = 0; i < 200 && !fs::is_socket(dir / "redis.sock"); ++i) {
    if (!redis->running()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  if (!fs::is_socket(dir / "redis.sock")) {
    return absl::UnavailableError("redis-server did not start: " + redis->log());
  }
  return redis;
}

class Bench {
 public:
  Bench(TrackerBenchOptions options, std::string ghz, fs::path logs)
      : options_(std::move(options)), ghz_(std::move(ghz)), logs_(std::move(logs)) {}

  // The scene every row publishes and announces: the corridor's manifest
  // (16 images); its pixels are not needed.
  absl::Status MakeScene(const fs::path& work) {
    BenchSceneOptions options;
    options.width = 64;
    options.height = 48;
    options.out = work / "scene";
    IBR_ASSIGN_OR_RETURN(const BenchScene scene, WriteBenchScene(options));
    manifest_ = ManifestToProto(scene.manifest);
    scene_id_ = scene.id;
    for (const ReferenceImage& image : scene.manifest.images) ids_.push_back(image.id.value());
    return absl::OkStatus();
  }

  // One tracker on `store`; the scene published and kHolders leases holding
  // every image (again, for a second tracker on the same Redis: a no-op).
  absl::StatusOr<std::string> StartTracker(const std::string& name,
                                           const std::string& store = "memory") {
    std::vector<std::string> args = PinTo(0);
    args.insert(args.end(),
                {fs::read_symlink("/proc/self/exe").string(), "tracker", "--listen", "127.0.0.1:0",
                 "--announces-per-second", "1e9", "--lease-ttl-ms", "600000", "--store", store});
    IBR_ASSIGN_OR_RETURN(ServerProcess server, StartServerProcess(args, logs_, name, 20));
    trackers_.push_back(std::move(server.process));
    const std::string address = absl::StrCat("127.0.0.1:", server.port);
    auto stub = v1::Tracker::NewStub(MakeChannel(address));
    {
      v1::PublishSceneRequest request;
      *request.mutable_manifest() = manifest_;
      v1::PublishSceneResponse response;
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
      IBR_RETURN_IF_ERROR(
          Annotate(FromGrpc(stub->PublishScene(&context, request, &response)), "PublishScene"));
    }
    for (int k = 0; k < kHolders; ++k) {
      v1::AnnounceRequest request = AnnounceRequestOf(absl::StrCat("holder-", k));
      v1::AnnounceResponse response;
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
      IBR_RETURN_IF_ERROR(
          Annotate(FromGrpc(stub->Announce(&context, request, &response)), "Announce"));
    }
    return address;
  }

  // One ghz per tracker in `addresses` at once, the concurrency split between
  // them, for `rpc`: a short warm-up, then the timed run. Calls per second
  // add up; the latencies are the slowest tracker's.
  absl::StatusOr<Row> Measure(const std::vector<std::string>& addresses, Row row) {
    std::string data;
    if (row.rpc == "Announce") {
      data = absl::StrFormat(
          R"({"scene_id":"%s","peer_id":"bench","address":"127.0.0.1:9","role":"ROLE_PEER",)"
          R"("held_image_ids":[%s]})",
          scene_id_, absl::StrJoin(ids_, ","));
    } else {
      data = absl::StrFormat(R"({"scene_id":"%s","image_ids":[%s]})", scene_id_,
                             absl::StrJoin(ids_, ","));
    }
    const std::string name = absl::StrCat(row.store, "-", row.trackers, "-", row.rpc);
    const int n = static_cast<int>(addresses.size());
    const std::vector<std::string> bound =
        options_.quick ? std::vector<std::string>{"-n", absl::StrCat(3000 / n)}
                       : std::vector<std::string>{"-z", absl::StrCat(options_.seconds, "s")};
    std::vector<std::unique_ptr<ChildProcess>> warmups, runs;
    for (int i = 0; i < n; ++i) {
      warmups.push_back(StartGhz(addresses[i], row.rpc, data, absl::StrCat(name, "-warmup-", i),
                                 {"-n", absl::StrCat(2000 / n)}, n));
    }
    for (int i = 0; i < n; ++i) {
      IBR_RETURN_IF_ERROR(Finished(*warmups[i], row.rpc));
    }
    for (int i = 0; i < n; ++i) {
      runs.push_back(StartGhz(addresses[i], row.rpc, data, absl::StrCat(name, "-", i), bound, n));
    }
    const auto trackers_cpu = [&] {
      double total = 0;
      for (const auto& tracker : trackers_) total += CpuSeconds(tracker->pid());
      return total;
    };
    const double trackers_before = trackers_cpu();
    double client_cpu = 0;
    for (int i = 0; i < n; ++i) {
      AwaitExit(runs[i]->pid(), options_.seconds + 120);
      client_cpu += CpuSeconds(runs[i]->pid());
    }
    const double trackers_used = trackers_cpu() - trackers_before;
    row.concurrency = options_.concurrency;
    Row total = row;
    for (int i = 0; i < n; ++i) {
      IBR_RETURN_IF_ERROR(Finished(*runs[i], row.rpc));
      IBR_ASSIGN_OR_RETURN(Row one,
                           ParseGhzReport(logs_ / absl::StrCat(name, "-", i, ".json"), row));
      total.rps += one.rps;
      total.p50_ms = std::max(total.p50_ms, one.p50_ms);
      total.p99_ms = std::max(total.p99_ms, one.p99_ms);
      total.errors += one.errors;
      total.calls += one.calls;
    }
    if (total.calls > 0) {
      total.tracker_cpu_us = 1e6 * trackers_used / static_cast<double>(total.calls);
      total.client_cpu_us = 1e6 * client_cpu / static_cast<double>(total.calls);
    }
    return total;
  }

 private:
  v1::AnnounceRequest AnnounceRequestOf(const std::string& peer_id) const {
    v1::AnnounceRequest request;
    request.set_scene_id(scene_id_);
    request.set_peer_id(peer_id);
    request.set_address("127.0.0.1:9");
    request.set_role(v1::ROLE_PEER);
    for (uint32_t id : ids_) request.add_held_image_ids(id);
    return request;
  }

  // Starts ghz, bounded by `bound`, with 1/`share` of the concurrency and
  // connections; its report goes to logs/NAME.json.
  std::unique_ptr<ChildProcess> StartGhz(const std::string& address, const std::string& rpc,
                                         const std::string& data, const std::string& name,
                                         const std::vector<std::string>& bound, int share) const {
    std::vector<std::string> args = PinTo(1);
    args.insert(args.end(),
                {ghz_, "--insecure", "--call", "ibr.v1.Tracker." + rpc, "-d", data, "-c",
                 absl::StrCat(std::max(1, options_.concurrency / share)), "--connections",
                 absl::StrCat(std::max(1, options_.connections / share)), "--format", "json", "-o",
                 (logs_ / (name + ".json")).string()});
    args.insert(args.end(), bound.begin(), bound.end());
    args.push_back(address);
    return std::make_unique<ChildProcess>(args, logs_ / (name + ".log"));
  }
  // Waits for a ghz run, with a deadline.
  absl::Status Finished(ChildProcess& ghz, const std::string& rpc) const {
    const int code = ghz.Wait(options_.seconds + 120);
    if (code == 0) return absl::OkStatus();
    return absl::InternalError(absl::StrCat(
        "ghz ", rpc, code < 0 ? ": still running past its deadline" : " failed", ": ", ghz.log()));
  }

  TrackerBenchOptions options_;
  std::string ghz_;
  fs::path logs_;
  v1::SceneManifest manifest_;
  std::string scene_id_;
  std::vector<uint32_t> ids_;
  std::vector<std::unique_ptr<ChildProcess>> trackers_;
};

std::string Csv(const std::vector<Row>& rows) {
  Table table({"store", "trackers", "rpc", "concurrency", "rps", "p50_ms", "p99_ms", "errors",
               "tracker_cpu_us", "client_cpu_us"});
  for (const Row& r : rows) {
    table.AddRow({r.store, absl::StrCat(r.trackers), r.rpc, absl::StrCat(r.concurrency),
                  absl::StrFormat("%.1f", r.rps), absl::StrFormat("%.3f", r.p50_ms),
                  absl::StrFormat("%.3f", r.p99_ms), absl::StrCat(r.errors),
                  absl::StrFormat("%.1f", r.tracker_cpu_us),
                  absl::StrFormat("%.1f", r.client_cpu_us)});
  }
  return table.Csv();
}

// The rows as summary.md shows them.
std::string RowsMarkdown(const std::vector<Row>& rows) {
  const Table::Align l = Table::Align::kLeft, r = Table::Align::kRight;
  Table table({"store", "trackers", "rpc", "calls/s", "p50 ms", "p99 ms", "errors",
               "tracker CPU us/call", "ghz CPU us/call"},
              {l, r, l, r, r, r, r, r, r});
  for (const Row& row : rows) {
    table.AddRow({row.store, absl::StrCat(row.trackers), row.rpc, absl::StrFormat("%.0f", row.rps),
                  absl::StrFormat("%.2f", row.p50_ms), absl::StrFormat("%.2f", row.p99_ms),
                  absl::StrCat(row.errors), absl::StrFormat("%.1f", row.tracker_cpu_us),
                  absl::StrFormat("%.1f", row.client_cpu_us)});
  }
  return table.Markdown();
}

std::string Summary(const TrackerBenchOptions& options, const std::vector<Row>& rows, bool pinned) {
  std::string md = absl::StrFormat(
      "# ibr bench tracker\n\n"
      "ghz against `ibr tracker` on loopback (dev mode, no TLS), in memory and on one Redis "
      "(redis-server on a unix socket), %d concurrent calls over %d "
      "connections, %s per row after a warm-up of 2000 calls; %s. Announce renews one lease "
      "holding the 16 images of a published scene; Locate asks for those 16 images, each held "
      "by %d leases.\n\n",
      options.concurrency, options.connections,
      options.quick ? std::string("3000 calls") : absl::StrFormat("%g s", options.seconds),
      pinned ? "the servers pinned to core 0 and ghz to core 1 (taskset)"
             : "tracker and ghz unpinned (one core, or no taskset)",
      kHolders + 1);
  md += RowsMarkdown(rows);
  if (options.quick) {
    md += "\n--quick: a smoke test; its rates are not measurements.\n";
    return md;
  }
  const auto find = [&](const std::string& store, int trackers) -> const Row* {
    for (const Row& r : rows) {
      if (r.store == store && r.trackers == trackers && r.rpc == "Announce") return &r;
    }
    return nullptr;
  };
  const auto verdict = [](bool met) { return met ? "met" : "NOT met"; };
  md += "\nTargets (Announce):\n";
  if (const Row* memory = find("memory", 1)) {
    absl::StrAppendFormat(
        &md, "- in memory >= 50000 calls/s with p99 < 5 ms: %.0f/s, p99 %.2f ms, %s.\n",
        memory->rps, memory->p99_ms, verdict(memory->rps >= 50000 && memory->p99_ms < 5));
    if (const Row* redis = find("redis", 1)) {
      absl::StrAppendFormat(&md, "- Redis >= 40%% of in memory: %.0f%%, %s.\n",
                            100 * redis->rps / memory->rps,
                            verdict(redis->rps >= 0.4 * memory->rps));
      if (const Row* two = find("redis", 2)) {
        absl::StrAppendFormat(&md, "- two trackers on one Redis >= 1.6x one: %.2fx, %s.\n",
                              two->rps / redis->rps, verdict(two->rps >= 1.6 * redis->rps));
      }
    }
  }
  md +=
      "\nThe servers (trackers and Redis) share one core and ghz has the other: two trackers "
      "on one Redis can add only what the Redis and the core leave.\n";
  return md;
}

// ---- Failover: a viewer through the loss of one of two trackers --------------

struct Failover {
  double steady_ideal = 0;    // share of frames with the ideal texture set, both trackers up
  double failover_ideal = 0;  // the same walk, the first tracker killed a third of the way in
  int frames = 0;
  double kill_at_s = 0;
  bool failed_over = false;  // the viewer's log says a call went to the second tracker
};

// The ideal_set_share of an `ibr view` summary.json: the buffer's measure.
absl::StatusOr<double> IdealShareOf(const fs::path& summary) {
  IBR_ASSIGN_OR_RETURN(std::string text, ReadFile(summary));
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.contains("ideal_set_share")) {
    return absl::DataLossError(absl::StrCat(summary.string(), ": no ideal_set_share"));
  }
  return json["ideal_set_share"].get<double>();
}

// Two trackers on one Redis, an origin and two shard peers given both, and
// `ibr view --tracker A,B` flying the seed walk at 10 frames per second twice:
// once with both trackers up, once with the first SIGKILLed a third of the way
// in. Dev mode on loopback; the trackers ask for an announce every 500 ms.
absl::StatusOr<Failover> MeasureFailover(const std::string& store, const fs::path& work,
                                         const fs::path& logs, bool quick) {
  std::cerr << "bench tracker: failover, two trackers on one Redis and a viewer\n";
  const std::string ibr = fs::read_symlink("/proc/self/exe").string();
  BenchSceneOptions options;
  options.out = work / "failover-scene";
  options.shards = work / "failover-shards";
  options.shard_peers = 2;
  IBR_ASSIGN_OR_RETURN(const BenchScene scene, WriteBenchScene(options));
  const std::string& scene_id = scene.id;  // its name is the rows' scene's too

  std::vector<std::unique_ptr<ChildProcess>> trackers, peers;
  std::vector<std::string> addresses;
  for (int i = 0; i < 2; ++i) {
    IBR_ASSIGN_OR_RETURN(
        ServerProcess server,
        StartServerProcess({ibr, "tracker", "--listen", "127.0.0.1:0", "--store", store,
                            "--announce-interval-ms", "500", "--lease-ttl-ms", "2000"},
                           logs, absl::StrCat("failover-tracker-", i), 20));
    trackers.push_back(std::move(server.process));
    addresses.push_back(absl::StrCat("127.0.0.1:", server.port));
  }
  const std::string list = absl::StrJoin(addresses, ",");
  const auto start_peer = [&](const std::string& id, const fs::path& scene,
                              std::vector<std::string> extra) -> absl::Status {
    std::vector<std::string> args = {ibr,        "peer",         "--tracker", list,
                                     "--scene",  scene.string(), "--peer-id", id,
                                     "--listen", "127.0.0.1:0"};
    args.insert(args.end(), extra.begin(), extra.end());
    IBR_ASSIGN_OR_RETURN(ServerProcess server,
                         StartServerProcess(args, logs, "failover-" + id, 20));
    peers.push_back(std::move(server.process));
    return absl::OkStatus();
  };
  IBR_RETURN_IF_ERROR(start_peer("origin", scene.dir, {"--origin"}));
  for (int k = 0; k < options.shard_peers; ++k) {
    IBR_RETURN_IF_ERROR(
        start_peer(absl::StrCat("peer-", k), scene.shards / absl::StrCat("shard-", k), {}));
  }

  Failover result;
  result.frames = quick ? 30 : 100;
  result.kill_at_s = result.frames / 10.0 / 3;
  const auto fly = [&](const std::string& name, bool kill) -> absl::StatusOr<double> {
    const fs::path out = work / name;
    ChildProcess viewer(
        {ibr, "view", "--tracker", list, "--scene-id", scene_id, "--walk", "seed", "--frames",
         absl::StrCat(result.frames), "--fps", "10", "--width", "160", "--out", out.string()},
        logs / (name + ".log"));
    if (kill) {
      std::this_thread::sleep_for(std::chrono::duration<double>(result.kill_at_s));
      trackers.front()->Signal(SIGKILL);
    }
    const int code = viewer.Wait(120);
    if (kill) result.failed_over = absl::StrContains(viewer.log(), "did not answer; using");
    if (code != 0) {
      return absl::InternalError(absl::StrCat(
          "ibr view (", name, ") ", code < 0 ? "did not end" : "failed", ": ", viewer.log()));
    }
    return IdealShareOf(out / "summary.json");
  };
  IBR_ASSIGN_OR_RETURN(result.steady_ideal, fly("failover-view-steady", false));
  IBR_ASSIGN_OR_RETURN(result.failover_ideal, fly("failover-view-killed", true));
  return result;
}

// Calls per second per rpc, a bar per store and number of trackers.
BarChart RpsChart(const std::vector<Row>& rows) {
  BarChart chart;
  chart.title = "ibr tracker under ghz";
  chart.y_label = "calls per second";
  chart.categories = {"Announce", "Locate"};
  // Short names: the legend's column is narrow.
  const auto series_of = [](const Row& r) {
    return r.trackers == 1 ? r.store : absl::StrCat(r.store, " x", r.trackers);
  };
  for (const Row& r : rows) {
    const std::string series = series_of(r);
    if (std::find(chart.series.begin(), chart.series.end(), series) == chart.series.end()) {
      chart.series.push_back(series);
    }
  }
  chart.values.assign(chart.categories.size(), std::vector<double>(chart.series.size(), 0));
  for (const Row& r : rows) {
    const size_t c = r.rpc == "Announce" ? 0 : 1;
    const size_t s =
        std::find(chart.series.begin(), chart.series.end(), series_of(r)) - chart.series.begin();
    chart.values[c][s] = r.rps;
  }
  return chart;
}

// The failover's paragraph of summary.md, its target met or not.
std::string FailoverMarkdown(const Failover& failover, bool quick) {
  const double drop = 100 * (failover.steady_ideal - failover.failover_ideal);
  const char* verdict = quick ? "--quick: not a measurement"
                        : !failover.failed_over
                            ? "not measured: the viewer asked no tracker after the kill"
                        : drop <= 2 ? "met"
                                    : "NOT met";
  return absl::StrFormat(
      "\nFailover: `ibr view --tracker A,B` (two trackers on one Redis, an origin and 2 shard "
      "peers given both) flies the seed walk of %d frames at 10 frames/s twice; the second "
      "time the first tracker is SIGKILLed %.1f s in%s. Frames with the ideal texture set: "
      "%.1f%% with both up, %.1f%% through the loss: %+.1f points (target: a drop of at most "
      "2), %s.\n",
      failover.frames, failover.kill_at_s,
      failover.failed_over ? " (the viewer's log shows its calls going to the second)" : "",
      100 * failover.steady_ideal, 100 * failover.failover_ideal, -drop + 0.0, verdict);
}

std::string FailoverCsv(const Failover& failover) {
  Table csv({"frames", "kill_at_s", "steady_ideal_share", "failover_ideal_share", "failed_over"});
  csv.AddRow({absl::StrCat(failover.frames), absl::StrFormat("%.2f", failover.kill_at_s),
              absl::StrFormat("%.4f", failover.steady_ideal),
              absl::StrFormat("%.4f", failover.failover_ideal),
              absl::StrCat(static_cast<int>(failover.failed_over))});
  return csv.Csv();
}

}  // namespace

absl::Status RunTrackerBench(const TrackerBenchOptions& options) {
  if (options.concurrency < 1 || options.connections < 1) {
    return absl::InvalidArgumentError("--concurrency and --connections must be >= 1");
  }
  if (!(options.seconds > 0 && options.seconds <= 600)) {
    return absl::InvalidArgumentError("--seconds must be in (0, 600]");
  }
  IBR_ASSIGN_OR_RETURN(const std::string ghz, FindGhz(options.ghz));
  const fs::path out = fs::absolute(options.out);
  IBR_RETURN_IF_ERROR(CreateDirectories(out / "logs"));
  Bench bench(options, ghz, out / "logs");
  IBR_RETURN_IF_ERROR(bench.MakeScene(out / "work"));

  std::vector<Row> rows;
  const auto measure = [&](const std::vector<std::string>& trackers,
                           const std::string& store) -> absl::Status {
    for (const char* rpc : {"Announce", "Locate"}) {
      std::cerr << absl::StrFormat("bench tracker: %s, %d tracker(s), %s\n", store, trackers.size(),
                                   rpc);
      Row row{.store = store, .trackers = static_cast<int>(trackers.size()), .rpc = rpc};
      IBR_ASSIGN_OR_RETURN(row, bench.Measure(trackers, row));
      rows.push_back(row);
    }
    return absl::OkStatus();
  };
  IBR_ASSIGN_OR_RETURN(const std::string memory, bench.StartTracker("tracker-memory"));
  IBR_RETURN_IF_ERROR(measure({memory}, "memory"));
  std::string redis_note;
  std::optional<Failover> failover;
  absl::StatusOr<std::unique_ptr<ChildProcess>> redis = StartRedis(out / "work", out / "logs");
  if (redis.ok()) {
    const std::string store = "unix://" + (out / "work" / "redis.sock").string();
    IBR_ASSIGN_OR_RETURN(const std::string first, bench.StartTracker("tracker-redis-0", store));
    IBR_RETURN_IF_ERROR(measure({first}, "redis"));
    IBR_ASSIGN_OR_RETURN(const std::string second, bench.StartTracker("tracker-redis-1", store));
    IBR_RETURN_IF_ERROR(measure({first, second}, "redis"));
    // On a database of its own: the rows' scene and leases stay out of it.
    IBR_ASSIGN_OR_RETURN(failover,
                         MeasureFailover(store, out / "work", out / "logs", options.quick));
  } else {
    redis_note = std::string(redis.status().message());
    std::cerr << "bench tracker: no Redis rows: " << redis_note << "\n";
  }

  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "tracker.csv", Csv(rows)));
  IBR_RETURN_IF_ERROR(WriteBarChart(out / "tracker.png", RpsChart(rows)));
  std::string md = Summary(options, rows, !PinTo(0).empty());
  if (failover) {
    md += FailoverMarkdown(*failover, options.quick);
    IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "failover.csv", FailoverCsv(*failover)));
  }
  if (!redis_note.empty()) md += "\nNo Redis rows: " + redis_note + "\n";
  IBR_RETURN_IF_ERROR(WriteFileAtomic(out / "summary.md", md));
  std::error_code ignored;
  fs::remove_all(out / "work", ignored);
  std::cout << md;
  return absl::OkStatus();
}

}  // namespace ibr
