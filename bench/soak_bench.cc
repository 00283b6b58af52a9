#include "bench/soak_bench.h"

#include <glog/logging.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "bench/bench_scene.h"
#include "bench/report.h"
#include "bench/soak_adversary.h"
#include "common/fs.h"
#include "common/identity.h"
#include "common/process.h"
#include "common/progress.h"
#include "common/stats.h"
#include "common/status.h"
#include "peer/grpc_fetcher.h"
#include "proto/rpc.h"
#include "proto/rpc_server.h"
#include "scene/scene.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kShardPeers = 4;  // besides the origin; each image on 2 of them
constexpr int kSteadyPeer = 0;  // never killed: its RSS is measured
constexpr int kCorruptPeer = kShardPeers - 1;
constexpr double kDropShare = 0.1;     // of every server's Fetch streams
constexpr double kCorruptShare = 0.5;  // of the corrupting peer's images
constexpr int kViewers = 2;            // `ibr view` clients at any time
constexpr int kFetchers = 2;           // in-process fetchers at any time
constexpr int kViewerFrames = 40;

std::string PeerName(int k) { return absl::StrCat("peer-", k); }

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// VmRSS of a process in KiB; 0 if it is gone.
int64_t RssKib(int pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) != 0) continue;
    absl::string_view value = absl::StripSuffix(absl::StripAsciiWhitespace(line.substr(6)), "kB");
    int64_t kib = 0;
    return absl::SimpleAtoi(absl::StripAsciiWhitespace(value), &kib) ? kib : 0;
  }
  return 0;
}

// What went wrong, for summary.md; guarded by Report::mutex.
struct Report {
  std::mutex mutex;
  std::vector<std::string> crashes;   // a process that ended without being told to
  std::vector<std::string> problems;  // everything else that failed
  void Crash(std::string what) {
    std::lock_guard lock(mutex);
    std::cerr << "bench soak: CRASH: " << what << "\n";
    crashes.push_back(std::move(what));
  }
  void Problem(std::string what) {
    std::lock_guard lock(mutex);
    std::cerr << "bench soak: " << what << "\n";
    if (problems.size() < 20) problems.push_back(std::move(what));
  }
};

// The end of a log, for a crash report.
std::string Tail(const std::string& log) {
  constexpr size_t kTail = 400;
  return std::string(
      absl::StripAsciiWhitespace(log.size() > kTail ? log.substr(log.size() - kTail) : log));
}

// The swarm's servers as child processes, each with its identity (--tls).
class Swarm {
 public:
  Swarm(fs::path ids, fs::path logs, fs::path scene, fs::path shards, std::string ibr)
      : ids_(std::move(ids)),
        logs_(std::move(logs)),
        scene_(std::move(scene)),
        shards_(std::move(shards)),
        ibr_(std::move(ibr)) {}

  absl::Status StartTracker() {
    IBR_ASSIGN_OR_RETURN(ServerProcess server,
                         Start("tracker", "tracker",
                               {"tracker", "--listen", "127.0.0.1:0", "--announce-interval-ms",
                                "300", "--lease-ttl-ms", "1500"}));
    tracker_ = absl::StrCat("127.0.0.1:", server.port);
    tracker_process_ = std::move(server.process);
    return absl::OkStatus();
  }
  absl::Status StartOrigin() {
    IBR_ASSIGN_OR_RETURN(ServerProcess server,
                         Start("origin", "origin", PeerArgs("origin", scene_, 0, {"--origin"})));
    origin_address_ = absl::StrCat("127.0.0.1:", server.port);
    origin_ = std::move(server.process);
    return absl::OkStatus();
  }
  // Shard peer k, as incarnation `life` (its log file).
  absl::Status StartPeer(int k, int life) {
    std::vector<std::string> extra;
    if (k == kCorruptPeer) extra = {"--fault-corrupt", absl::StrCat(kCorruptShare)};
    IBR_ASSIGN_OR_RETURN(ServerProcess server,
                         Start(PeerName(k), absl::StrCat(PeerName(k), ".", life),
                               PeerArgs(PeerName(k), shards_ / absl::StrCat("shard-", k),
                                        100 * (k + 1) + life, extra)));
    peer_addresses_[k] = absl::StrCat("127.0.0.1:", server.port);
    peers_[k] = std::move(server.process);
    return absl::OkStatus();
  }
  const std::string& origin_address() const { return origin_address_; }
  // Where shard peer k listened last.
  const std::string& peer_address(int k) const { return peer_addresses_[k]; }
  ChildProcess* peer(int k) { return peers_[k].get(); }
  void StopPeer(int k) { peers_[k].reset(); }  // SIGKILL
  ChildProcess& tracker_process() { return *tracker_process_; }
  ChildProcess& origin() { return *origin_; }
  const std::string& tracker() const { return tracker_; }

  // `ibr view` as a viewer identity: a walk of kViewerFrames frames.
  std::unique_ptr<ChildProcess> StartViewer(int run, uint64_t seed, const fs::path& out) const {
    return std::make_unique<ChildProcess>(std::vector<std::string>{ibr_,
                                                                   "--tls",
                                                                   (ids_ / "viewer").string(),
                                                                   "view",
                                                                   "--tracker",
                                                                   tracker_,
                                                                   "--scene-name",
                                                                   "corridor",
                                                                   "--walk",
                                                                   "walk",
                                                                   "--seed",
                                                                   absl::StrCat(seed),
                                                                   "--frames",
                                                                   absl::StrCat(kViewerFrames),
                                                                   "--width",
                                                                   "96",
                                                                   "--fps",
                                                                   "0",
                                                                   "--out",
                                                                   out.string()},
                                          logs_ / absl::StrCat("view-", run, ".log"));
  }

 private:
  std::vector<std::string> PeerArgs(const std::string& id, const fs::path& scene, int fault_seed,
                                    const std::vector<std::string>& extra) const {
    std::vector<std::string> args = {"peer",
                                     "--tracker",
                                     tracker_,
                                     "--scene",
                                     scene.string(),
                                     "--peer-id",
                                     id,
                                     "--fault-drop",
                                     absl::StrCat(kDropShare),
                                     "--fault-seed",
                                     absl::StrCat(fault_seed)};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  absl::StatusOr<ServerProcess> Start(const std::string& identity, const std::string& log_name,
                                      std::vector<std::string> args) const {
    args.insert(args.begin(), {ibr_, "--tls", (ids_ / identity).string()});
    return StartServerProcess(args, logs_, log_name, 20);
  }

  fs::path ids_, logs_, scene_, shards_;
  std::string ibr_;
  std::string tracker_, origin_address_;
  std::unique_ptr<ChildProcess> tracker_process_, origin_;
  std::unique_ptr<ChildProcess> peers_[kShardPeers];
  std::string peer_addresses_[kShardPeers];
};

// Counters shared by the loops.
struct Counts {
  std::atomic<int64_t> fetcher_rounds{0};
  std::atomic<int64_t> images_delivered{0};  // handed over by a fetcher as verified
  std::atomic<int64_t> images_identical{0};  // of those, byte for byte the scene's file
  std::atomic<int64_t> depth_delivered{0};
  std::atomic<int64_t> depth_identical{0};
  std::atomic<int64_t> fetch_failed{0};      // images a fetcher gave up on
  std::atomic<int64_t> corrupt_rejected{0};  // images a fetcher caught by SHA-256
  std::atomic<int64_t> streams{0};
  std::atomic<int64_t> viewer_runs{0};
  std::atomic<int64_t> viewer_failures{0};  // exited with an error
  std::atomic<int64_t> frames{0};           // rendered, from the viewers' summary.json
  std::atomic<int64_t> viewer_fetch_failed{0};
  int64_t kills = 0;
  int64_t restart_failures = 0;
  // Seconds each whole-scene fetch took, of those that got every image.
  std::mutex mutex;
  std::vector<double> complete_fetch_s;
};

// The scene's files, to compare what a fetcher delivers against.
struct Originals {
  std::vector<std::string> images;  // by manifest index
  std::vector<std::string> depth;   // "" where the image has no map
};

absl::StatusOr<Originals> ReadOriginals(const fs::path& scene, const SceneManifest& manifest) {
  Originals originals;
  for (const ReferenceImage& image : manifest.images) {
    IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(scene / "images" / image.name));
    originals.images.push_back(std::move(bytes));
    std::string depth;
    if (image.depth) {
      IBR_ASSIGN_OR_RETURN(depth, ReadFile(scene / kDepthDirName / DepthMapName(image.id)));
    }
    originals.depth.push_back(std::move(depth));
  }
  return originals;
}

// A fetcher joins (a fresh GrpcFetcher, as `ibr fetch` makes), takes the
// whole scene, compares every delivered byte and leaves; again until the end.
void FetcherLoop(const std::string& tracker, const SceneManifest& manifest,
                 const Originals& originals, Clock::time_point end, Counts& counts,
                 Report& report) {
  std::vector<int> all(manifest.images.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  while (Clock::now() < end) {
    const Clock::time_point round_start = Clock::now();
    GrpcFetcherOptions options;
    options.tracker = tracker;
    options.manifest = manifest;
    absl::StatusOr<std::unique_ptr<GrpcFetcher>> fetcher = GrpcFetcher::Create(options);
    if (!fetcher.ok()) {
      report.Problem(absl::StrCat("fetcher: ", fetcher.status().ToString()));
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      continue;
    }
    const std::vector<absl::StatusOr<FetchedImage>> results = (*fetcher)->FetchAll(all);
    if (std::all_of(results.begin(), results.end(), [](const auto& r) { return r.ok(); })) {
      std::lock_guard lock(counts.mutex);
      counts.complete_fetch_s.push_back(Seconds(Clock::now() - round_start));
    }
    for (size_t i = 0; i < results.size(); ++i) {
      if (!results[i].ok()) {
        ++counts.fetch_failed;
        report.Problem(absl::StrCat("fetch of ", manifest.images[i].name, ": ",
                                    results[i].status().ToString()));
        continue;
      }
      ++counts.images_delivered;
      counts.images_identical += *results[i]->image == originals.images[i];
      if (results[i]->depth) {
        ++counts.depth_delivered;
        counts.depth_identical += *results[i]->depth == originals.depth[i];
      }
    }
    const FetcherStats stats = (*fetcher)->stats();
    for (const SourceStats& source : stats.sources) counts.corrupt_rejected += source.corrupt;
    counts.streams += stats.requests;
    ++counts.fetcher_rounds;
  }
}

int64_t JsonInt(const std::string& json, const std::string& key) {
  const size_t at = json.find(absl::StrCat("\"", key, "\": "));
  if (at == std::string::npos) return -1;
  int64_t value = -1;
  const size_t start = at + key.size() + 4;
  (void)absl::SimpleAtoi(json.substr(start, json.find_first_of(",\n}", start) - start), &value);
  return value;
}

// Viewers join, fly a walk of kViewerFrames frames and leave; the last one
// starts no later than `last_start`.
void ViewerLoop(const Swarm& swarm, int slot, const fs::path& work, uint64_t seed,
                Clock::time_point last_start, Counts& counts, Report& report) {
  for (int run = slot; Clock::now() < last_start; run += kViewers) {
    const fs::path out = work / absl::StrCat("view-", run);
    std::unique_ptr<ChildProcess> viewer = swarm.StartViewer(run, seed + run, out);
    const int code = viewer->Wait(300);
    ++counts.viewer_runs;
    if (code < 0) {
      report.Problem(absl::StrCat("viewer ", run, " still running after 300 s: killed"));
      ++counts.viewer_failures;
    } else if (code >= 128) {
      report.Crash(
          absl::StrCat("viewer ", run, " (signal ", code - 128, "): ", Tail(viewer->log())));
    } else if (code != 0) {
      ++counts.viewer_failures;
      report.Problem(absl::StrCat("viewer ", run, " exit ", code, ": ", Tail(viewer->log())));
    } else if (absl::StatusOr<std::string> summary = ReadFile(out / "summary.json"); summary.ok()) {
      counts.frames += std::max<int64_t>(0, JsonInt(*summary, "frames"));
      counts.viewer_fetch_failed += std::max<int64_t>(0, JsonInt(*summary, "failed"));
    } else {
      ++counts.viewer_failures;
      report.Problem(absl::StrCat("viewer ", run, ": ", summary.status().ToString()));
    }
    std::error_code ignored;
    fs::remove_all(out, ignored);
  }
}

// RSS samples of one long-lived process.
struct RssSeries {
  std::string process;
  int pid = 0;
  std::vector<std::pair<double, int64_t>> samples;  // (seconds since the start, KiB)
  // Medians of the samples in [from, to) seconds.
  int64_t MedianIn(double from, double to) const {
    std::vector<double> values;
    for (const auto& [t, kib] : samples) {
      if (t >= from && t < to && kib > 0) values.push_back(static_cast<double>(kib));
    }
    return values.empty() ? 0 : static_cast<int64_t>(Median(values));
  }
};

absl::Status MakeIdentities(const fs::path& ids) {
  std::vector<std::pair<std::string, SwarmRole>> names = {
      {"tracker", SwarmRole::kTracker}, {"origin", SwarmRole::kOrigin},
      {"viewer", SwarmRole::kViewer},   {"soak", SwarmRole::kViewer},
      {"mallory", SwarmRole::kPeer},    {"evil-origin", SwarmRole::kOrigin}};
  for (int k = 0; k < kShardPeers; ++k) names.emplace_back(PeerName(k), SwarmRole::kPeer);
  return IssueSwarmIdentities(ids, names);
}

absl::StatusOr<BenchScene> MakeScene(const fs::path& work, bool quick) {
  std::cerr << "bench soak: building the corridor scene, its depth maps and 4 shards\n";
  BenchSceneOptions options =
      SwarmSceneOptions(work, quick ? 160 : 320, quick ? 120 : 240, kShardPeers, 2);
  options.depth = true;
  return WriteBenchScene(options);
}

struct Results {
  double seconds = 0;
  double warmup_s = 0;
  Counts* counts = nullptr;
  Report* report = nullptr;
  std::vector<RssSeries> rss;
  const AdversaryTally* adversary = nullptr;  // null: no adversary ran
};

// The whole-scene fetches: how many got every image, and their times.
struct FetchFigures {
  double complete_share = 0;  // of the rounds
  double p50_s = 0, p99_s = 0;
};
FetchFigures FetchFiguresOf(Counts& c) {
  std::lock_guard lock(c.mutex);
  FetchFigures f;
  if (c.fetcher_rounds > 0) {
    f.complete_share = static_cast<double>(c.complete_fetch_s.size()) / c.fetcher_rounds;
  }
  if (!c.complete_fetch_s.empty()) {
    f.p50_s = Quantile(c.complete_fetch_s, 0.5);
    f.p99_s = Quantile(c.complete_fetch_s, 0.99);
  }
  return f;
}

// RSS figures of a series: after the start, at the end of the warm-up, at the end.
struct RssFigures {
  int64_t start = 0, warm = 0, end = 0;
  double growth = 0;  // end / warm - 1
};
RssFigures FiguresOf(const RssSeries& series, double seconds, double warmup_s) {
  const double window = std::max(2.0, 0.1 * seconds);
  RssFigures f;
  f.start = series.samples.empty() ? 0 : series.samples.front().second;
  f.warm = series.MedianIn(warmup_s, warmup_s + window);
  f.end = series.MedianIn(seconds - window, seconds + 1);
  f.growth = f.warm > 0 ? static_cast<double>(f.end) / f.warm - 1 : 0;
  return f;
}

constexpr double kRssGrowthGoal = 0.10;

std::string SummaryJson(const Results& r) {
  const Counts& c = *r.counts;
  const int64_t corrupt =
      (c.images_delivered - c.images_identical) + (c.depth_delivered - c.depth_identical);
  std::string json = "{\n";
  absl::StrAppendFormat(&json, "  \"seconds\": %.1f,\n  \"warmup_s\": %.1f,\n", r.seconds,
                        r.warmup_s);
  absl::StrAppendFormat(&json,
                        "  \"fetcher_rounds\": %d,\n  \"images_delivered\": %d,\n"
                        "  \"images_identical\": %d,\n  \"depth_delivered\": %d,\n"
                        "  \"depth_identical\": %d,\n  \"corrupt_delivered\": %d,\n"
                        "  \"corrupt_rejected\": %d,\n  \"fetch_failed\": %d,\n"
                        "  \"streams\": %d,\n",
                        c.fetcher_rounds.load(), c.images_delivered.load(),
                        c.images_identical.load(), c.depth_delivered.load(),
                        c.depth_identical.load(), corrupt, c.corrupt_rejected.load(),
                        c.fetch_failed.load(), c.streams.load());
  absl::StrAppendFormat(&json,
                        "  \"viewer_runs\": %d,\n  \"viewer_failures\": %d,\n"
                        "  \"frames_rendered\": %d,\n  \"viewer_fetch_failed\": %d,\n"
                        "  \"peer_kills\": %d,\n  \"restart_failures\": %d,\n"
                        "  \"crashes\": %d,\n",
                        c.viewer_runs.load(), c.viewer_failures.load(), c.frames.load(),
                        c.viewer_fetch_failed.load(), c.kills, c.restart_failures,
                        r.report->crashes.size());
  const FetchFigures fetches = FetchFiguresOf(*r.counts);
  absl::StrAppendFormat(&json,
                        "  \"complete_fetch_share\": %.4f,\n  \"complete_fetch_p50_s\": %.3f,\n"
                        "  \"complete_fetch_p99_s\": %.3f,\n",
                        fetches.complete_share, fetches.p50_s, fetches.p99_s);
  if (r.adversary != nullptr) {
    json += "  \"adversary\": [";
    bool first = true;
    for (const auto& [attack, a] : r.adversary->counts()) {
      absl::StrAppendFormat(&json,
                            "%s\n    {\"attack\": \"%s\", \"tries\": %d, \"as_expected\": %d}",
                            first ? "" : ",", attack, a.tries, a.expected);
      first = false;
    }
    json += "\n  ],\n";
  }
  json += "  \"rss_kib\": [";
  for (size_t i = 0; i < r.rss.size(); ++i) {
    const RssFigures f = FiguresOf(r.rss[i], r.seconds, r.warmup_s);
    absl::StrAppendFormat(&json,
                          "%s\n    {\"process\": \"%s\", \"start\": %d, \"warm\": %d, "
                          "\"end\": %d, \"growth\": %.4f}",
                          i ? "," : "", r.rss[i].process, f.start, f.warm, f.end, f.growth);
  }
  json += "\n  ]\n}\n";
  return json;
}

std::string SummaryMd(const Results& r) {
  const Counts& c = *r.counts;
  const int64_t corrupt =
      (c.images_delivered - c.images_identical) + (c.depth_delivered - c.depth_identical);
  std::string md = absl::StrFormat(
      "# ibr bench soak\n\n"
      "A swarm on loopback over mutual TLS for %.0f s: a tracker, an origin and %d shard "
      "peers (each image on 2), every server dropping %.0f%% of its Fetch streams mid-transfer "
      "and %s also serving %.0f%% of its images with a flipped byte; shard peers other than "
      "%s killed (SIGKILL) and restarted at random; %d `ibr view` clients at a time joining, "
      "flying a random walk of %d frames and leaving; %d fetchers in the bench process taking "
      "the whole scene again and again, each a fresh client, every image and depth map they "
      "deliver compared byte for byte with the scene's file.\n\n",
      r.seconds, kShardPeers, kDropShare * 100, PeerName(kCorruptPeer), kCorruptShare * 100,
      PeerName(kSteadyPeer), kViewers, kViewerFrames, kFetchers);
  const Table::Align l = Table::Align::kLeft, right = Table::Align::kRight;
  Table measures({"measure", "value"}, {l, right});
  const auto count = [&](const char* measure, int64_t value) {
    measures.AddRow({measure, absl::StrCat(value)});
  };
  const auto with_failed = [&](const char* measure, int64_t value, int64_t failed) {
    measures.AddRow({measure, absl::StrFormat("%d (%d)", value, failed)});
  };
  count("whole-scene fetches", c.fetcher_rounds.load());
  count("images delivered (all compared)", c.images_delivered.load());
  count("depth maps delivered (all compared)", c.depth_delivered.load());
  measures.AddRow({"**corrupt delivered**", absl::StrFormat("**%d**", corrupt)});
  count("corrupt images caught by SHA-256", c.corrupt_rejected.load());
  count("images given up on", c.fetch_failed.load());
  count("Fetch streams", c.streams.load());
  with_failed("viewer runs (failed)", c.viewer_runs.load(), c.viewer_failures.load());
  count("frames rendered", c.frames.load());
  with_failed("peer kills (restarts failed)", c.kills, c.restart_failures);
  measures.AddRow({"**crashes**", absl::StrFormat("**%zu**", r.report->crashes.size())});
  const FetchFigures fetches = FetchFiguresOf(*r.counts);
  measures.AddRow({"whole-scene fetches that got every image",
                   absl::StrFormat("%.1f%%", 100 * fetches.complete_share)});
  measures.AddRow(
      {"their time, p50 / p99", absl::StrFormat("%.3f s / %.3f s", fetches.p50_s, fetches.p99_s)});
  md += measures.Markdown() + "\n";
  if (r.adversary != nullptr) {
    md +=
        "The adversary (bench/soak_adversary.h), beside the churn, as the peer 'mallory' "
        "and the origin 'evil-origin' of the swarm's CA, each attack answered as the "
        "defence answers it or not:\n\n";
    Table attacks({"attack", "tries", "answered as the defence does", "last other answer"},
                  {l, right, right, l});
    for (const auto& [attack, a] : r.adversary->counts()) {
      attacks.AddRow({attack, absl::StrCat(a.tries), absl::StrCat(a.expected),
                      a.unexpected.empty() ? "-" : a.unexpected});
    }
    md += attacks.Markdown() + "\n";
  }
  absl::StrAppendFormat(&md,
                        "RSS (KiB; medians of the samples in the first 10%% of the run after "
                        "a warm-up of %.0f s, and in the last 10%%):\n\n",
                        r.warmup_s);
  Table rss({"process", "at start", "after warm-up", "at end", "growth"},
            {l, right, right, right, right});
  bool rss_ok = true;
  for (const RssSeries& series : r.rss) {
    const RssFigures f = FiguresOf(series, r.seconds, r.warmup_s);
    rss_ok = rss_ok && f.growth < kRssGrowthGoal;
    rss.AddRow({series.process, absl::StrCat(f.start), absl::StrCat(f.warm), absl::StrCat(f.end),
                absl::StrFormat("%+.1f%%", 100 * f.growth)});
  }
  md += rss.Markdown();
  const auto verdict = [](bool met) { return met ? "met" : "NOT met"; };
  absl::StrAppendFormat(&md,
                        "\nGoals: 0 corrupt images delivered: %s; 0 crashes: %s; RSS growth "
                        "after the warm-up under %.0f%% in every long-lived process: %s",
                        verdict(corrupt == 0), verdict(r.report->crashes.empty()),
                        100 * kRssGrowthGoal, verdict(rss_ok));
  if (r.adversary != nullptr) {
    absl::StrAppendFormat(&md, "; every attack answered as the defence does: %s",
                          verdict(r.adversary->unexpected() == 0));
  }
  md += ".\n";
  if (!r.report->crashes.empty()) {
    md += "\nCrashes:\n\n";
    for (const std::string& crash : r.report->crashes) md += "- " + crash + "\n";
  }
  if (!r.report->problems.empty()) {
    md += "\nOther failures (the first 20):\n\n";
    for (const std::string& problem : r.report->problems) md += "- " + problem + "\n";
  }
  return md;
}

std::string RssCsv(const std::vector<RssSeries>& rss) {
  Table table({"t_s", "process", "rss_kib"});
  for (const RssSeries& series : rss) {
    for (const auto& [t, kib] : series.samples) {
      table.AddRow({absl::StrFormat("%.1f", t), series.process, absl::StrCat(kib)});
    }
  }
  return table.Csv();
}

// The kills: every few seconds (2-4 s when quick, 4-10 s otherwise) one
// shard peer but the steady one, the corrupting one included, is SIGKILLed
// and started again 0.3-2 s later; a peer that exits without being killed
// is a crash.
class PeerKiller {
 public:
  PeerKiller(Swarm& swarm, uint64_t seed, bool quick, Clock::time_point start)
      : swarm_(swarm),
        random_(seed),
        kill_lo_(quick ? 2 : 4),
        kill_hi_(quick ? 4 : 10),
        next_kill_(start + Millis(Uniform(kill_lo_, kill_hi_))) {}

  void Tick(Counts& counts, Report& report) {
    for (int k = 0; k < kShardPeers; ++k) {
      if (k != dead_ && swarm_.peer(k) != nullptr && !swarm_.peer(k)->running()) {
        report.Crash(absl::StrCat(PeerName(k), " exited (", swarm_.peer(k)->Wait(0),
                                  ") without being killed: ", Tail(swarm_.peer(k)->log())));
        swarm_.StopPeer(k);
      }
    }
    if (dead_ >= 0 && Clock::now() >= restart_at_) {
      if (absl::Status status = swarm_.StartPeer(dead_, ++lives_[dead_]); !status.ok()) {
        ++counts.restart_failures;
        report.Problem(absl::StrCat("restart of ", PeerName(dead_), ": ", status.ToString()));
      }
      dead_ = -1;
    }
    if (dead_ < 0 && Clock::now() >= next_kill_) {
      dead_ = 1 + static_cast<int>(Uniform(0, kShardPeers - 1));
      if (swarm_.peer(dead_) != nullptr) {
        swarm_.StopPeer(dead_);
        ++counts.kills;
      }
      restart_at_ = Clock::now() + Millis(Uniform(0.3, 2));
      next_kill_ = Clock::now() + Millis(Uniform(kill_lo_, kill_hi_));
    }
  }

 private:
  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(random_);
  }
  static std::chrono::milliseconds Millis(double seconds) {
    return std::chrono::milliseconds(static_cast<int>(1000 * seconds));
  }

  Swarm& swarm_;
  std::mt19937_64 random_;
  const double kill_lo_, kill_hi_;
  Clock::time_point next_kill_;
  Clock::time_point restart_at_;
  int dead_ = -1;  // the shard peer now down, if any
  int lives_[kShardPeers] = {};
};

// The swarm of the soak started: the tracker, the origin and every shard peer.
absl::StatusOr<std::unique_ptr<Swarm>> StartSwarm(const fs::path& ids, const fs::path& logs,
                                                  const BenchScene& scene) {
  auto swarm = std::make_unique<Swarm>(ids, logs, scene.dir, scene.shards,
                                       fs::read_symlink("/proc/self/exe").string());
  IBR_RETURN_IF_ERROR(swarm->StartTracker());
  IBR_RETURN_IF_ERROR(swarm->StartOrigin());
  for (int k = 0; k < kShardPeers; ++k) IBR_RETURN_IF_ERROR(swarm->StartPeer(k, 0));
  return swarm;
}

// A crash for every long-lived server that is not running at the end.
void CheckSurvivors(Swarm& swarm, Report& report) {
  for (auto [name, process] :
       {std::pair<std::string, ChildProcess*>{"tracker", &swarm.tracker_process()},
        {"origin", &swarm.origin()},
        {PeerName(kSteadyPeer), swarm.peer(kSteadyPeer)}}) {
    if (process == nullptr || !process->running()) {
      report.Crash(absl::StrCat(name, " is not running at the end",
                                process ? ": " + Tail(process->log()) : ""));
    }
  }
}

// summary.json, summary.md and rss.csv in `out`; the summary on stdout. An
// error when a process crashed or a corrupt file was delivered.
absl::Status WriteSoakReport(const fs::path& out, const Results& results) {
  IBR_RETURN_IF_ERROR(WriteReportFiles(out, {{"summary.json", SummaryJson(results)},
                                             {"summary.md", SummaryMd(results)},
                                             {"rss.csv", RssCsv(results.rss)}}));
  std::cout << SummaryMd(results);
  const Counts& counts = *results.counts;
  const int64_t corrupt = (counts.images_delivered - counts.images_identical) +
                          (counts.depth_delivered - counts.depth_identical);
  const int64_t attacks = results.adversary != nullptr ? results.adversary->unexpected() : 0;
  if (!results.report->crashes.empty() || corrupt > 0 || attacks > 0) {
    return absl::InternalError(absl::StrFormat(
        "soak: %d crashes, %d corrupt files delivered, %d attacks answered otherwise than "
        "their defence (summary.md lists them)",
        results.report->crashes.size(), corrupt, attacks));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status RunSoakBench(const SoakBenchOptions& options) {
  if (!(options.minutes > 0 && options.minutes <= 24 * 60)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--minutes must be in (0, 1440], got ", options.minutes));
  }
  // The fetchers' RSS is measured as the servers' is, with the same malloc
  // arenas (the adversary's large requests are made from this process too).
  PrepareServingProcess();
  const double seconds = options.quick ? 20 : options.minutes * 60;
  const fs::path out = fs::absolute(options.out);
  const fs::path work = out / "work";
  const fs::path logs = out / "logs";
  IBR_RETURN_IF_ERROR(CreateDirectories(work));
  IBR_RETURN_IF_ERROR(CreateDirectories(logs));

  IBR_ASSIGN_OR_RETURN(const BenchScene setup, MakeScene(work, options.quick));
  IBR_ASSIGN_OR_RETURN(Originals originals, ReadOriginals(setup.dir, setup.manifest));
  const fs::path ids = work / "ids";
  IBR_RETURN_IF_ERROR(MakeIdentities(ids));
  IBR_RETURN_IF_ERROR(UseTls(ids / "soak", /*require_client_cert=*/false));
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<Swarm> swarm_owner, StartSwarm(ids, logs, setup));
  Swarm& swarm = *swarm_owner;

  Counts counts;
  Report report;
  const Clock::time_point start = Clock::now();
  const Clock::time_point end =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  // A viewer takes a few seconds: the last starts early enough to end near `end`.
  const Clock::time_point last_viewer = end - std::chrono::seconds(options.quick ? 5 : 15);
  std::cerr << absl::StrFormat("bench soak: %.0f s of faults; the servers' logs go to OUT/logs\n",
                               seconds);

  // The fetchers' warnings (every dropped stream, every ban) would bury the
  // progress: this process reports errors only; the servers log to logs/.
  if (FLAGS_v == 0) FLAGS_minloglevel = google::GLOG_ERROR;
  std::vector<std::thread> loops;
  for (int f = 0; f < kFetchers; ++f) {
    loops.emplace_back(FetcherLoop, swarm.tracker(), std::cref(setup.manifest),
                       std::cref(originals), end, std::ref(counts), std::ref(report));
  }
  for (int v = 0; v < kViewers; ++v) {
    loops.emplace_back(ViewerLoop, std::cref(swarm), v, work, options.seed * 1000, last_viewer,
                       std::ref(counts), std::ref(report));
  }
  AdversaryTally adversary;
  const AdversaryTargets targets{.tracker = swarm.tracker(),
                                 .origin = swarm.origin_address(),
                                 .steady_peer = swarm.peer_address(kSteadyPeer),
                                 .honest_peer = swarm.peer_address(1),
                                 .ids = ids,
                                 .manifest = setup.manifest};
  if (options.adversary) {
    loops.emplace_back(AdversaryLoop, std::cref(targets), end, std::ref(adversary));
  }

  // RSS of the processes that live through the whole run, sampled every
  // second by this thread, which also runs the kills.
  std::vector<RssSeries> rss = {{"tracker", swarm.tracker_process().pid(), {}},
                                {"origin", swarm.origin().pid(), {}},
                                {PeerName(kSteadyPeer), swarm.peer(kSteadyPeer)->pid(), {}},
                                {"bench (fetchers)", static_cast<int>(getpid()), {}}};
  PeerKiller killer(swarm, options.seed, options.quick, start);
  Progress progress("bench soak");
  while (Clock::now() < end) {
    const double t = Seconds(Clock::now() - start);
    for (RssSeries& series : rss) series.samples.emplace_back(t, RssKib(series.pid));
    progress.Update(static_cast<int>(t), static_cast<int>(seconds));
    killer.Tick(counts, report);
    std::this_thread::sleep_for(std::chrono::milliseconds(options.quick ? 250 : 1000));
  }
  const double final_t = Seconds(Clock::now() - start);
  for (RssSeries& series : rss) series.samples.emplace_back(final_t, RssKib(series.pid));
  std::cerr << "bench soak: waiting for the last viewers and fetchers\n";
  for (std::thread& loop : loops) loop.join();
  CheckSurvivors(swarm, report);

  Results results;
  results.seconds = final_t;
  results.warmup_s = std::min(60.0, 0.25 * seconds);
  results.counts = &counts;
  results.report = &report;
  results.rss = std::move(rss);
  if (options.adversary) results.adversary = &adversary;
  const absl::Status written = WriteSoakReport(out, results);
  swarm_owner.reset();  // the servers go before their files
  std::error_code ignored;
  fs::remove_all(work, ignored);
  return written;
}

}  // namespace ibr
