#ifndef IBR_SCENE_IO_DATASET_H_
#define IBR_SCENE_IO_DATASET_H_

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "scene/manifest.h"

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

// Which views of a dataset are held out as targets with ground truth.
enum class DatasetSplit {
  kNone,      // every view is a reference
  // The format's customary test views: LLFF and COLMAP every 8th from 0 (in
  // name order), NeRF the test split.
  kStandard,
};

// One view of a dataset, as an importer found it, in our conventions.
struct DatasetView {
  std::string name;              // file name in the scene (relative to images/)
  std::filesystem::path source;  // the image file, PNG or JPEG, copied byte for byte
  std::string bytes;             // when not empty: the encoded image to write instead
  std::string label;             // where it came from, for errors: "FILE row 3"
  Intrinsics intrinsics;         // pinhole; its size must be the image's
  Rigid3d cam_from_world;
  DepthRange depth_range;
  bool target = false;  // held out: written under targets/ with its pose
};

struct DatasetSceneOptions {
  std::filesystem::path out;  // the scene directory to write
  std::string scene_name;     // default: the name of `out`
  bool force = false;         // replace an existing `out`
};

struct DatasetSceneSummary {
  int references = 0;
  int targets = 0;
};

// Writes views as a scene: the references as OUT/scene.json and OUT/images/,
// the targets as synth writes them (OUT/targets/images/, OUT/targets/sparse/ a
// COLMAP text model). Views with equal intrinsics share a camera; ids follow
// the order of `views` from 1. Every image is checked (its header's size
// against its intrinsics) before the scene, staged in a temporary directory, is
// renamed into place, so a failed import writes nothing.
absl::StatusOr<DatasetSceneSummary> WriteDatasetScene(const std::vector<DatasetView>& views,
                                                      const DatasetSceneOptions& options);

}  // namespace ibr

#endif  // IBR_SCENE_IO_DATASET_H_
