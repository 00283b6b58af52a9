#ifndef IBR_BENCH_BENCH_SCENE_H_
#define IBR_BENCH_BENCH_SCENE_H_

// The scenes the benchmarks run on, made one way: a built-in preset
// (scene/io/synth.h) either written as a scene directory, with its depth maps
// and shards where asked for (the swarm benchmarks serve it), or rendered in
// memory with its true depth (the render benchmarks draw from it).

#include <cstddef>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "render/reference_depth.h"
#include "render/renderer.h"
#include "scene/io/synth.h"
#include "scene/scene.h"

namespace ibr {

struct BenchSceneOptions {
  std::string preset = "corridor";  // a SynthPresetNames() name
  int width = 160;                  // pixels
  int height = 120;                 // pixels
  std::filesystem::path out;        // the scene directory, written anew
  bool depth = false;               // also every reference's depth map (ComputeSceneDepth)
  std::filesystem::path shards;     // gets shard-0 ... shard-<shard_peers - 1>; empty: none
  int shard_peers = 0;              // shards, when `shards` is set
  int replication = 1;              // shards holding each image
};

// A scene directory written by WriteBenchScene, loaded.
struct BenchScene {
  int width = 0, height = 0;     // of the images, pixels
  std::filesystem::path dir;     // the whole scene
  std::filesystem::path shards;  // its shards; empty: none
  SceneManifest manifest;
  std::string id;  // SceneIdOf(manifest)
};

// A swarm benchmark's scene: the corridor at `width` x `height` in
// `work`/scene, split into `peers` shards in `work`/shards, each image on
// `replication` of them.
BenchSceneOptions SwarmSceneOptions(const std::filesystem::path& work, int width, int height,
                                    int peers, int replication);

// The preset synthesised with one ray per pixel (the swarm benchmarks move
// its bytes, they do not look at them) into `options.out`, then its depth
// maps and shards as asked for.
absl::StatusOr<BenchScene> WriteBenchScene(const BenchSceneOptions& options);

// References of a preset rendered in memory: ReferenceViews (ids 1, 2, ...
// in the preset's order) and their true depth (0 where no surface).
struct SynthReferences {
  std::vector<ReferenceView> views;
  std::vector<cv::Mat> true_depth;  // one per view
};

// The preset's references `indices` (empty: all), each ray-cast with
// `supersample` rays per pixel along each axis and its photometry.
SynthReferences RenderSynthReferences(const SynthPreset& preset, int supersample,
                                      const std::vector<size_t>& indices = {});

// The depth range of a true depth map widened by 5% each way (its
// background, 0, left out): where a depth search looks.
DepthRange SearchRangeOf(const cv::Mat& true_depth);

// A rendered reference as the depth estimation takes it: its grey levels
// and SearchRangeOf(its true depth).
DepthView DepthViewOf(const Camera& camera, const cv::Mat& bgr, const cv::Mat& true_depth);

// Every view's depth map from its own pixels against its neighbours, then the
// consistency check over all of them (ApplyGeometricConsistency, or for
// PatchMatch RefineWithGeometricConsistency), as `ibr scene depth` computes
// them; a view with no neighbour of enough parallax keeps an empty map.
std::vector<ReferenceDepth> EstimateDepthMaps(const std::vector<DepthView>& views,
                                              const ReferenceDepthOptions& options = {});

}  // namespace ibr

#endif  // IBR_BENCH_BENCH_SCENE_H_
