#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/internal/render_bench_rows.h"
#include "bench/report.h"

namespace ibr::render_bench {
namespace {

// The lines of a scene's summary about the depth maps computed once per
// reference, and the depth targets, each met or not.
std::string ShippedDepthSummary(const std::vector<Row>& of, const std::string& scene,
                                const ReferenceDepthStats& stats, const Row& nearest,
                                const Row& oracle, int width, int height) {
  const Row* depth = nullptr;
  const Row* automatic = nullptr;
  const Row* same_blend = nullptr;  // the oracle with the same blend
  for (const Row& r : of) {
    // The default shipped-depth configuration's rows, not the trade's.
    if (!r.config.shipped_depth || r.config.options.refs != kShippedDepthReferences ||
        !r.config.options.compensate_exposure) {
      continue;
    }
    if (r.config.method == RenderMethod::kDepth) depth = &r;
    if (r.config.method == RenderMethod::kAuto) automatic = &r;
    if (r.config.method == RenderMethod::kOracle) same_blend = &r;
  }
  if (depth == nullptr || automatic == nullptr) {
    return "- shipped depth: none (no reference has a neighbour with parallax to compute its "
           "depth from).\n";
  }
  auto met = [](bool ok) { return ok ? "met" : "**not met**"; };
  const double per_vga = stats.ms_at_640x480;
  std::string md = absl::StrFormat(
      "- shipped depth, computed once: %.0f ms per %dx%d reference (one reference at 640x480: "
      "%.0f ms); of the references' surface pixels, %.1f%% shipped within 1%% of the true "
      "depth (%.1f%% estimated, %.1f%% fused, %.1f%% completed; %.1f%% of the shipped within "
      "1%%); %.2f%% of the background (no surface) given a depth. `depth` %.2f dB in %.1f ms, "
      "`auto` with it %.2f dB in %.1f ms (%s).\n",
      stats.ms_per_reference, width, height, per_vga, 100 * stats.dense_within_1_percent,
      100 * stats.estimated, 100 * stats.fused, 100 * stats.completed,
      100 * stats.confident_within_1_percent, 100 * stats.background_confident, depth->psnr,
      depth->ms, automatic->psnr, automatic->ms, RenderMethodName(automatic->config.method));
  // The geometry targets: density by scene (object's includes its background
  // in the denominator's complement, not in it: surface pixels only).
  const double dense_target = scene == "corridor" || scene == "orbit" ? 0.95 : 0.90;
  const double ms_per_vga = depth->ms * (640.0 * 480.0) / (static_cast<double>(width) * height);
  // The oracle `depth` is held to: the same blend with the true depth where
  // it ran (what `depth` would be with perfect maps), else the plain one.
  const Row& floor = same_blend != nullptr ? *same_blend : oracle;
  md += absl::StrFormat(
      "- geometry targets: shipped within 1%% >= %.0f%%: %s (%.1f%%); `depth` within 1.0 dB of "
      "the oracle (%s): %s (%+.2f); a view <= 15 ms per 640x480: %s (%.1f ms); precompute <= "
      "1.0 s per 640x480 reference: %s",
      100 * dense_target, met(stats.dense_within_1_percent >= dense_target),
      100 * stats.dense_within_1_percent, floor.config.params, met(depth->psnr >= floor.psnr - 1.0),
      depth->psnr - floor.psnr, met(ms_per_vga <= 15), ms_per_vga, met(per_vga <= 1000));
  if (same_blend != nullptr) {
    md += absl::StrFormat("; `depth` <= 1.5x the oracle's time with the same references: %s (%.2fx)",
                          met(depth->ms <= 1.5 * same_blend->ms), depth->ms / same_blend->ms);
  }
  md += ".\n";
  if (same_blend != nullptr) {
    md += absl::StrFormat(
        "- the same blend with the true depth of the target (oracle, %s): %.2f dB (%+.2f over "
        "nearest) in %.1f ms; `depth` %+.2f dB from it, in %.2fx its time (the rest is the "
        "rasterisation of the maps).\n",
        same_blend->config.params, same_blend->psnr, same_blend->psnr - nearest.psnr,
        same_blend->ms, depth->psnr - same_blend->psnr, depth->ms / same_blend->ms);
  }
  return md;
}

// A time ratio r (theirs / ours) in words: "<r>x faster" for r >= 1, else
// "<1/r>x slower" (a ratio under 1 is not "faster").
std::string FasterOrSlower(double ratio) {
  return ratio >= 1 ? absl::StrFormat("**%.1fx faster**", ratio)
                    : absl::StrFormat("%.1fx slower", 1 / ratio);
}

// The rows of one scene that its summary compares.
struct SceneBest {
  const Row* sweep = nullptr;          // plane sweep's best PSNR
  const Row* nearest = nullptr;        // nearest's best
  const Row* best_epipolar = nullptr;  // the epipolar configuration of the best PSNR
  const Row* oracle = nullptr;  // the time floor: the oracle with the others' default blending
  const Row* oracle_occlusion = nullptr;  // the oracle with the occlusion test
  const Row* fast = nullptr;  // the fastest epipolar within 0.5 dB of plane sweep; null: none
};

// The row of method `m` with the best PSNR; null where it did not run.
const Row* BestOf(const std::vector<Row>& of, RenderMethod m) {
  const Row* best = nullptr;
  for (const Row& r : of) {
    if (r.config.method == m && (best == nullptr || r.psnr > best->psnr)) best = &r;
  }
  return best;
}

SceneBest SceneBestOf(const std::vector<Row>& of) {
  SceneBest best;
  best.sweep = BestOf(of, RenderMethod::kPlaneSweep);
  best.nearest = BestOf(of, RenderMethod::kNearest);
  best.best_epipolar = BestOf(of, RenderMethod::kEpipolar);
  for (const Row& r : of) {
    if (r.config.method != RenderMethod::kOracle) continue;
    if (r.config.shipped_depth) continue;  // the shipped-depth blend's, in its own line
    if (r.config.options.occlusion) {
      best.oracle_occlusion = &r;
    } else if (r.config.options.consistency == 0) {
      best.oracle = &r;
    }
  }
  if (best.sweep == nullptr) return best;
  for (const Row& r : of) {
    if (r.config.method == RenderMethod::kEpipolar && r.psnr >= best.sweep->psnr - 0.5 &&
        (best.fast == nullptr || r.ms < best.fast->ms)) {
      best.fast = &r;
    }
  }
  return best;
}

// The methods against plane sweep, nearest and the oracle.
std::string MethodLines(const std::vector<Row>& of, const SceneBest& b) {
  const Row& sweep = *b.sweep;
  const Row& epipolar = *b.best_epipolar;
  std::string md = absl::StrFormat("- plane sweep, best PSNR: %.2f dB in %.1f ms (%s).\n",
                                   sweep.psnr, sweep.ms, sweep.config.params);
  if (b.fast != nullptr) {
    md += absl::StrFormat(
        "- fastest epipolar within 0.5 dB of it: %.2f dB in %.1f ms (%s): %s than plane "
        "sweep.\n",
        b.fast->psnr, b.fast->ms, b.fast->config.params, FasterOrSlower(sweep.ms / b.fast->ms));
  } else {
    md += absl::StrFormat(
        "- no epipolar configuration comes within 0.5 dB of it: the best is %.2f dB in %.1f ms "
        "(%s), %.2f dB short, %s than plane sweep.\n",
        epipolar.psnr, epipolar.ms, epipolar.config.params, sweep.psnr - epipolar.psnr,
        FasterOrSlower(sweep.ms / epipolar.ms));
  }
  md += absl::StrFormat("- nearest: %.2f dB; best epipolar %+.2f dB above it (%s).\n",
                        b.nearest->psnr, epipolar.psnr - b.nearest->psnr, epipolar.config.params);
  md += absl::StrFormat(
      "- oracle (the floor): %.2f dB in %.1f ms. Time as a multiple of the oracle's:",
      b.oracle->psnr, b.oracle->ms);
  for (RenderMethod m : {RenderMethod::kNearest, RenderMethod::kHomography, RenderMethod::kEpipolar,
                         RenderMethod::kPlaneSweep}) {
    const Row* r = m == RenderMethod::kEpipolar && b.fast ? b.fast : BestOf(of, m);
    if (r != nullptr)
      md += absl::StrFormat(" %s %.2fx;", RenderMethodName(m), r->ms / b.oracle->ms);
  }
  return md + "\n";
}

// The targets, each met or not, and what holds a missed one back.
std::string TargetLines(const SceneBest& b) {
  const Row& sweep = *b.sweep;
  const Row& epipolar = *b.best_epipolar;
  const Row& oracle = *b.oracle;
  const Row& nearest = *b.nearest;
  const Row* timed = b.fast != nullptr ? b.fast : b.best_epipolar;
  const double speedup = b.fast != nullptr ? sweep.ms / b.fast->ms : 0;
  const double over_oracle = timed->ms / oracle.ms;
  const double over_nearest = epipolar.psnr - nearest.psnr;
  std::string md = absl::StrFormat(
      "- targets: 10x plane sweep's speed at equal PSNR: %s (%.1fx); within 3x of the oracle's "
      "time: %s (%.2fx); 5 dB above nearest: %s (%+.2f dB; the oracle itself is %+.2f dB "
      "above it).\n",
      speedup >= 10 ? "met" : "**not met**", speedup, over_oracle <= 3 ? "met" : "**not met**",
      over_oracle, over_nearest >= 5 ? "met" : "**not met**", over_nearest,
      oracle.psnr - nearest.psnr);
  md += absl::StrFormat(
      "- depth within 2 px of parallax of the truth: best epipolar %.0f%% of the pixels, plane "
      "sweep's best %.0f%%.\n",
      100 * epipolar.depth_right, 100 * sweep.depth_right);
  if (speedup < 10 && b.fast != nullptr) {
    md += absl::StrFormat(
        "- held back (speed-up): the mesh's search takes %.1f ms of its %.1f ms, plane sweep's "
        "%.1f ms of %.1f ms; the blend both share is the rest.\n",
        b.fast->ms - oracle.ms, b.fast->ms, sweep.ms - oracle.ms, sweep.ms);
  }
  if (over_oracle > 3) {
    md += absl::StrFormat(
        "- held back (time against the oracle): the search itself takes %.1f ms, %.1fx the "
        "blend's %.1f ms.\n",
        timed->ms - oracle.ms, (timed->ms - oracle.ms) / oracle.ms, oracle.ms);
  }
  if (over_nearest < 5) {
    md += absl::StrFormat(
        "- held back (quality): with the true depth the same blend is %+.2f dB above nearest, so "
        "the loss is the depth's: the search is right on %.0f%% of the pixels, and plane sweep "
        "(%.0f%%) does no better; what remains is ambiguous texture (repetitive stripes and "
        "tiles, low-contrast noise) and points hidden from some of the references.\n",
        oracle.psnr - nearest.psnr, 100 * epipolar.depth_right, 100 * sweep.depth_right);
  }
  return md;
}

// Every row of a scene.
std::string RowsTable(const std::vector<Row>& of) {
  Table table({"method", "params", "ms", "PSNR", "PSNR covered", "SSIM", "coverage"});
  for (const Row& r : of) {
    table.AddRow({RenderMethodName(r.config.method), r.config.params, absl::StrFormat("%.1f", r.ms),
                  absl::StrFormat("%.2f", r.psnr), absl::StrFormat("%.2f", r.psnr_covered),
                  absl::StrFormat("%.3f", r.ssim), absl::StrFormat("%.3f", r.coverage)});
  }
  return table.Markdown();
}

// A scene's section of summary.md.
std::string SceneSummary(const std::vector<Row>& of, const std::string& scene,
                         const ReferenceDepthStats& depth_stats, int width, int height) {
  std::string md = absl::StrFormat("## %s\n\n", scene);
  const SceneBest b = SceneBestOf(of);
  if (b.sweep == nullptr || b.nearest == nullptr || b.best_epipolar == nullptr ||
      b.oracle == nullptr) {
    return md + "(not every method ran)\n\n";
  }
  md += MethodLines(of, b);
  md += ShippedDepthSummary(of, scene, depth_stats, *b.nearest, *b.oracle, width, height);
  if (b.oracle_occlusion != nullptr) {
    md += absl::StrFormat(
        "- oracle with the occlusion test: %.2f dB over %.1f%% of the view (without: %.1f%%): "
        "the rest is hidden from every reference used, or outside them.\n",
        b.oracle_occlusion->psnr, 100 * b.oracle_occlusion->coverage, 100 * b.oracle->coverage);
  }
  return md + TargetLines(b) + "\n\n" + RowsTable(of) + "\n";
}

}  // namespace

std::string Summary(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                    const std::map<std::string, ReferenceDepthStats>& depth_stats,
                    const RenderBenchOptions& o, int width, int height, int targets) {
  std::string md = absl::StrFormat(
      "# Run time against error: `ibr bench render%s`\n\n"
      "Built-in scenes at %dx%d, %d targets each (no target coincides with a reference), "
      "references chosen by angular weight. ms: the mean over targets of the median of %d "
      "timed runs after a warm-up, on this machine, 2 threads; PSNR (dB) and SSIM over the "
      "whole image (what an uncovered, black pixel costs counts), PSNR also over the covered "
      "pixels, coverage the share of pixels some reference sees, means over targets. "
      "All methods share the texture mapping; they differ in the depth they map with (the "
      "oracle uses the ground truth). The oracle is timed with the same blending as the "
      "others' defaults (no occlusion test); with the test it shows what the references see. "
      "The oracle's background (no depth in the truth) lies at the far end of the depth range. "
      "`shipped-depth` rows use the references' maps quantised as a scene ships them (16-bit "
      "inverse depth, 8-bit confidence).\n\n",
      o.quick ? " --quick" : "", width, height, targets, o.runs);
  if (o.quick) {
    md +=
        "**--quick**: tiny images, few configurations and one timed run each: this shows "
        "that the bench runs, not how fast the methods are. The speed figures in "
        "docs/benchmarks.md "
        "quotes come from the full run (`ibr bench render --out DIR`).\n\n";
  }
  for (const std::string& scene : scenes) {
    std::vector<Row> of;
    for (const Row& r : rows) {
      if (r.scene == scene) of.push_back(r);
    }
    md += SceneSummary(of, scene, depth_stats.at(scene), width, height);
  }
  return md;
}

}  // namespace ibr::render_bench
