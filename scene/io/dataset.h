#ifndef IBR_SCENE_IO_DATASET_H_
#define IBR_SCENE_IO_DATASET_H_

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/ids.h"
#include "common/status.h"
#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

// The dataset formats `ibr scene import` knows.
enum class DatasetFormat { kColmap, kLlff, kNerf };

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
  kNone,  // every view is a reference
  // The format's customary test views: LLFF and COLMAP every 8th from 0 (in
  // name order), NeRF the test split.
  kStandard,
};

// One view of a dataset, as an importer found it, in our conventions.
struct DatasetView {
  std::string name;              // file name in the scene (relative to images/)
  std::filesystem::path source;  // the image file, PNG or JPEG, copied byte for byte
  std::string bytes;             // when not empty: the encoded image to write instead
  // When set: the encoded image to write instead, made when the view is
  // written, so that one image at a time is in memory (an importer that
  // decodes or remaps every image). Its errors are returned as they are.
  std::function<absl::StatusOr<std::string>()> load;
  // When not empty: the reference's foreground mask, encoded (EncodeMask,
  // scene/io/mask_io.h), written as masks/<id>.png and listed in the
  // manifest. A target's is not written.
  std::string mask;
  // When not empty: the reference's depth map file, written as
  // depth/<id>.png and listed with `depth_entry` (its size and hash from the
  // bytes). An import of an ibr export restores these (export_sidecar.h).
  std::string depth;
  DepthMapFile depth_entry;
  std::string label;  // where it came from, for errors: "FILE row 3"
  // Ascending along `views`, as a manifest's are; invalid: the view's
  // position in `views`, from 1.
  ImageId id;
  // One of DatasetSceneOptions::cameras; invalid: the camera of the views with
  // these intrinsics, added after those.
  CameraId camera_id;
  Intrinsics intrinsics;  // pinhole; its size must be the image's
  Rigid3d cam_from_world;
  DepthRange depth_range;
  // When not empty: `depth_range` is not the view's yet, and this is the error
  // if the import's sidecar (export_sidecar.h) does not give it one.
  std::string missing_depth_range;
  bool target = false;  // held out: written under targets/ with its pose
};

struct DatasetSceneOptions {
  std::filesystem::path out;  // the scene directory to write
  std::string scene_name;     // default: the name of `out`
  bool force = false;         // replace an existing `out`
  // The scene's first cameras, in this order, whether views use them or not
  // (a model's own, with their ids); a view names one by its camera_id.
  std::vector<SceneCamera> cameras = {};
  // The dataset folder the user named: where it holds an ibr export's
  // sidecar (OUT/ibr/, export_sidecar.h), that is applied to the views.
  std::filesystem::path dataset_root = {};
  // When set: the targets' true depth (<name>.pfm), copied to targets/depth/.
  std::filesystem::path targets_depth = {};
};

struct DatasetSceneSummary {
  int references = 0;
  int targets = 0;
  bool restored = false;  // an ibr export's sidecar gave back the scene (export_sidecar.h)
};

// Whether the dataset's file `file` lies inside its folder `root`, symbolic
// links resolved: a link in a dataset that points out of it (at a user's key
// or another scene) would copy that file into the scene, and from there to
// the swarm. INVALID_ARGUMENT names the file and where it leads.
absl::Status CheckInsideDataset(const std::filesystem::path& file,
                                const std::filesystem::path& root);

// Writes views as a scene: the references as OUT/scene.json, OUT/images/ and
// their masks OUT/masks/,
// the targets as synth writes them (OUT/targets/images/, OUT/targets/sparse/ a
// COLMAP text model). Cameras and ids as DatasetView says. Every image is
// checked (its header's size against its intrinsics) before the scene, staged
// in a temporary directory, is renamed into place, so a failed import writes
// nothing.
absl::StatusOr<DatasetSceneSummary> WriteDatasetScene(const std::vector<DatasetView>& views,
                                                      const DatasetSceneOptions& options);

// The same for an importer whose summary counts `references` and `targets`:
// `summary` with those set.
template <typename ImportSummary>
absl::StatusOr<ImportSummary> WriteDatasetScene(const std::vector<DatasetView>& views,
                                                const DatasetSceneOptions& options,
                                                ImportSummary summary) {
  IBR_ASSIGN_OR_RETURN(DatasetSceneSummary written, WriteDatasetScene(views, options));
  summary.references = written.references;
  summary.targets = written.targets;
  summary.restored = written.restored;
  return summary;
}

}  // namespace ibr

#endif  // IBR_SCENE_IO_DATASET_H_
