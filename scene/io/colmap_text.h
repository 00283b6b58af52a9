#ifndef IBR_SCENE_IO_COLMAP_TEXT_H_
#define IBR_SCENE_IO_COLMAP_TEXT_H_

#include <filesystem>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/io/colmap_model.h"

namespace ibr {

// COLMAP's text encoding of a model: cameras.txt, images.txt and points3D.txt
// (https://colmap.github.io/format.html#text-format), '#' comments allowed.

// Reads cameras.txt, images.txt and, when it is there, points3D.txt of `dir`
// (format kText). Errors name the file, line and field:
// "DIR/images.txt:7: field 3 (QY) is not a finite number: 'abc'". Image
// names with whitespace are refused (the format cannot hold them).
absl::StatusOr<ColmapModel> ReadColmapText(const std::filesystem::path& dir);

// Writes the three files into `dir`, which exists, each atomically; doubles
// with 17 significant digits, so that they read back bit for bit. Points keep
// their position only (grey, no error, no track). INVALID_ARGUMENT for an
// image name with whitespace.
absl::Status WriteColmapText(const std::filesystem::path& dir, const ColmapModel& model);

}  // namespace ibr

#endif  // IBR_SCENE_IO_COLMAP_TEXT_H_
