// Google Benchmark micro-benchmarks of the inner loops:
//   build/bench/ibr_microbench [--benchmark_filter=REGEX]
// The test suite runs each once (--benchmark_min_time=0) as a smoke test.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <random>

#include "absl/strings/str_cat.h"
#include "bench/bench_scene.h"
#include "render/depth_warp.h"
#include "render/epipolar.h"
#include "render/reference_depth.h"
#include "render/renderer.h"
#include "render/scene_depth.h"
#include "scene/io/synth.h"
#include "scene/ranking.h"

namespace ibr {
namespace {

Camera Reference(double x) {
  Rigid3d pose;
  pose.translation = Eigen::Vector3d(-x, 0, 0);
  return Camera(Intrinsics{576, 576, 320, 240, 640, 480}, pose);
}

// One hypothesis as a full transfer: a 3x3 product and a division.
void BM_EpipolarTransfer(benchmark::State& state) {
  const EpipolarGeometry geometry(Reference(0), Reference(0.5));
  const Eigen::Vector2d pixel(200.5, 100.5);
  double depth = 2.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(geometry.Transfer(pixel, depth));
    depth += 1e-3;
  }
}
BENCHMARK(BM_EpipolarTransfer);

// One hypothesis stepped along the segment: three adds and a division.
void BM_EpipolarStep(benchmark::State& state) {
  const EpipolarGeometry geometry(Reference(0), Reference(0.5));
  const auto segment = *geometry.SegmentOf({200.5, 100.5}, 2.0, 20.0);
  Eigen::Vector3d h = segment.At(segment.s_min);
  const Eigen::Vector3d step = 1e-6 * segment.b;
  for (auto _ : state) {
    h += step;
    benchmark::DoNotOptimize(Eigen::Vector2d(h.x() / h.z(), h.y() / h.z()));
  }
}
BENCHMARK(BM_EpipolarStep);

// Ranking all references for a viewpoint (the buffer manager does it per step).
void BM_Ranking(benchmark::State& state) {
  std::mt19937 rng(1);
  std::vector<ReferencePose> references;
  for (int i = 0; i < state.range(0); ++i) {
    references.push_back({Eigen::Vector3d(rng() % 1000 * 0.1, 0, 0), Eigen::Vector3d::UnitZ()});
  }
  Viewpoint view;
  for (auto _ : state) {
    view.position.x() += 0.01;
    benchmark::DoNotOptimize(Ranking(view, references, InverseDistanceWeight));
  }
}
BENCHMARK(BM_Ranking)->Arg(50)->Arg(1000);

// Whole renderings of a 160x120 corridor target, per method.
void BM_Render(benchmark::State& state) {
  static const SynthPreset preset = *MakeSynthPreset("corridor", 160, 120);
  static const std::vector<ReferenceView> refs = [] {
    std::vector<ReferenceView> out;
    for (int i : {6, 7, 8}) {
      ReferenceView view{ImageId(static_cast<uint32_t>(i)), preset.references[i].camera, {}};
      RenderSynthView(*preset.world, view.camera, 1, &view.bgr, nullptr);
      out.push_back(view);
    }
    return out;
  }();
  const Camera& target = preset.targets[3].camera;
  RenderOptions options;
  options.method = static_cast<RenderMethod>(state.range(0));
  options.occlusion = state.range(1) != 0;
  options.depth_range = {2.0, 16.0};
  cv::Mat ignored;
  RenderSynthView(*preset.world, target, 1, &ignored, &options.oracle_depth);
  for (auto _ : state) benchmark::DoNotOptimize(RenderView(target, refs, options));
  state.SetLabel(absl::StrCat(RenderMethodName(options.method),
                              options.occlusion ? "" : ", no occlusion test"));
}
BENCHMARK(BM_Render)
    ->Args({static_cast<int>(RenderMethod::kEpipolar), 1})
    ->Args({static_cast<int>(RenderMethod::kPlaneSweep), 1})
    ->Args({static_cast<int>(RenderMethod::kOracle), 1})
    ->Args({static_cast<int>(RenderMethod::kOracle), 0})
    ->Unit(benchmark::kMillisecond);

// The texture mapping alone, of the same target with its true depth, from
// the best k references (any number: past 8 too).
void BM_BlendWithDepth(benchmark::State& state) {
  static const SynthPreset preset = *MakeSynthPreset("corridor", 160, 120);
  const Camera& target = preset.targets[3].camera;
  std::vector<Camera> cameras;
  for (const NamedCamera& reference : preset.references) cameras.push_back(reference.camera);
  std::vector<ReferenceView> refs;
  for (size_t i : SelectReferences(target, cameras, static_cast<int>(state.range(0)), 6.0)) {
    ReferenceView view{ImageId(static_cast<uint32_t>(i + 1)), cameras[i], {}};
    RenderSynthView(*preset.world, view.camera, 1, &view.bgr, nullptr);
    refs.push_back(view);
  }
  cv::Mat depth, ignored, bgr, coverage;
  RenderSynthView(*preset.world, target, 1, &ignored, &depth);
  RenderOptions options;
  options.occlusion = state.range(1) != 0;
  for (auto _ : state) BlendWithDepth(target, refs, depth, options, &bgr, &coverage);
  state.SetLabel(
      absl::StrCat(refs.size(), " references", options.occlusion ? "" : ", no occlusion test"));
}
BENCHMARK(BM_BlendWithDepth)
    ->Args({3, 0})
    ->Args({10, 0})
    ->Args({3, 1})
    ->Args({10, 1})
    ->Unit(benchmark::kMillisecond);

// A 640x480 `forward` scene's references with their true depth (as a scene
// ships it, confidence 1) and a target's true depth, for the depth method.
struct ForwardAt640x480 {
  SynthPreset preset = *MakeSynthPreset("forward", 640, 480);
  std::vector<ReferenceView> refs;  // best first for the target
  Camera target;
  cv::Mat target_depth;
  ForwardAt640x480() {
    target = preset.targets[0].camera;
    std::vector<Camera> cameras;
    for (const NamedCamera& reference : preset.references) cameras.push_back(reference.camera);
    SynthReferences best =
        RenderSynthReferences(preset, 1, SelectReferences(target, cameras, 9, 3.0));
    for (size_t k = 0; k < best.views.size(); ++k) {
      ReferenceView& view = best.views[k];
      view.depth = best.true_depth[k];
      view.confidence = cv::Mat::ones(view.depth.size(), CV_32FC1);
      DeriveMeshDepth(view);
      refs.push_back(view);
    }
    cv::Mat ignored;
    RenderSynthView(*preset.world, target, 1, &ignored, &target_depth);
  }
};

// The same view with the maps a scene ships: every reference's depth
// estimated from its own pixels against its neighbours among all the
// scene's references, the consistency check, fusion and completion over
// them, quantised
// (ShippedDepthMap), as `ibr scene depth` and `ibr bench render` do. Not the
// truth's large clean planes: noisier, with holes where confidence is low,
// so the rasteriser draws more of its cells one by one and the later maps
// fill more.
struct ForwardShippedAt640x480 : ForwardAt640x480 {
  ForwardShippedAt640x480() {
    const SynthReferences all = RenderSynthReferences(preset, 1);
    std::vector<DepthView> views;
    for (size_t i = 0; i < all.views.size(); ++i) {
      views.push_back(DepthViewOf(all.views[i].camera, all.views[i].bgr, all.true_depth[i]));
    }
    const std::vector<ReferenceDepth> maps = EstimateDepthMaps(views);
    for (ReferenceView& view : refs) {
      const size_t i = view.id.value() - 1;
      const DepthMap shipped = ShippedDepthMap(maps[i], views[i].depth_range);
      view.depth = shipped.depth;
      view.confidence = shipped.confidence;
      view.provenance = shipped.provenance;
      DeriveMeshDepth(view);
    }
  }
};

// The depth method against the oracle's texture pass at 640x480: args are
// the method, the references blended and the spare ones after them (which
// fill only what those do not see). The oracle with 6 + 3 is the depth
// method's own blend with the true depth: their difference is what getting
// the depth from the maps costs.
template <typename Scene>
void BM_RenderDepth640x480(benchmark::State& state) {
  static const Scene scene;
  RenderOptions options;
  options.method = static_cast<RenderMethod>(state.range(0));
  options.refs = static_cast<int>(state.range(1));
  options.depth_range = {1.0, 20.0};
  options.oracle_depth = scene.target_depth;
  const int spare = static_cast<int>(state.range(2));
  std::vector<ReferenceView> refs = scene.refs;
  refs.resize(std::min(refs.size(), static_cast<size_t>(options.refs + spare)));
  for (auto _ : state) benchmark::DoNotOptimize(RenderView(scene.target, refs, options));
  state.SetLabel(absl::StrCat(RenderMethodName(options.method), ", ", options.refs, " (+", spare,
                              " spare) references"));
}
// The rows of both scenes: the oracle with 3 and with 6 + 3 references,
// `depth` with 3 + 3 and 6 + 3.
void DepthRows(benchmark::internal::Benchmark* b) {
  b->Args({static_cast<int>(RenderMethod::kOracle), 3, 0})
      ->Args({static_cast<int>(RenderMethod::kOracle), 6, 3})
      ->Args({static_cast<int>(RenderMethod::kDepth), 3, 3})
      ->Args({static_cast<int>(RenderMethod::kDepth), 6, 3})
      ->Unit(benchmark::kMillisecond);
}
BENCHMARK_TEMPLATE(BM_RenderDepth640x480, ForwardAt640x480)->Apply(DepthRows);
BENCHMARK_TEMPLATE(BM_RenderDepth640x480, ForwardShippedAt640x480)->Apply(DepthRows);

// The depth method's rasterisation alone at 640x480: the first `maps` of the
// 6 + 3 meshes (arg 1; each reference's MeshDepth, as the renderer draws
// them) in turn into the target (RasteriseInTurn), every cell drawn as its
// own two triangles (arg 0 = 0) or planar squares as two (1, the default).
template <typename Scene>
void BM_RasteriseInTurn640x480(benchmark::State& state) {
  static const Scene scene;
  std::vector<DepthMapView> maps;
  for (size_t i = 0; i < std::min(scene.refs.size(), static_cast<size_t>(state.range(1))); ++i) {
    maps.push_back({scene.refs[i].camera, scene.refs[i].mesh_depth, {}});
  }
  DepthWarpOptions options;
  if (state.range(0) == 0) options.planar_tolerance = 0;
  cv::Mat depth(scene.target.height(), scene.target.width(), CV_32FC1);
  for (auto _ : state) {
    depth.setTo(0.0f);
    RasteriseInTurn(scene.target, maps, options, depth);
    benchmark::DoNotOptimize(depth.data);
  }
  state.SetLabel(absl::StrCat(state.range(0) == 0 ? "every cell" : "planar squares whole", ", ",
                              maps.size(), " maps"));
}
BENCHMARK_TEMPLATE(BM_RasteriseInTurn640x480, ForwardAt640x480)
    ->Args({0, 9})
    ->Args({1, 9})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BM_RasteriseInTurn640x480, ForwardShippedAt640x480)
    ->Args({0, 9})
    ->Args({1, 9})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);

// One reference's depth precompute at 640x480, the size its target is stated
// for (docs/benchmarks.md), against its best 4 neighbours.
void BM_EstimateReferenceDepth640x480(benchmark::State& state) {
  static const ForwardAt640x480 scene;
  std::vector<DepthView> views;
  for (const ReferenceView& ref : scene.refs) {
    cv::Mat grey;
    cv::cvtColor(ref.bgr, grey, cv::COLOR_BGR2GRAY);
    DepthView view{ref.camera, {}, {}};
    grey.convertTo(view.grey, CV_32F);
    double lo, hi;
    cv::minMaxLoc(ref.depth, &lo, &hi);
    view.depth_range = {lo / 1.05, hi * 1.05};
    views.push_back(view);
  }
  ReferenceDepthOptions options;
  options.coarse_levels = static_cast<int>(state.range(0));
  const std::vector<int> neighbours = SelectDepthNeighbours(views, 0, options.neighbours);
  for (auto _ : state) {
    benchmark::DoNotOptimize(EstimateReferenceDepth(views, 0, neighbours, options));
  }
  state.SetLabel(absl::StrCat(options.coarse_levels, " coarse levels"));
}
BENCHMARK(BM_EstimateReferenceDepth640x480)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// The same reference's map by PatchMatch (ReferenceDepthOptions::estimator),
// before the geometric consistency step that needs every map.
void BM_PatchMatch640x480(benchmark::State& state) {
  static const ForwardAt640x480 scene;
  std::vector<DepthView> views;
  for (const ReferenceView& ref : scene.refs) {
    cv::Mat grey;
    cv::cvtColor(ref.bgr, grey, cv::COLOR_BGR2GRAY);
    DepthView view{ref.camera, {}, {}};
    grey.convertTo(view.grey, CV_32F);
    double lo, hi;
    cv::minMaxLoc(ref.depth, &lo, &hi);
    view.depth_range = {lo / 1.05, hi * 1.05};
    views.push_back(view);
  }
  ReferenceDepthOptions options;
  options.estimator = DepthEstimator::kPatchMatch;
  const std::vector<int> neighbours = SelectDepthNeighbours(views, 0, options.neighbours);
  for (auto _ : state) {
    benchmark::DoNotOptimize(EstimateReferenceDepth(views, 0, neighbours, options));
  }
}
BENCHMARK(BM_PatchMatch640x480)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ibr

BENCHMARK_MAIN();
