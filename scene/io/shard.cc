#include "scene/io/shard.h"

#include <glog/logging.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

std::vector<std::vector<ImageId>> PlanShards(const SceneManifest& manifest, int peers,
                                             int replication) {
  CHECK_GE(replication, 1);
  CHECK_LE(replication, peers);
  std::vector<std::vector<ImageId>> shards(static_cast<size_t>(peers));
  for (size_t i = 0; i < manifest.images.size(); ++i) {
    for (int j = 0; j < replication; ++j) {
      shards[(i + static_cast<size_t>(j)) % shards.size()].push_back(manifest.images[i].id);
    }
  }
  for (auto& shard : shards) std::sort(shard.begin(), shard.end());
  return shards;
}

namespace {

absl::Status LinkOrCopy(const fs::path& from, const fs::path& to) {
  IBR_RETURN_IF_ERROR(CreateDirectories(to.parent_path()));
  std::error_code ec;
  fs::create_hard_link(from, to, ec);
  if (!ec) return absl::OkStatus();
  // Another file system (or one without hard links): a copy, written like
  // every other output so that a full disk says so.
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(from));
  return Annotate(WriteFileAtomic(to, bytes), absl::StrCat("copying ", from.string()));
}

}  // namespace

absl::StatusOr<std::vector<std::vector<ImageId>>> WriteShards(const ShardOptions& options) {
  if (options.peers < 1 || options.peers > 1000) {
    return absl::InvalidArgumentError(
        absl::StrFormat("ShardOptions.peers %d: must be in [1, 1000]", options.peers));
  }
  if (options.replication < 1 || options.replication > options.peers) {
    return absl::InvalidArgumentError(
        absl::StrFormat("ShardOptions.replication %d: must be in [1, ShardOptions.peers %d]",
                        options.replication, options.peers));
  }
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(options.scene));
  for (const std::string& warning : scene.warnings) LOG(WARNING) << warning;
  auto shards = PlanShards(scene.manifest, options.peers, options.replication);
  IBR_ASSIGN_OR_RETURN(StagingDir staging, StagingDir::Create(options.out));
  for (size_t k = 0; k < shards.size(); ++k) {
    const fs::path shard_dir = staging.path() / absl::StrCat("shard-", k);
    IBR_RETURN_IF_ERROR(CreateDirectories(shard_dir / kImagesDirName));
    IBR_RETURN_IF_ERROR(WriteManifest(shard_dir, scene.manifest));
    for (ImageId id : shards[k]) {
      const ReferenceImage& image = *scene.manifest.FindImage(id);
      IBR_RETURN_IF_ERROR(
          LinkOrCopy(scene.ImagePath(image), shard_dir / kImagesDirName / image.name));
      // An image's depth map goes wherever the image goes.
      if (scene.HasDepth(id)) {
        IBR_RETURN_IF_ERROR(
            LinkOrCopy(scene.DepthPath(image), shard_dir / kDepthDirName / DepthMapName(image.id)));
      }
      // And its mask, as its depth map does.
      if (scene.HasMask(id)) {
        IBR_RETURN_IF_ERROR(
            LinkOrCopy(scene.MaskPath(image), shard_dir / kMasksDirName / MaskName(image.id)));
      }
    }
  }
  IBR_RETURN_IF_ERROR(staging.Commit(options.force));
  return shards;
}

}  // namespace ibr
