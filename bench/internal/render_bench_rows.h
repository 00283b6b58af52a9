#ifndef IBR_BENCH_INTERNAL_RENDER_BENCH_ROWS_H_
#define IBR_BENCH_INTERNAL_RENDER_BENCH_ROWS_H_

// What `ibr bench render` measures, shared by the benchmark and its summary.

#include <map>
#include <string>
#include <vector>

#include "bench/render_bench.h"
#include "render/renderer.h"

namespace ibr::render_bench {

// References blended by the shipped-depth configurations, and the spare
// ones given after them to fill what those do not see.
constexpr int kShippedDepthReferences = 6;
constexpr int kSpareReferences = 3;

struct Config {
  RenderMethod method;
  RenderOptions options;
  std::string params;          // as written to results.csv
  bool shipped_depth = false;  // the references carry the depth maps computed once
};

// How the references' own depth maps came out.
struct ReferenceDepthStats {
  double ms_per_reference = 0;  // to compute, all of a scene's over its count
  double ms_at_640x480 = 0;     // one reference's EstimateReferenceDepth at 640x480
  struct Accuracy {             // of that reference's map (or all, at 640x480)
    double within_1_percent = 0, confident = 0, confident_within_1_percent = 0;
  };
  Accuracy at_640x480;
  double within_1_percent = 0;            // share of surface pixels within 1% of the truth
  double confident = 0;                   // share of surface pixels with confidence > 0
  double confident_within_1_percent = 0;  // of those, within 1%
  // Share of surface pixels whose shipped depth (confidence > 0) is within
  // 1% of the truth: the density target.
  double dense_within_1_percent = 0;
  double estimated = 0, fused = 0, completed = 0;  // shares of surface pixels shipped so
  double background_confident = 0;        // share of background pixels with confidence > 0
};

struct Row {
  std::string scene;
  Config config;
  double ms = 0, psnr = 0, ssim = 0, coverage = 0;  // PSNR and SSIM over the whole image
  double psnr_covered = 0;                          // PSNR over the pixels some reference sees
  double depth_right = 0;  // share of pixels whose depth is within 2 px of parallax of the truth
};

// summary.md: per scene, the methods against each other and the targets,
// each met or not, then every row.
std::string Summary(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                    const std::map<std::string, ReferenceDepthStats>& depth_stats,
                    const RenderBenchOptions& o, int width, int height, int targets);

}  // namespace ibr::render_bench

#endif  // IBR_BENCH_INTERNAL_RENDER_BENCH_ROWS_H_
