#include "common/stats.h"

#include <algorithm>
#include <cmath>

#include <glog/logging.h>

namespace ibr {

double Quantile(std::vector<double> values, double q) {
  CHECK(q >= 0 && q <= 1) << "quantile " << q << " outside [0, 1]";
  if (values.empty()) return 0;
  const double position = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(position));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(lo), values.end());
  const double low = values[lo];
  if (hi == lo) return low;
  const double high =
      *std::min_element(values.begin() + static_cast<std::ptrdiff_t>(hi), values.end());
  return low + (position - static_cast<double>(lo)) * (high - low);
}

}  // namespace ibr
