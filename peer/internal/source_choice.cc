#include "peer/internal/source_choice.h"

#include <algorithm>
#include <limits>

namespace ibr::internal {

double ExpectedSeconds(const SourceView& source, uint64_t bytes_left, const CostModel& model) {
  const double rtt_s = (source.rtt_ms > 0 ? source.rtt_ms : kDefaultRttMs) / 1e3;
  const double load = 1.0 + source.in_flight + source.load;
  return (rtt_s + bytes_left / model.bytes_per_second) * load *
         (source.origin ? model.origin_cost : 1.0);
}

std::optional<size_t> ChooseSource(const std::vector<SourceView>& sources, uint64_t bytes_left,
                                   const CostModel& model) {
  for (int pass = 0; pass < 3; ++pass) {
    std::optional<size_t> best;
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < sources.size(); ++i) {
      const SourceView& source = sources[i];
      if (source.banned && pass < 2) continue;
      if (pass == 0 && (source.tried || source.cooling_down)) continue;
      const double cost = ExpectedSeconds(source, bytes_left, model);
      if (cost < best_cost) {
        best_cost = cost;
        best = i;
      }
    }
    if (best.has_value()) return best;
  }
  return std::nullopt;
}

absl::Duration StreamDeadline(double rtt_ms, uint64_t bytes_left, double bytes_per_second,
                              absl::Duration floor, absl::Duration cap) {
  const absl::Duration expected = absl::Milliseconds(std::max(rtt_ms, kDefaultRttMs)) +
                                  absl::Seconds(bytes_left / bytes_per_second);
  return std::clamp(4 * expected, floor, cap);
}

}  // namespace ibr::internal
