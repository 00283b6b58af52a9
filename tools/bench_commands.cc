#include <filesystem>
#include <iostream>
#include <memory>

#include "tools/bench_cache.h"
#include "tools/bench_render.h"
#include "tools/bench_transport.h"
#include "tools/commands.h"

namespace ibr {
namespace {

namespace fs = std::filesystem;

void AddCache(CLI::App& bench) {
  auto options = std::make_shared<CacheBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "cache",
      "Buffer replacement policies on the trace-driven simulator (thesis ch. 3-4).\n"
      "Writes OUT/requests.csv (experiment,movement,policy,steps,step_ratio,buffer_multiple,\n"
      "failure_rate,requests,rank_mean,rank_max,rank_var), OUT/tables.md (Tables 3.1-3.4 and\n"
      "Figs. 4.6-4.7 beside the thesis's numbers, the other movements, the targets) and\n"
      "OUT/failures.png, OUT/movements.png. Deterministic for a seed.");
  cmd->add_option("--out", options->out, "Directory to write the report into")->required();
  cmd->add_flag("--quick", options->quick, "A small subset (seconds), for smoke tests");
  cmd->add_option("--seed", options->seed, "Seed of the generated paths and failures")
      ->capture_default_str();
  auto force = std::make_shared<bool>(false);
  AddForceFlag(cmd, force.get());
  cmd->callback([options, force] {
    Finish(WriteOutputDir(options->out, "bench cache", *force, [&](const fs::path& dir) {
      auto staged = *options;
      staged.out = dir;
      return RunCacheBench(staged);
    }));
  });
}

void AddRender(CLI::App& bench) {
  auto options = std::make_shared<RenderBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "render",
      "Run time against error of every rendering method on the built-in scenes, sweeping\n"
      "each method's parameters. Writes OUT/results.csv (scene,method,params,ms,psnr,ssim,\n"
      "coverage), OUT/pareto.png and OUT/summary.md (the comparison with plane sweep and the\n"
      "oracle, per scene). Takes minutes; --quick takes seconds.");
  cmd->add_option("--out", options->out, "Directory to write the report into")->required();
  cmd->add_flag("--quick", options->quick, "Small images and few configurations (smoke test)");
  cmd->add_option("--runs", options->runs, "Timed runs per configuration and target (median)")
      ->capture_default_str();
  cmd->add_option("--scenes", options->scenes, "Only these built-in scenes (comma-separated)")
      ->delimiter(',');
  auto force = std::make_shared<bool>(false);
  AddForceFlag(cmd, force.get());
  cmd->callback([options, force] {
    Finish(WriteOutputDir(options->out, "bench render", *force, [&](const fs::path& dir) {
      auto staged = *options;
      staged.out = dir;
      return RunRenderBench(staged);
    }));
  });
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
  cmd->add_option("--out", options->out, "Directory to write the report into")->required();
  cmd->add_flag("--quick", options->quick, "Small images, one run (smoke test)");
  cmd->add_option("--runs", options->runs, "Timed runs per configuration (median)")
      ->capture_default_str();
  cmd->add_option("--nginx", options->nginx, "The nginx binary")->capture_default_str();
  auto force = std::make_shared<bool>(false);
  AddForceFlag(cmd, force.get());
  cmd->callback([options, force] {
    Finish(WriteOutputDir(options->out, "bench transport", *force, [&](const fs::path& dir) {
      auto staged = *options;
      staged.out = dir;
      return RunTransportBench(staged);
    }));
  });
}

}  // namespace

void AddBenchCommands(CLI::App& app) {
  CLI::App* bench =
      app.add_subcommand("bench", "Benchmarks that write reports (cache, render, transport)");
  bench->require_subcommand(1);
  AddCache(*bench);
  AddRender(*bench);
  AddTransport(*bench);
}

}  // namespace ibr
