#ifndef IBR_SCENE_IO_SHARD_H_
#define IBR_SCENE_IO_SHARD_H_

#include <filesystem>
#include <vector>

#include "absl/status/statusor.h"
#include "common/ids.h"
#include "scene/scene.h"

namespace ibr {

// Which images each of `peers` shards holds, each image on `replication`
// consecutive shards (round robin: the image at position i of the manifest is
// on shards i, i+1, ..., i+R-1 mod N), so every shard holds about R/N of the
// scene and neighbouring camera positions land on different peers.
// Requires 1 <= replication <= peers.
std::vector<std::vector<ImageId>> PlanShards(const SceneManifest& manifest, int peers,
                                             int replication);

struct ShardOptions {
  std::filesystem::path scene;  // a complete scene directory
  int peers = 3;                // number of shards
  int replication = 1;          // shards holding each image
  std::filesystem::path out;    // gets shard-0 ... shard-<peers-1>
  bool force = false;           // replace an existing `out`
};

// Writes `out/shard-<k>`, each a scene directory with the full manifest and its
// share of the images and their depth maps (hard links where the file system
// allows, else copies).
// The scene is verified first; the output is staged and renamed into place.
absl::StatusOr<std::vector<std::vector<ImageId>>> WriteShards(const ShardOptions& options);

}  // namespace ibr

#endif  // IBR_SCENE_IO_SHARD_H_
