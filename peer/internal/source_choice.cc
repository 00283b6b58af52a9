#include "peer/internal/source_choice.h"

#include <algorithm>
#include <limits>
#include <tuple>

namespace ibr::internal {

SourceClass ClassOf(const SourceView& source) {
  if (source.banned) return SourceClass::kBanned;
  if (source.tried || source.cooling_down) return SourceClass::kTriedOrResting;
  if (source.failed_recently) return SourceClass::kFailedRecently;
  return source.connected ? SourceClass::kFresh : SourceClass::kConnecting;
}

double ExpectedSeconds(const SourceView& source, uint64_t bytes_left, const CostModel& model) {
  const double rtt_s = (source.rtt_ms > 0 ? source.rtt_ms : kDefaultRttMs) / 1e3;
  const double load = 1.0 + source.in_flight + source.load;
  return (rtt_s + bytes_left / model.bytes_per_second) * load *
         (source.origin ? model.origin_cost : 1.0);
}

std::optional<size_t> ChooseSource(const std::vector<SourceView>& sources, uint64_t bytes_left,
                                   const CostModel& model) {
  std::optional<size_t> best;
  SourceClass best_class = SourceClass::kBanned;
  bool best_connected = false;
  double best_cost = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < sources.size(); ++i) {
    const SourceClass klass = ClassOf(sources[i]);
    const bool connected = sources[i].connected;
    const double cost = ExpectedSeconds(sources[i], bytes_left, model);
    if (!best.has_value() ||
        std::tuple(klass, !connected, cost) < std::tuple(best_class, !best_connected, best_cost)) {
      best = i;
      best_class = klass;
      best_connected = connected;
      best_cost = cost;
    }
  }
  return best;
}

absl::Duration StreamDeadline(double rtt_ms, uint64_t bytes_left, double bytes_per_second,
                              absl::Duration floor, absl::Duration cap) {
  const absl::Duration expected = absl::Milliseconds(std::max(rtt_ms, kDefaultRttMs)) +
                                  absl::Seconds(bytes_left / bytes_per_second);
  return std::clamp(4 * expected, floor, cap);
}

absl::Duration RecordSourceFailure(SourceHealth& health, absl::Time now, const RestPolicy& policy) {
  ++health.failures_in_row;
  // Doubling by repeated steps, so that a long run of failures cannot overflow a shift.
  absl::Duration rest = policy.first;
  for (int i = 1; i < health.failures_in_row && rest < policy.cap; ++i) rest *= 2;
  rest = std::min(rest, policy.cap);
  health.rest_until = now + rest;
  return rest;
}

void RecordSourceSuccess(SourceHealth& health) {
  health.failures_in_row = 0;
  health.rest_until = absl::InfinitePast();
}

absl::Time NextAttemptAt(const std::vector<absl::Time>& starts, int per_second, absl::Time now) {
  if (per_second < 1 || starts.size() < static_cast<size_t>(per_second)) return now;
  return std::max(now, starts[starts.size() - per_second] + absl::Seconds(1));
}

}  // namespace ibr::internal
