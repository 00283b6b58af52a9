#include <filesystem>
#include <iostream>
#include <memory>

#include "bench/cache_bench.h"
#include "bench/render_bench.h"
#include "bench/soak_bench.h"
#include "bench/tracker_bench.h"
#include "bench/transport_bench.h"
#include "tools/commands.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

void AddOutFlag(CLI::App* cmd, fs::path* out) {
  cmd->add_option("--out", *out, "Directory to write the report into")->required();
}

// The --force flag and the callback of a bench: `run` writes its report into
// a staging directory, which then replaces --out whole (WriteOutputDir).
template <typename Options>
void WriteReportInto(CLI::App* cmd, std::shared_ptr<Options> options, std::string command,
                     absl::Status (*run)(const Options&)) {
  auto force = std::make_shared<bool>(false);
  AddForceFlag(cmd, force.get());
  cmd->callback([options, force, command, run] {
    Finish(WriteOutputDir(options->out, command, *force, [&](const fs::path& dir) {
      Options staged = *options;
      staged.out = dir;
      return run(staged);
    }));
  });
}

void AddCache(CLI::App& bench) {
  auto options = std::make_shared<CacheBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "cache",
      "Buffer replacement policies on the trace-driven simulator (thesis ch. 3-4).\n"
      "Writes OUT/requests.csv (experiment,movement,policy,steps,step_ratio,buffer_multiple,\n"
      "failure_rate,requests,rank_mean,rank_max,rank_var), OUT/tables.md (Tables 3.1-3.4 and\n"
      "Figs. 4.6-4.7 beside the thesis's numbers, the other movements, the targets) and\n"
      "OUT/failures.png, OUT/movements.png. Deterministic for a seed.");
  AddOutFlag(cmd, &options->out);
  cmd->add_flag("--quick", options->quick, "A small subset (seconds), for smoke tests");
  cmd->add_option("--seed", options->seed, "Seed of the generated paths and failures")
      ->capture_default_str();
  WriteReportInto(cmd, options, "bench cache", RunCacheBench);
}

void AddRender(CLI::App& bench) {
  auto options = std::make_shared<RenderBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "render",
      "Run time against error of every rendering method on the built-in scenes, sweeping\n"
      "each method's parameters. Writes OUT/results.csv (scene,method,params,ms,psnr,ssim,\n"
      "coverage), OUT/pareto.png, OUT/contention.csv (policy,process,work,scene,size,\n"
      "busy_processes,quiet_ms,contended_ms,ratio: a render and a depth precompute quiet and\n"
      "beside one busy process per core, under this process's OpenMP wait policy and, in\n"
      "child processes, others) and OUT/summary.md (the comparison with plane sweep and the\n"
      "oracle, per scene; the contention rows). Takes minutes; --quick takes seconds.");
  AddOutFlag(cmd, &options->out);
  cmd->add_flag("--quick", options->quick, "Small images and few configurations (smoke test)");
  cmd->add_option("--runs", options->runs, "Timed runs per configuration and target (median)")
      ->capture_default_str();
  cmd->add_option("--scenes", options->scenes, "Only these built-in scenes (comma-separated)")
      ->delimiter(',');
  // What the bench runs in each child `ibr` it starts for a wait policy; no
  // user's option (hidden).
  cmd->add_flag("--contention-only", options->contention_only,
                "Only this process's contention rows, into OUT/contention.csv")
      ->group("");
  WriteReportInto(cmd, options, "bench render", RunRenderBench);
}

void AddTransport(CLI::App& bench) {
  auto options = std::make_shared<TransportBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "transport",
      "Loopback transport of the P2P service against nginx (started on a loopback port) on\n"
      "the same files: throughput and time to the first complete image at 1, 4 and 16\n"
      "parallel fetches; the peer's chunk size swept; and the origin's share of the bytes\n"
      "with 1 origin + 4 peers + 8 fetchers. Writes OUT/transport.csv (system,parallel,\n"
      "mb_per_s,first_image_ms), OUT/swarm.csv (sources,fetchers,origin_share),\n"
      "OUT/chunks.csv and OUT/summary.md. About a minute; --quick takes seconds.");
  AddOutFlag(cmd, &options->out);
  cmd->add_flag("--quick", options->quick, "Small images, one run (smoke test)");
  cmd->add_option("--runs", options->runs, "Timed runs per configuration (median)")
      ->capture_default_str();
  cmd->add_option("--nginx", options->nginx, "The nginx binary")->capture_default_str();
  WriteReportInto(cmd, options, "bench transport", RunTransportBench);
}

void AddSoak(CLI::App& bench) {
  auto options = std::make_shared<SoakBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "soak",
      "A swarm on loopback over mutual TLS under faults for --minutes: a tracker, an origin\n"
      "and 4 shard peers, every server dropping 10% of its streams and one peer corrupting\n"
      "half its images; shard peers killed (SIGKILL) and restarted at random; `ibr view`\n"
      "clients joining, flying a walk and leaving; fetchers taking the whole scene again and\n"
      "again, every file they deliver compared byte for byte with the scene's. Writes\n"
      "OUT/summary.json, OUT/summary.md (images fetched, corrupt ones delivered, frames\n"
      "rendered, crashes, RSS of the long-lived processes at start, after warm-up and at\n"
      "the end), OUT/rss.csv (t_s,process,rss_kib) and the servers' logs in OUT/logs.\n"
      "With --adversary, a misbehaving member of the swarm repeats beside the churn the\n"
      "attacks docs/security.md holds off (bench/soak_adversary.h), and the summary adds\n"
      "each attack's tries and answers. Exits non-zero on a crash, a corrupt file delivered\n"
      "or an attack answered otherwise than by its defence. --quick runs 20 s.");
  AddOutFlag(cmd, &options->out);
  cmd->add_option("--minutes", options->minutes, "How long the faults run")->capture_default_str();
  cmd->add_flag("--quick", options->quick, "20 s on a small scene (smoke test)");
  cmd->add_option("--seed", options->seed, "Seed of the kills, restarts and walks")
      ->capture_default_str();
  cmd->add_flag("--adversary", options->adversary,
                "Also run a misbehaving swarm member that repeats the known attacks");
  auto force = std::make_shared<bool>(false);
  AddForceFlag(cmd, force.get());
  cmd->callback([options, force] {
    absl::StatusOr<OutputDir> dir = OutputDir::Create(options->out, "bench soak", *force);
    if (!dir.ok()) return Finish(dir.status());
    SoakBenchOptions staged = *options;
    staged.out = dir->path();
    const absl::Status soaked = RunSoakBench(staged);
    // A soak that found a crash keeps its report and logs: what it is for.
    const absl::Status committed =
        fs::exists(dir->path() / "summary.json") ? dir->Commit() : absl::OkStatus();
    if (soaked.ok() && committed.ok()) {
      std::cout << "ibr bench soak: results in " << options->out.string() << "\n";
    }
    Finish(soaked.ok() ? committed : soaked);
  });
}

void AddTracker(CLI::App& bench) {
  auto options = std::make_shared<TrackerBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "tracker",
      "ghz (a gRPC load generator; tools/install-ghz.sh) against `ibr tracker` on loopback:\n"
      "Announce and Locate at fixed concurrency, bounded in time, the tracker and ghz pinned\n"
      "to separate cores (taskset) where there are two. Writes OUT/tracker.csv (store,\n"
      "trackers,rpc,concurrency,rps,p50_ms,p99_ms,errors), OUT/tracker.png, OUT/summary.md\n"
      "and ghz's reports in OUT/logs. About a minute; --quick takes seconds.");
  AddOutFlag(cmd, &options->out);
  cmd->add_flag("--quick", options->quick, "3000 calls per row (smoke test)");
  cmd->add_option("--seconds", options->seconds, "Load per row, after a warm-up")
      ->capture_default_str();
  cmd->add_option("--concurrency", options->concurrency, "Concurrent calls (ghz -c)")
      ->capture_default_str();
  cmd->add_option("--connections", options->connections, "Connections (ghz --connections)")
      ->capture_default_str();
  cmd->add_option("--ghz", options->ghz,
                  "The ghz binary (default: on PATH, /usr/local/bin, ~/go/bin)");
  WriteReportInto(cmd, options, "bench tracker", RunTrackerBench);
}

}  // namespace

void AddBenchCommands(CLI::App& app) {
  CLI::App* bench = app.add_subcommand(
      "bench", "Benchmarks that write reports (cache, render, transport, soak, tracker)");
  bench->require_subcommand(1);
  AddCache(*bench);
  AddRender(*bench);
  AddTransport(*bench);
  AddSoak(*bench);
  AddTracker(*bench);
}

}  // namespace ibr
