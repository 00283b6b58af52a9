#include "bench/bench_scene.h"

#include <opencv2/imgproc.hpp>
#include <utility>

#include "common/status.h"
#include "render/patch_match.h"
#include "render/scene_depth.h"
#include "scene/io/shard.h"

namespace ibr {

BenchSceneOptions SwarmSceneOptions(const std::filesystem::path& work, int width, int height,
                                    int peers, int replication) {
  BenchSceneOptions options;
  options.width = width;
  options.height = height;
  options.out = work / "scene";
  options.shards = work / "shards";
  options.shard_peers = peers;
  options.replication = replication;
  return options;
}

absl::StatusOr<BenchScene> WriteBenchScene(const BenchSceneOptions& options) {
  SynthOptions synth;
  synth.preset = options.preset;
  synth.width = options.width;
  synth.height = options.height;
  synth.supersample = 1;
  synth.out = options.out;
  IBR_RETURN_IF_ERROR(WriteSynthScene(synth).status());
  if (options.depth) IBR_RETURN_IF_ERROR(ComputeSceneDepth(options.out, {}).status());
  if (!options.shards.empty()) {
    ShardOptions shard;
    shard.scene = options.out;
    shard.peers = options.shard_peers;
    shard.replication = options.replication;
    shard.out = options.shards;
    IBR_RETURN_IF_ERROR(WriteShards(shard).status());
  }
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(options.out));
  BenchScene bench;
  bench.width = options.width;
  bench.height = options.height;
  bench.dir = options.out;
  bench.shards = options.shards;
  bench.manifest = std::move(scene.manifest);
  bench.id = SceneIdOf(bench.manifest);
  return bench;
}

SynthReferences RenderSynthReferences(const SynthPreset& preset, int supersample,
                                      const std::vector<size_t>& indices) {
  std::vector<size_t> which = indices;
  if (which.empty()) {
    for (size_t i = 0; i < preset.references.size(); ++i) which.push_back(i);
  }
  SynthReferences references;
  for (size_t i : which) {
    const NamedCamera& reference = preset.references[i];
    ReferenceView view{ImageId(static_cast<uint32_t>(i + 1)), reference.camera, {}};
    cv::Mat depth;
    RenderSynthView(*preset.world, view.camera, supersample, &view.bgr, &depth,
                    reference.photometry);
    references.views.push_back(std::move(view));
    references.true_depth.push_back(std::move(depth));
  }
  return references;
}

DepthRange SearchRangeOf(const cv::Mat& true_depth) {
  double lo, hi;
  cv::minMaxLoc(true_depth, &lo, &hi, nullptr, nullptr, true_depth > 0);
  return {lo / 1.05, hi * 1.05};
}

DepthView DepthViewOf(const Camera& camera, const cv::Mat& bgr, const cv::Mat& true_depth) {
  cv::Mat grey, grey_f;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey_f, CV_32F);
  return {camera, grey_f, SearchRangeOf(true_depth)};
}

std::vector<ReferenceDepth> EstimateDepthMaps(const std::vector<DepthView>& views,
                                              const ReferenceDepthOptions& options,
                                              const DepthFusionOptions& fusion) {
  std::vector<ReferenceDepth> maps(views.size());
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    absl::StatusOr<ReferenceDepth> map = EstimateReferenceDepth(
        views, i, SelectDepthNeighbours(views, i, options.neighbours), options);
    if (map.ok()) maps[static_cast<size_t>(i)] = *std::move(map);
  }
  ApplyGeometricConsistency(views, maps, options);
  FuseAndCompleteDepthMaps(views, maps, fusion);
  return maps;
}

}  // namespace ibr
