#ifndef IBR_SCENE_IO_DATASET_H_
#define IBR_SCENE_IO_DATASET_H_

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace ibr {

// The dataset formats `ibr scene import` knows.
enum class DatasetFormat { kColmap, kLlff, kNerf };

// "colmap", "llff", "nerf".
const char* DatasetFormatName(DatasetFormat format);

struct DetectedDataset {
  DatasetFormat format = DatasetFormat::kColmap;
  std::filesystem::path file;  // what decided it: poses_bounds.npy, transforms*.json, a model
};

// The format of the dataset folder `source`, from what it holds:
//   LLFF   poses_bounds.npy (checked first: the LLFF benchmark folders also hold
//          COLMAP's sparse/0, but the benchmark's poses and bounds are the .npy's);
//   NeRF   transforms.json or transforms_train.json;
//   COLMAP a model that FindColmapWorkspace finds (sparse/0, sparse, 0 or itself).
// NOT_FOUND lists everything looked for.
absl::StatusOr<DetectedDataset> DetectDataset(const std::filesystem::path& source);

}  // namespace ibr

#endif  // IBR_SCENE_IO_DATASET_H_
