#ifndef IBR_PEER_INTERNAL_SOURCE_CHOICE_H_
#define IBR_PEER_INTERNAL_SOURCE_CHOICE_H_

// The GrpcFetcher's cost model (peer/grpc_fetcher.h) as pure functions, so
// that tests check it without a network. An implementation detail of the
// fetcher, not part of the peer layer's API.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "absl/time/time.h"

namespace ibr::internal {

// The round trip assumed for a source not measured yet, ms.
inline constexpr double kDefaultRttMs = 5;

// What the fetcher knows of one holder of an image when it picks a source.
struct SourceView {
  double rtt_ms = 0;          // smoothed round trip, ms; 0: not measured (kDefaultRttMs)
  int in_flight = 0;          // our streams to it now
  uint32_t load = 0;          // streams it serves, as it or the tracker last said
  bool origin = false;        // costs CostModel::origin_cost times more
  bool banned = false;        // it sent bytes that failed the manifest's SHA-256
  bool tried = false;         // already streamed from for this image
  bool cooling_down = false;  // it failed recently and rests
};

struct CostModel {
  double bytes_per_second = 50e6;  // the measured transfer rate, bytes/s
  double origin_cost = 4.0;        // factor on an origin's cost
};

// Expected seconds to receive `bytes_left` from `source`: (round trip + the
// bytes at the measured rate) x (1 + our streams to it + its load), times
// origin_cost for an origin.
double ExpectedSeconds(const SourceView& source, uint64_t bytes_left, const CostModel& model);

// The index of the source with the least expected time, looked for in three
// passes: sources neither banned, nor tried, nor cooling down; then tried and
// cooling ones too; then banned ones too (better a suspect copy, checked by
// its hash, than none). Ties go to the first. nullopt only for no sources.
std::optional<size_t> ChooseSource(const std::vector<SourceView>& sources, uint64_t bytes_left,
                                   const CostModel& model);

// A stream's deadline: 4x its expected time (the round trip, at least
// kDefaultRttMs, plus `bytes_left` at `bytes_per_second`), clamped to
// [floor, cap].
absl::Duration StreamDeadline(double rtt_ms, uint64_t bytes_left, double bytes_per_second,
                              absl::Duration floor, absl::Duration cap);

}  // namespace ibr::internal

#endif  // IBR_PEER_INTERNAL_SOURCE_CHOICE_H_
