#ifndef IBR_COMMON_STATS_H_
#define IBR_COMMON_STATS_H_

#include <utility>
#include <vector>

namespace ibr {

// The q-quantile of `values` (q in [0, 1]) by linear interpolation between the
// two nearest order statistics (Hyndman & Fan's type 7, numpy's default): the
// median of an even count is the mean of the middle two. 0 for no values.
double Quantile(std::vector<double> values, double q);

inline double Median(std::vector<double> values) { return Quantile(std::move(values), 0.5); }

}  // namespace ibr

#endif  // IBR_COMMON_STATS_H_
