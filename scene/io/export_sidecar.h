#ifndef IBR_SCENE_IO_EXPORT_SIDECAR_H_
#define IBR_SCENE_IO_EXPORT_SIDECAR_H_

// What an export holds for ibr beyond what its format can (OUT/ibr/), so that
// `ibr scene import` of an export gives back the scene itself, scene id and
// all: the manifest (scene.json: the name, ids, exact poses and intrinsics,
// per-image depth ranges, the depth maps' and masks' entries), where each
// reference and target went in the export (files.json), the depth maps and
// masks byte for byte (depth/, masks/) and the held-out targets with their
// exact poses and true depth (targets/: a COLMAP text model, and the images
// where the format has no test split). Other tools ignore the folder.
//
// On import the format's data decides and the sidecar only restores what the
// format rounds or cannot hold: it is applied when every view the importer
// found is one the export wrote, with the same image bytes (SHA-256), the
// same intrinsics and a pose within 1e-9; otherwise (the dataset was edited
// since, or is not an ibr export) it is ignored with a warning. Applied, its
// split is the scene's: the export's targets are targets, whatever the
// import's --split.

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "scene/io/dataset.h"
#include "scene/scene.h"

namespace ibr {

inline constexpr char kExportSidecarDir[] = "ibr";

// Where an export put one of the scene's images, relative to its root.
struct ExportedFile {
  std::string file;  // e.g. train/ref_000.png
  ImageId id;        // a reference's
  std::string name;  // a target's (SCENE/targets/images/<name>)
};

// Writes `out`/ibr/ for `scene` exported with `files` (every reference, and
// the targets that the format holds); with `copy_target_images`, the
// targets' images go into ibr/targets/images/ (and into `files` there).
absl::Status WriteExportSidecar(const Scene& scene, std::vector<ExportedFile> files,
                                bool copy_target_images, const std::filesystem::path& out);

// Whether the dataset folder `root` holds a sidecar.
bool HasExportSidecar(const std::filesystem::path& root);

// The sidecar of `root` applied to the views an importer found (see above),
// adding its held-out targets where the format does not hold them: true if
// applied. `options` gets the scene's cameras and name (unless one was given),
// and the targets' true depth folder.
absl::StatusOr<bool> ApplyExportSidecar(const std::filesystem::path& root,
                                        std::vector<DatasetView>& views,
                                        DatasetSceneOptions& options);

}  // namespace ibr

#endif  // IBR_SCENE_IO_EXPORT_SIDECAR_H_
