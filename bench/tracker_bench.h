#ifndef IBR_BENCH_TRACKER_BENCH_H_
#define IBR_BENCH_TRACKER_BENCH_H_

#include <filesystem>
#include <string>

#include "absl/status/status.h"

namespace ibr {

struct TrackerBenchOptions {
  std::filesystem::path out;  // gets tracker.csv, tracker.png, summary.md and logs/
  bool quick = false;         // a few thousand calls per row: the smoke test
  double seconds = 10;        // per row (ghz -z), after a warm-up
  int concurrency = 50;       // ghz workers
  int connections = 4;        // ghz connections
  std::string ghz;            // the ghz binary; empty: on PATH, /usr/local/bin, ~/go/bin
};

// `ibr bench tracker`: ghz, a gRPC load generator, against `ibr tracker` on
// loopback (dev mode), Announce (a lease renewal) and Locate (16 images of a
// scene with 5 holders each) at fixed concurrency; the tracker and ghz pinned
// to separate cores where there are two. Writes tracker.csv (store, trackers,
// rpc, concurrency, rps, p50_ms, p99_ms, errors), tracker.png and summary.md.
absl::Status RunTrackerBench(const TrackerBenchOptions& options);

}  // namespace ibr

#endif  // IBR_BENCH_TRACKER_BENCH_H_
