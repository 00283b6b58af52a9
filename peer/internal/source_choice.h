#ifndef IBR_PEER_INTERNAL_SOURCE_CHOICE_H_
#define IBR_PEER_INTERNAL_SOURCE_CHOICE_H_

// The GrpcFetcher's cost model and failure handling (peer/grpc_fetcher.h) as
// pure functions of the time they are given, so that tests check them
// without a network or a clock. An implementation detail of the fetcher, not
// part of the peer layer's API.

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
  double rtt_ms = 0;             // smoothed round trip, ms; 0: not measured (kDefaultRttMs)
  int in_flight = 0;             // our streams to it now
  uint32_t load = 0;             // streams it serves, as it or the tracker last said
  bool origin = false;           // costs CostModel::origin_cost times more
  bool banned = false;           // it sent bytes that failed the manifest's SHA-256
  bool tried = false;            // already streamed from for this image
  bool cooling_down = false;     // it failed recently and rests
  bool failed_recently = false;  // its last call or connect failed (its rest may be over)
  bool connected = true;         // its channel is up (a stream starts without a handshake)
};

struct CostModel {
  double bytes_per_second = 50e6;  // the measured transfer rate, bytes/s
  double origin_cost = 4.0;        // factor on an origin's cost
};

// Expected seconds to receive `bytes_left` from `source`: (round trip + the
// bytes at the measured rate) x (1 + our streams to it + its load), times
// origin_cost for an origin.
double ExpectedSeconds(const SourceView& source, uint64_t bytes_left, const CostModel& model);

// ChooseSource's ranking of sources, best first.
enum class SourceClass {
  kFresh,           // neither banned, tried, resting nor failed recently, and connected
  kConnecting,      // the same, still connecting (a holder that never answers stays
                    // here until its connect deadline makes it a failure)
  kFailedRecently,  // its rest is over
  kTriedOrResting,
  kBanned,  // better a suspect copy, checked by its hash, than none
};
SourceClass ClassOf(const SourceView& source);

// The index of the source to stream from, nullopt only for no sources: the
// best SourceClass, then connected before not, then the least expected time,
// ties to the first.
std::optional<size_t> ChooseSource(const std::vector<SourceView>& sources, uint64_t bytes_left,
                                   const CostModel& model);

// A stream's deadline: 4x its expected time (the round trip, at least
// kDefaultRttMs, plus `bytes_left` at `bytes_per_second`), clamped to
// [floor, cap].
absl::Duration StreamDeadline(double rtt_ms, uint64_t bytes_left, double bytes_per_second,
                              absl::Duration floor, absl::Duration cap);

// How long a source that failed rests.
struct RestPolicy {
  absl::Duration first = absl::Milliseconds(500);  // after one failure
  absl::Duration cap = absl::Seconds(8);           // the doubling stops here
};

// One source's failures, as the fetcher counts them.
struct SourceHealth {
  int failures_in_row = 0;                       // since its last success
  absl::Time rest_until = absl::InfinitePast();  // not picked before this while others are left
};

// A failure at `now`: the source rests policy.first x 2^(failures in a row
// - 1), at most policy.cap, from `now`. Returns the rest.
absl::Duration RecordSourceFailure(SourceHealth& health, absl::Time now, const RestPolicy& policy);
// A success: the count starts again.
void RecordSourceSuccess(SourceHealth& health);
inline bool Resting(const SourceHealth& health, absl::Time now) { return health.rest_until > now; }
inline bool FailedRecently(const SourceHealth& health) { return health.failures_in_row > 0; }

// When the next attempt at one file may start, given when the earlier ones
// started (oldest first): at most `per_second` attempts in any second.
absl::Time NextAttemptAt(const std::vector<absl::Time>& starts, int per_second, absl::Time now);

}  // namespace ibr::internal

#endif  // IBR_PEER_INTERNAL_SOURCE_CHOICE_H_
