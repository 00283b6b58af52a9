#include "tools/cli.h"

#include <malloc.h>

#include <iostream>

#include <glog/logging.h>

#include "tools/commands.h"

namespace ibr {
namespace {

int exit_code = 0;

}  // namespace

void Finish(const absl::Status& status) {
  if (status.ok()) return;
  std::cerr << "ibr: error: " << status.message() << "\n";
  exit_code = 1;
}

int ExitCode() { return exit_code; }

int RunCommandLine(int argc, char** argv, const char* description,
                   const std::function<void(CLI::App&)>& add_commands) {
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

  CLI::App app{description};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print the help of every command");
  int verbose = 0;
  app.add_flag("-v,--verbose", verbose,
               "More logging: -v lifecycle and per-request logs, -vv per chunk");
  app.parse_complete_callback([&] {
    if (verbose > 0) FLAGS_minloglevel = google::GLOG_INFO;
    FLAGS_v = verbose;
  });
  add_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return ExitCode();
}

}  // namespace ibr
