#include "scene/io/dataset.h"

#include <system_error>

#include "absl/strings/str_cat.h"
#include "scene/io/colmap.h"

namespace ibr {
namespace fs = std::filesystem;

const char* DatasetFormatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kColmap:
      return "colmap";
    case DatasetFormat::kLlff:
      return "llff";
    case DatasetFormat::kNerf:
      return "nerf";
  }
  return "?";
}

absl::StatusOr<DetectedDataset> DetectDataset(const fs::path& source) {
  std::error_code ec;
  if (!fs::is_directory(source, ec)) {
    return absl::NotFoundError(source.string() + ": not a directory");
  }
  if (fs::is_regular_file(source / "poses_bounds.npy", ec)) {
    return DetectedDataset{DatasetFormat::kLlff, source / "poses_bounds.npy"};
  }
  for (const char* name : {"transforms.json", "transforms_train.json"}) {
    if (fs::is_regular_file(source / name, ec)) {
      return DetectedDataset{DatasetFormat::kNerf, source / name};
    }
  }
  absl::StatusOr<ColmapWorkspace> colmap = FindColmapWorkspace(source);
  if (colmap.ok()) return DetectedDataset{DatasetFormat::kColmap, colmap->model_dir};
  return absl::NotFoundError(absl::StrCat(
      source.string(),
      ": no dataset found: looked for poses_bounds.npy (LLFF), transforms.json or "
      "transforms_train.json (NeRF), and a COLMAP model: ",
      colmap.status().message()));
}

}  // namespace ibr
