#ifndef IBR_BENCH_RENDER_BENCH_H_
#define IBR_BENCH_RENDER_BENCH_H_

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace ibr {

struct RenderBenchOptions {
  std::filesystem::path out;        // gets results.csv, pareto.png and summary.md
  bool quick = false;               // small images, few configurations: CI's smoke test
  int runs = 5;                     // timed runs per configuration and target (median)
  std::vector<std::string> scenes;  // built-in scenes to run; empty: all
  // Only the contention rows of this process (contention.csv): what the
  // bench runs in the child `ibr` it starts for each wait policy compared.
  bool contention_only = false;
};

// `ibr bench render`: run time against error for every method on the built-in
// scenes, sweeping each method's parameters.
absl::Status RunRenderBench(const RenderBenchOptions& options);

}  // namespace ibr

#endif  // IBR_BENCH_RENDER_BENCH_H_
