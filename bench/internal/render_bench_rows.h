#ifndef IBR_BENCH_INTERNAL_RENDER_BENCH_ROWS_H_
#define IBR_BENCH_INTERNAL_RENDER_BENCH_ROWS_H_

// What `ibr bench render` measures, shared by the benchmark and its summary.

#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/render_bench.h"
#include "render/reference_depth.h"
#include "render/renderer.h"
#include "scene/io/synth.h"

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

// The image size, targets per scene and timed runs of a bench with `options`.
struct BenchShape {
  int width = 0, height = 0, targets = 0, runs = 0;
};
BenchShape ShapeOf(const RenderBenchOptions& options);

// The configurations the bench sweeps; --quick's are a few of them.
std::vector<Config> Configs(bool quick);

// A built-in scene rendered in memory with its true depth, and the depth maps
// of its references computed once.
struct SceneData {
  SynthPreset preset;
  DepthRange range;  // of the references, as `ibr scene synth` writes it
  std::vector<ReferenceView> refs;
  std::vector<NamedCamera> targets;
  std::vector<cv::Mat> truth, depth;
  std::vector<ReferenceDepth> ref_depth;  // computed once, as `ibr scene depth` would
  std::vector<ReferenceDepth> shipped;    // the same, quantised as a scene ships it
  std::vector<cv::Mat> mesh_depth;        // of each shipped map, as a viewer derives it
  std::vector<cv::Mat> seen_mesh_depth;   // the same (DeriveMeshDepth)
  ReferenceDepthStats depth_stats;
};

// Scene `name` at `width` x `height` with up to `max_targets` targets spread
// over its list.
SceneData MakeScene(const std::string& name, int width, int height, int max_targets);

// `config` on every target of `scene`: the mean over targets of the median of
// `runs` timed renders after a warm-up, and the error of the last.
absl::StatusOr<Row> Measure(const SceneData& scene, const std::string& name, const Config& config,
                            int runs);

// The depth precompute of one reference of a scene (its first), ready to
// time: every view it needs rendered, its neighbours chosen.
struct PrecomputeCase {
  std::vector<DepthView> views;
  std::vector<int> neighbours;
  cv::Mat truth;  // the reference's true depth
};

// The precompute of scene `name`'s first reference at `width` x `height`;
// nullopt where it has no neighbour with parallax.
std::optional<PrecomputeCase> MakePrecomputeCase(const std::string& name, int width, int height);

// The median of 3 runs of EstimateReferenceDepth on `c`, in ms, and how its
// map compares with the truth (before the consistency check) into `stats`
// where given; 0 where the estimate fails.
double TimePrecompute(const PrecomputeCase& c, ReferenceDepthStats::Accuracy* stats = nullptr);

// The built-in scene the contention rows render.
inline constexpr char kContentionScene[] = "corridor";

// A piece of work timed on a quiet machine and then beside busy processes.
struct ContentionRow {
  std::string policy;   // WaitPolicyInUse() of the process that ran it
  std::string process;  // "this": the bench's own; "child": an `ibr` it started with `policy`
  std::string work;     // "render" (the `depth` rows' configuration) or "precompute"
  std::string scene;    // kContentionScene
  int width = 0, height = 0;
  int busy = 0;  // busy processes beside it
  double quiet_ms = 0, contended_ms = 0;
};

// The contention rows of `scene` (kContentionScene at the bench's size, or
// null to make it): this process's, then those of one child `ibr` per policy
// compared (RunContentionOnly in each, with `work` for its output).
absl::StatusOr<std::vector<ContentionRow>> MeasureContentionRows(const RenderBenchOptions& options,
                                                                 const SceneData* scene,
                                                                 const std::filesystem::path& work);

// `ibr bench render --contention-only`: this process's contention rows alone,
// into options.out/contention.csv.
absl::Status RunContentionOnly(const RenderBenchOptions& options);

// contention.csv, and the section of summary.md about contention.
std::string ContentionCsv(const std::vector<ContentionRow>& rows);
std::string ContentionSummary(const std::vector<ContentionRow>& rows, bool quick);

// summary.md: per scene, the methods against each other and the targets,
// each met or not, then every row.
std::string Summary(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                    const std::map<std::string, ReferenceDepthStats>& depth_stats,
                    const RenderBenchOptions& o, int width, int height, int targets);

}  // namespace ibr::render_bench

#endif  // IBR_BENCH_INTERNAL_RENDER_BENCH_ROWS_H_
