#ifndef IBR_BENCH_CACHE_BENCH_H_
#define IBR_BENCH_CACHE_BENCH_H_

#include <cstdint>
#include <filesystem>

#include "absl/status/status.h"

namespace ibr {

struct CacheBenchOptions {
  std::filesystem::path out;  // gets requests.csv, tables.md and *.png
  bool quick = false;         // a small subset, for CI's smoke test
  uint64_t seed = 1;          // of the generated paths and failures
};

// `ibr bench cache`: the buffer-policy experiments of thesis ch. 3-4 and the
// movements it names but did not table, on the trace-driven simulator.
absl::Status RunCacheBench(const CacheBenchOptions& options);

}  // namespace ibr

#endif  // IBR_BENCH_CACHE_BENCH_H_
