#ifndef IBR_BENCH_TRANSPORT_BENCH_H_
#define IBR_BENCH_TRANSPORT_BENCH_H_

#include <filesystem>

#include "absl/status/status.h"

namespace ibr {

struct TransportBenchOptions {
  std::filesystem::path out;  // gets transport.csv, swarm.csv, chunks.csv, fakes.csv, summary.md
  bool quick = false;         // small images, one run: a smoke test
  int runs = 5;               // timed runs per configuration (median)
  std::string nginx = "/usr/sbin/nginx";
};

// `ibr bench transport`: loopback throughput and time to the first complete
// image of an `ibr peer` against nginx serving the same files to an HTTP/1.1
// keep-alive client, at 1, 4 and 16 parallel fetches; the peer's chunk size
// swept; the origin's share of the bytes in a swarm of 1 origin, 4 peers
// and 8 fetchers; and a fresh fetcher's time for the whole scene from that
// swarm with and without 10 fake holders announced (black holes, closed ports).
absl::Status RunTransportBench(const TransportBenchOptions& options);

}  // namespace ibr

#endif  // IBR_BENCH_TRANSPORT_BENCH_H_
