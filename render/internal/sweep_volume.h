#ifndef IBR_RENDER_INTERNAL_SWEEP_VOLUME_H_
#define IBR_RENDER_INTERNAL_SWEEP_VOLUME_H_

// The references' depth search at one size (render/reference_depth.h, steps
// 1 to 3), internal to render/: the plane sweep's cost volume and its
// semi-global aggregation.

#include <cstddef>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/internal/zncc_cost.h"
#include "render/reference_depth.h"

namespace ibr {

// Costs live in the volume as 16-bit integers: cost in [0, 1] times kCostScale.
// A path's aggregated cost stays under kCostScale + p2, so the sum of 8 paths fits.
constexpr int kCostScale = 1024;

// The cost volume, laid out [pixel][plane] so that the aggregation's inner
// loop runs over contiguous planes.
struct CostVolume {
  int width = 0, height = 0, planes = 0;
  std::vector<uint16_t> cost;
  uint16_t* At(int r, int c) { return &cost[(static_cast<size_t>(r) * width + c) * planes]; }
  const uint16_t* At(int r, int c) const {
    return &cost[(static_cast<size_t>(r) * width + c) * planes];
  }
};

// Steps 1 and 2: for each plane, each neighbour's ZNCC cost; per pixel the
// mean of the best `best_of`.
CostVolume BuildCostVolume(const std::vector<DepthView>& views, int index,
                           const std::vector<int>& neighbours, const std::vector<double>& s,
                           const WindowStats& stats, const cv::Mat& textured,
                           const ReferenceDepthOptions& options);

// Step 3's aggregation: the sum over 8 paths (along the rows, the columns and
// both diagonals, both ways) of semi-global matching's path costs, laid out
// as `volume`, penalties `p1` for a one-plane step and `p2` for a jump (cost
// units, ReferenceDepthOptions::p1 and p2).
std::vector<uint16_t> AggregateSemiGlobally(const CostVolume& volume, double p1, double p2);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_SWEEP_VOLUME_H_
