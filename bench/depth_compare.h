#ifndef IBR_BENCH_DEPTH_COMPARE_H_
#define IBR_BENCH_DEPTH_COMPARE_H_

// The references' depth estimators side by side (ReferenceDepthOptions::
// estimator: the plane sweep and PatchMatch) on the built-in scenes against
// their true depth: how much of each map is within 1% of the truth, how much
// is confident, and what a reference costs.
//   build/bench/ibr_depth_compare [--size WxH] [--samples N] [SCENE ...]

#include <string>
#include <vector>

#include "render/reference_depth.h"

namespace ibr {

struct DepthCompareOptions {
  std::vector<std::string> scenes;  // built-in scenes; empty: all with parallax
  int width = 640, height = 480;    // pixels
  int samples = 3;                  // references scored per scene, spread over its list
};

struct DepthCompareRow {
  std::string scene, estimator;
  int maps = 0;                 // maps computed: the samples and their neighbours
  double within = 0;            // share of the samples' surface pixels within 1% of the truth
  double confident_within = 0;  // of their confident ones, within 1%
  double confident = 0;         // share of surface pixels with confidence > 0
  // Share of surface pixels shipped (confident) within 1% once the maps are
  // fused and completed (render/depth_fusion.h), as `ibr scene depth` ships them.
  double shipped_within = 0;
  double ms_per_reference = 0;  // the maps and the consistency step over them, per map
  double ms_photometric = 0;    // the maps alone, per map
  double ms_fusion = 0;         // fusion and completion, per map
};

// Each scene's `samples` references (and, for the consistency step, the
// maps of their neighbours) estimated with each of `estimators`, scored
// after the consistency step and after fusion and completion.
std::vector<DepthCompareRow> CompareDepthEstimators(
    const DepthCompareOptions& options, const std::vector<ReferenceDepthOptions>& estimators);

// The rows as a markdown table.
std::string DepthCompareTable(const std::vector<DepthCompareRow>& rows);

}  // namespace ibr

#endif  // IBR_BENCH_DEPTH_COMPARE_H_
