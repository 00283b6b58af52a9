// The `ibr` command line: one binary, one subcommand per job. The command line
// is mapped onto the libraries' options structs here and nowhere else.
#include <malloc.h>

#include <cstdio>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <glog/logging.h>

#include "tools/commands.h"

int main(int argc, char** argv) {
  // Image transfers allocate and free buffers of hundreds of KB many times a
  // second; glibc's defaults give that memory back to the kernel at once and
  // fault it in again, which cut loopback throughput by 7x at 256 KiB chunks
  // (README, "Transport"). Keep up to 64 MB of free heap instead.
  mallopt(M_MMAP_THRESHOLD, 8 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_WARNING;

  CLI::App app{
      "ibr: peer-to-peer image-based rendering.\n"
      "Reference photographs with their camera calibration are spread over peers; a viewer\n"
      "fetches the most useful ones and renders novel views on the CPU by epipolar search.\n"
      "Run `ibr <command> --help` for the options of each command."};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print the help of every command");
  int verbose = 0;
  app.add_flag("-v,--verbose", verbose, "More logging (repeat for per-request logs)");
  app.parse_complete_callback([&] {
    if (verbose > 0) FLAGS_minloglevel = google::GLOG_INFO;
    FLAGS_v = verbose - 1;
  });

  ibr::AddSceneCommands(app);
  ibr::AddRenderCommand(app);
  ibr::AddBenchCommands(app);
  ibr::AddNetworkCommands(app);
  ibr::AddViewCommands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return ibr::ExitCode();
}
