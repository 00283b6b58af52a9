#include "bench/render_bench.h"

#include <algorithm>
#include <chrono>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "bench/bench_scene.h"
#include "bench/internal/render_bench_rows.h"
#include "bench/plot.h"
#include "bench/report.h"
#include "common/fs.h"
#include "common/progress.h"
#include "common/stats.h"
#include "common/status.h"
#include "render/metrics.h"
#include "render/reference_depth.h"
#include "render/renderer.h"
#include "render/scene_depth.h"
#include "scene/io/depth_io.h"
#include "scene/io/synth.h"

namespace ibr {
namespace render_bench {
namespace {

namespace fs = std::filesystem;

// The share of pixels whose depth moves them by at most 2 px, at the largest
// baseline of the references used, from where the true depth would put them.
double DepthRight(const cv::Mat& depth, const cv::Mat& truth, const Camera& target,
                  const std::vector<ReferenceView>& refs) {
  if (depth.empty()) return 0;
  double baseline = 0;
  for (const ReferenceView& ref : refs) {
    baseline = std::max(baseline, (ref.camera.Center() - target.Center()).norm());
  }
  const double parallax = std::max(target.intrinsics().fx, target.intrinsics().fy) * baseline;
  int right = 0;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const double d = depth.at<float>(r, c), t = truth.at<float>(r, c);
      right += d > 0 && t > 0 && std::abs(1 / d - 1 / t) * parallax <= 2;
    }
  }
  return static_cast<double>(right) / static_cast<double>(depth.total());
}

// Every parameter of an epipolar configuration, as results.csv shows it:
// step=coarse>finest, samples=coarse+refined.
std::string EpipolarParams(const RenderOptions& o) {
  return absl::StrFormat(
      "step=%d>%d;samples=%d+%d;patch=%d;cost=%s;smooth=%g;jump=%g;%s%s%s%srefs=%d", o.mesh_step,
      o.min_step, o.depth_samples, o.refine_samples, o.patch_radius, MatchCostName(o.match_cost),
      o.smoothness, o.jump_px, o.inverse_depth ? "" : "depth-uniform;",
      o.textureless_std > 0 ? "" : "no-textureless-skip;", o.occlusion ? "occlusion;" : "",
      o.consistency > 0 ? absl::StrFormat("consistency=%g;", o.consistency) : "", o.refs);
}

}  // namespace

std::vector<Config> Configs(bool quick) {
  std::vector<Config> configs;
  auto add = [&](RenderMethod method, RenderOptions o, std::string params) {
    o.method = method;
    configs.push_back({method, o, std::move(params)});
  };
  const RenderOptions base;
  // With the references' depth maps, computed once per scene, blending
  // kShippedDepthReferences: each reference's own depth says what it sees, so
  // more of them average noise without ghosting, but blur more where the
  // depth is off. The rows with 3 and 4, and with 6 without exposure
  // compensation, show that trade, and the row at depth_scale 2 the one of
  // rasterising the maps at half size (docs/benchmarks.md has the figures).
  RenderOptions shipped = base;
  shipped.refs = kShippedDepthReferences;
  auto shipped_params = [](const RenderOptions& o) {
    return absl::StrFormat(
        "refs=%d;spare=%d;%s%sshipped-depth", o.refs, kSpareReferences,
        o.compensate_exposure ? "" : "no-exposure-compensation;",
        o.depth_scale == 1 ? "" : absl::StrFormat("depth-scale=%d;", o.depth_scale));
  };
  for (RenderMethod method : {RenderMethod::kDepth, RenderMethod::kAuto}) {
    add(method, shipped, shipped_params(shipped));
    configs.back().shipped_depth = true;
  }
  RenderOptions three = shipped, four = shipped;
  three.refs = 3;
  four.refs = 4;
  RenderOptions uncompensated = shipped, half_size = shipped;
  uncompensated.compensate_exposure = false;
  half_size.depth_scale = 2;
  for (const RenderOptions& o : {three, four, uncompensated, half_size}) {
    add(RenderMethod::kDepth, o, shipped_params(o));
    configs.back().shipped_depth = true;
  }
  // The oracle with the shipped-depth rows' own blend (the same references,
  // each one's depth for its occlusion test, the spare ones into what those
  // leave): what that blend gives with the true depth of the target.
  add(RenderMethod::kOracle, shipped, shipped_params(shipped));
  configs.back().shipped_depth = true;
  add(RenderMethod::kNearest, base, "refs=1");
  add(RenderMethod::kHomography, base, "refs=3");
  add(RenderMethod::kOracle, base, "refs=3");
  RenderOptions occluding = base;
  occluding.occlusion = true;
  add(RenderMethod::kOracle, occluding, "refs=3;occlusion");
  RenderOptions consistent = base;
  consistent.consistency = 10;
  add(RenderMethod::kOracle, consistent, "refs=3;consistency=10");
  // The defaults with one change each (a full grid would take hours).
  auto epipolar = [&](auto change) {
    RenderOptions o = base;
    change(o);
    add(RenderMethod::kEpipolar, o, EpipolarParams(o));
  };
  epipolar([](RenderOptions&) {});
  if (!quick) {
    for (auto [coarse, finest] :
         {std::pair{4, 4}, {8, 8}, {16, 16}, {8, 4}, {16, 8}, {32, 4}, {32, 8}}) {
      epipolar([&](RenderOptions& o) { o.mesh_step = coarse, o.min_step = finest; });
    }
    for (int n : {32, 128}) epipolar([&](RenderOptions& o) { o.depth_samples = n; });
    for (int n : {6, 24}) epipolar([&](RenderOptions& o) { o.refine_samples = n; });
    for (int r : {1, 3}) epipolar([&](RenderOptions& o) { o.patch_radius = r; });
    for (auto cost : {RenderOptions::MatchCost::kZncc, RenderOptions::MatchCost::kCensus}) {
      epipolar([&](RenderOptions& o) { o.match_cost = cost; });
    }
    for (double p : {0.0, 0.5, 2.0, 4.0}) epipolar([&](RenderOptions& o) { o.smoothness = p; });
    for (double j : {0.5, 2.0}) epipolar([&](RenderOptions& o) { o.jump_px = j; });
    epipolar([](RenderOptions& o) { o.inverse_depth = false; });
    epipolar([](RenderOptions& o) { o.textureless_std = 0; });
    epipolar([](RenderOptions& o) { o.occlusion = true; });
    epipolar([](RenderOptions& o) { o.consistency = 10; });
    epipolar([](RenderOptions& o) { o.consistency = 10, o.refs = 2; });
    for (int k : {2, 4}) epipolar([&](RenderOptions& o) { o.refs = k; });
  }
  const std::vector<int> planes = quick ? std::vector<int>{24} : std::vector<int>{24, 48, 96};
  const std::vector<int> windows = quick ? std::vector<int>{7} : std::vector<int>{5, 9};
  for (int n : planes) {
    for (int w : windows) {
      RenderOptions o = base;
      o.planes = n;
      o.window = w;
      add(RenderMethod::kPlaneSweep, o, absl::StrFormat("planes=%d;window=%d;refs=3", n, w));
    }
  }
  if (!quick) {  // the blending options the mesh gets, for a baseline as strong
    RenderOptions o = base;
    o.planes = 96;
    o.window = 9;
    o.consistency = 10;
    add(RenderMethod::kPlaneSweep, o, "planes=96;window=9;consistency=10;refs=3");
  }
  return configs;
}

namespace {

// Pixels of depth maps against the truth: the surface (true depth > 0) and
// the background apart.
struct DepthCounts {
  double surface = 0, within = 0, confident = 0, confident_within = 0;  // surface pixels
  double estimated = 0, fused = 0, completed = 0;                       // surface pixels
  double background = 0, background_confident = 0;

  // `map`'s pixels: within 1% of `truth`, confident (confidence > 0), both;
  // by provenance.
  void Add(const ReferenceDepth& map, const cv::Mat& truth) {
    const DepthMap provenance{map.depth, map.confidence, map.provenance};
    for (int r = 0; r < truth.rows; ++r) {
      for (int c = 0; c < truth.cols; ++c) {
        const float t = truth.at<float>(r, c);
        const bool sure = map.confidence.at<float>(r, c) > 0;
        if (!(t > 0)) {
          ++background;
          background_confident += sure;
          continue;
        }
        const bool right = std::abs(map.depth.at<float>(r, c) - t) <= 0.01f * t;
        ++surface;
        within += right;
        confident += sure;
        confident_within += right && sure;
        if (!sure) continue;
        const DepthProvenance from = ProvenanceAt(provenance, r, c);
        estimated += from == DepthProvenance::kEstimated;
        fused += from == DepthProvenance::kFused;
        completed += from == DepthProvenance::kCompleted;
      }
    }
  }
};

// The map as a scene ships it (ShippedDepthMap), so that the bench measures
// what users get.
ReferenceDepth AsShipped(const ReferenceDepth& map, const DepthRange& range) {
  const DepthMap shipped = ShippedDepthMap(map, range);
  return {shipped.depth, shipped.confidence, shipped.provenance, map.neighbours, map.planes};
}

// Every reference's depth map from its own pixels (render/reference_depth.h),
// timed, and how it compares with the truth (before quantisation); what the
// renderer gets is the map as shipped (AsShipped).
void ComputeReferenceDepth(const std::vector<cv::Mat>& truth, SceneData& data) {
  std::vector<DepthView> views;
  for (size_t i = 0; i < data.refs.size(); ++i) {
    views.push_back(DepthViewOf(data.refs[i].camera, data.refs[i].bgr, truth[i]));
  }
  const auto start = std::chrono::steady_clock::now();
  data.ref_depth = EstimateDepthMaps(views);
  data.depth_stats.ms_per_reference =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() /
      static_cast<double>(views.size());
  data.shipped.clear();
  data.mesh_depth.clear();
  data.seen_mesh_depth.clear();
  for (size_t i = 0; i < views.size(); ++i) {
    data.shipped.push_back(AsShipped(data.ref_depth[i], views[i].depth_range));
    ReferenceView view(data.refs[i].id, data.refs[i].camera, {}, data.shipped[i].depth,
                       data.shipped[i].confidence);
    view.provenance = data.shipped[i].provenance;
    DeriveMeshDepth(view);
    data.mesh_depth.push_back(view.mesh_depth);
    data.seen_mesh_depth.push_back(view.seen_mesh_depth);
  }
  DepthCounts counts;
  for (size_t i = 0; i < views.size(); ++i) {
    if (!data.ref_depth[i].depth.empty()) counts.Add(data.ref_depth[i], truth[i]);
  }
  data.depth_stats.within_1_percent = counts.surface > 0 ? counts.within / counts.surface : 0;
  data.depth_stats.confident = counts.surface > 0 ? counts.confident / counts.surface : 0;
  data.depth_stats.confident_within_1_percent =
      counts.confident > 0 ? counts.confident_within / counts.confident : 0;
  if (counts.surface > 0) {
    data.depth_stats.dense_within_1_percent = counts.confident_within / counts.surface;
    data.depth_stats.estimated = counts.estimated / counts.surface;
    data.depth_stats.fused = counts.fused / counts.surface;
    data.depth_stats.completed = counts.completed / counts.surface;
  }
  data.depth_stats.background_confident =
      counts.background > 0 ? counts.background_confident / counts.background : 0;
}

}  // namespace

std::optional<PrecomputeCase> MakePrecomputeCase(const std::string& name, int width, int height) {
  const SynthPreset preset = *MakeSynthPreset(name, width, height);
  const ReferenceDepthOptions options;
  PrecomputeCase c;
  for (const NamedCamera& reference : preset.references) {
    c.views.push_back({reference.camera, {}, {1, 2}});
  }
  auto render = [&](int i, cv::Mat* depth) {
    cv::Mat bgr, grey;
    RenderSynthView(*preset.world, c.views[i].camera, 2, &bgr, depth,
                    preset.references[i].photometry);
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(c.views[i].grey, CV_32F);
  };
  render(0, &c.truth);
  c.views[0].depth_range = SearchRangeOf(c.truth);
  c.neighbours = SelectDepthNeighbours(c.views, 0, options.neighbours);
  if (c.neighbours.empty()) return std::nullopt;
  cv::Mat depth;
  for (int n : c.neighbours) render(n, &depth);
  return c;
}

double TimePrecompute(const PrecomputeCase& c, ReferenceDepthStats::Accuracy* stats) {
  std::vector<double> times;
  absl::StatusOr<ReferenceDepth> map;
  for (int run = 0; run < 3; ++run) {
    const auto start = std::chrono::steady_clock::now();
    map = EstimateReferenceDepth(c.views, 0, c.neighbours, ReferenceDepthOptions());
    if (!map.ok()) return 0;
    times.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
  }
  if (stats != nullptr) {
    DepthCounts counts;
    counts.Add(*map, c.truth);
    stats->within_1_percent = counts.surface > 0 ? counts.within / counts.surface : 0;
    stats->confident = counts.surface > 0 ? counts.confident / counts.surface : 0;
    stats->confident_within_1_percent =
        counts.confident > 0 ? counts.confident_within / counts.confident : 0;
  }
  return Median(times);
}

SceneData MakeScene(const std::string& name, int width, int height, int max_targets) {
  SceneData data{
      *MakeSynthPreset(name, width, height), {1e300, 0}, {}, {}, {}, {}, {}, {}, {}, {}, {}};
  SynthReferences references = RenderSynthReferences(data.preset, 2);
  const std::vector<cv::Mat>& ref_truth = references.true_depth;
  for (const cv::Mat& depth : ref_truth) {
    const DepthRange range = SearchRangeOf(depth);
    data.range = {std::min(data.range.near, range.near), std::max(data.range.far, range.far)};
  }
  data.refs = std::move(references.views);
  ComputeReferenceDepth(ref_truth, data);
  if (width == 640 && height == 480) {
    data.depth_stats.ms_at_640x480 = data.depth_stats.ms_per_reference;
    data.depth_stats.at_640x480 = {data.depth_stats.within_1_percent, data.depth_stats.confident,
                                   data.depth_stats.confident_within_1_percent};
  } else {
    // One reference at 640x480, the size the precompute target is stated for
    // (the consistency check over all maps adds a few per cent and needs them all).
    const std::optional<PrecomputeCase> vga = MakePrecomputeCase(name, 640, 480);
    data.depth_stats.ms_at_640x480 =
        vga.has_value() ? TimePrecompute(*vga, &data.depth_stats.at_640x480) : 0;
  }
  // Targets spread over the preset's list.
  const int n = static_cast<int>(data.preset.targets.size());
  for (int i = 0; i < std::min(max_targets, n); ++i) {
    const NamedCamera& target = data.preset.targets[i * n / std::min(max_targets, n)];
    cv::Mat truth, depth;
    RenderSynthView(*data.preset.world, target.camera, 2, &truth, &depth, target.photometry);
    data.targets.push_back(target);
    data.truth.push_back(truth);
    data.depth.push_back(depth);
  }
  return data;
}

absl::StatusOr<Row> Measure(const SceneData& scene, const std::string& name, const Config& config,
                            int runs) {
  Row row{name, config};
  std::vector<Camera> cameras;
  for (const ReferenceView& ref : scene.refs) cameras.push_back(ref.camera);
  for (size_t t = 0; t < scene.targets.size(); ++t) {
    const Camera& target = scene.targets[t].camera;
    RenderOptions o = config.options;
    std::vector<ReferenceView> refs;
    // With shipped depth, kSpareReferences more after the blended ones:
    // `depth` fills from them what those do not see.
    const int k = config.method == RenderMethod::kNearest ? 1
                  : config.shipped_depth                  ? o.refs + kSpareReferences
                                                          : o.refs;
    const double focus = std::sqrt(scene.range.near * scene.range.far);  // as `ibr render`
    for (size_t i : SelectReferences(target, cameras, k, focus)) {
      refs.push_back(scene.refs[i]);
      if (config.shipped_depth) {
        refs.back().depth = scene.shipped[i].depth;
        refs.back().confidence = scene.shipped[i].confidence;
        refs.back().provenance = scene.shipped[i].provenance;
        refs.back().mesh_depth = scene.mesh_depth[i];
        refs.back().seen_mesh_depth = scene.seen_mesh_depth[i];
      }
    }
    o.depth_range = TargetDepthRange(scene.range, target, refs);  // as `ibr render` does
    // The true depth; the background (at infinity, depth 0 in the truth) at
    // the far end of the range, where every reference sees it too.
    o.oracle_depth = scene.depth[t].clone();
    o.oracle_depth.setTo(static_cast<float>(o.depth_range.far), scene.depth[t] == 0);
    absl::StatusOr<RenderResult> result;
    std::vector<double> times;
    for (int run = 0; run <= runs; ++run) {  // run 0 is the warm-up
      const auto start = std::chrono::steady_clock::now();
      result = RenderView(target, refs, o);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      if (!result.ok()) return Annotate(result.status(), name + " " + scene.targets[t].name);
      if (run > 0) times.push_back(ms);
    }
    row.ms += Median(times);
    row.psnr += Psnr(result->bgr, scene.truth[t]);
    row.psnr_covered += Psnr(result->bgr, scene.truth[t], result->coverage);
    row.ssim += Ssim(result->bgr, scene.truth[t]);
    row.coverage += Coverage(result->coverage);
    row.depth_right += DepthRight(result->depth, scene.depth[t], target, refs);
  }
  const double n = static_cast<double>(scene.targets.size());
  row.ms /= n;
  row.psnr /= n;
  row.psnr_covered /= n;
  row.ssim /= n;
  row.coverage /= n;
  row.depth_right /= n;
  return row;
}

namespace {

// The rows no other row of the same scene and method beats in both time and PSNR.
std::vector<Row> Frontier(std::vector<Row> rows) {
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.ms < b.ms; });
  std::vector<Row> frontier;
  double best = -1e300;
  for (const Row& r : rows) {
    if (r.psnr > best) {
      frontier.push_back(r);
      best = r.psnr;
    }
  }
  return frontier;
}

}  // namespace

BenchShape ShapeOf(const RenderBenchOptions& options) {
  return options.quick ? BenchShape{160, 120, 1, 1} : BenchShape{640, 480, 4, options.runs};
}

absl::Status Run(const RenderBenchOptions& options) {
  if (options.runs < 1) return absl::InvalidArgumentError("--runs must be at least 1");
  if (options.contention_only) return RunContentionOnly(options);
  const BenchShape shape = ShapeOf(options);
  const int width = shape.width, height = shape.height;
  const int targets = shape.targets;
  const int runs = shape.runs;
  RenderBenchOptions effective = options;
  effective.runs = runs;
  IBR_RETURN_IF_ERROR(CreateDirectories(options.out));

  const std::vector<Config> configs = Configs(options.quick);
  std::vector<std::string> scenes = SynthPresetNames();
  if (!options.scenes.empty()) {
    for (const std::string& name : options.scenes) {
      if (std::find(scenes.begin(), scenes.end(), name) == scenes.end()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "--scenes: unknown scene '", name, "' (known: ", absl::StrJoin(scenes, ", "), ")"));
      }
    }
    scenes = options.scenes;
  }
  std::vector<Row> rows;
  Progress progress("bench render");
  int done = 0;
  const int total = static_cast<int>(scenes.size() * configs.size());
  std::map<std::string, ReferenceDepthStats> depth_stats;
  std::optional<SceneData> contention_scene;  // kept for the contention rows
  for (const std::string& name : scenes) {
    SceneData scene = MakeScene(name, width, height, targets);
    depth_stats[name] = scene.depth_stats;
    const bool any_depth = std::any_of(scene.ref_depth.begin(), scene.ref_depth.end(),
                                       [](const ReferenceDepth& d) { return !d.depth.empty(); });
    for (const Config& config : configs) {
      progress.Update(++done, total);
      if (config.shipped_depth && !any_depth) continue;  // no parallax to compute depth from
      IBR_ASSIGN_OR_RETURN(Row row, Measure(scene, name, config, runs));
      rows.push_back(row);
    }
    if (name == kContentionScene) contention_scene = std::move(scene);
  }
  const fs::path children = options.out / "contention-children";
  IBR_ASSIGN_OR_RETURN(
      const std::vector<ContentionRow> contention,
      MeasureContentionRows(options, contention_scene ? &*contention_scene : nullptr, children));
  std::error_code error;
  fs::remove_all(children, error);
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options.out / "contention.csv", ContentionCsv(contention)));

  // The columns other tools read; psnr and ssim over the whole image.
  Table csv({"scene", "method", "params", "ms", "psnr", "ssim", "coverage"});
  for (const Row& r : rows) {
    csv.AddRow({r.scene, RenderMethodName(r.config.method), r.config.params,
                absl::StrFormat("%.3f", r.ms), absl::StrFormat("%.3f", r.psnr),
                absl::StrFormat("%.4f", r.ssim), absl::StrFormat("%.4f", r.coverage)});
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options.out / "results.csv", csv.Csv()));
  std::vector<LineChart> panels;
  for (const std::string& scene : scenes) {
    LineChart chart{scene + ": PSNR against run time (best per method)",
                    "ms per view (log)",
                    "PSNR dB",
                    true,
                    {}};
    for (RenderMethod m :
         {RenderMethod::kNearest, RenderMethod::kHomography, RenderMethod::kEpipolar,
          RenderMethod::kPlaneSweep, RenderMethod::kOracle, RenderMethod::kDepth}) {
      std::vector<Row> of;
      for (const Row& r : rows) {
        if (r.scene == scene && r.config.method == m) of.push_back(r);
      }
      Series series{RenderMethodName(m), {}, {}};
      for (const Row& r : Frontier(of)) {
        series.points.emplace_back(std::max(r.ms, 1e-3), r.psnr);
        // What the point is, short: its first parameter (planes=24, refs=3, ...).
        series.labels.push_back(r.config.params.substr(0, r.config.params.find(';')));
      }
      chart.series.push_back(series);
    }
    panels.push_back(chart);
  }
  IBR_RETURN_IF_ERROR(WriteLineCharts(options.out / "pareto.png", panels));
  IBR_RETURN_IF_ERROR(
      WriteFileAtomic(options.out / "summary.md",
                      Summary(rows, scenes, depth_stats, effective, width, height, targets) +
                          ContentionSummary(contention, options.quick)));
  std::cout << "wrote results.csv, contention.csv, pareto.png, summary.md\n";
  return absl::OkStatus();
}

}  // namespace render_bench

absl::Status RunRenderBench(const RenderBenchOptions& options) {
  return render_bench::Run(options);
}

}  // namespace ibr
