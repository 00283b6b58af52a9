#ifndef IBR_BENCH_SOAK_BENCH_H_
#define IBR_BENCH_SOAK_BENCH_H_

#include <cstdint>
#include <filesystem>

#include "absl/status/status.h"

namespace ibr {

struct SoakBenchOptions {
  std::filesystem::path out;  // gets summary.json, summary.md, rss.csv and logs/
  double minutes = 10;        // of faults, after the set-up
  bool quick = false;         // 20 s on a small scene: the smoke test
  uint64_t seed = 1;          // of the kills, restarts and walks
  // Beside the churn, a misbehaving member repeating the attacks of
  // bench/soak_adversary.h in a loop.
  bool adversary = false;
};

// `ibr bench soak`: a swarm on loopback over mutual TLS (a tracker, an origin
// and shard peers, every one dropping 10% of its streams, one of them also
// corrupting images) is run for `minutes` while shard peers are killed and
// restarted at random, `ibr view` clients join, fly a walk and leave, and
// fetchers in this process take the whole scene again and again, each image
// they are handed compared byte for byte with the scene's file. Reports what
// was fetched and rendered, the whole-scene fetches' success rate and times,
// any crash, the RSS of the long-lived processes, and with `adversary` each
// attack's tries and how they were answered.
absl::Status RunSoakBench(const SoakBenchOptions& options);

}  // namespace ibr

#endif  // IBR_BENCH_SOAK_BENCH_H_
