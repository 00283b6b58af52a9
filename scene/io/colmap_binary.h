#ifndef IBR_SCENE_IO_COLMAP_BINARY_H_
#define IBR_SCENE_IO_COLMAP_BINARY_H_

#include <bit>
#include <filesystem>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/io/colmap_model.h"

namespace ibr {

// COLMAP's binary encoding of a model, its default output: cameras.bin,
// images.bin and points3D.bin (https://colmap.github.io/format.html#binary-file-format),
// COLMAP's in-memory layout, little-endian and unpadded. The reader and the
// writer copy values as they are in memory, so they need a little-endian host.
static_assert(std::endian::native == std::endian::little,
              "the COLMAP binary reader and writer assume a little-endian host");

// Reads cameras.bin, images.bin and, when it is there, points3D.bin of `dir`
// (format kBinary). Errors name the file, the record and the field:
// "DIR/images.bin: image 2 of 5 (byte 170): field tvec[0]: file ends ...". A
// count is checked against the bytes left before anything is allocated for it.
absl::StatusOr<ColmapModel> ReadColmapBinary(const std::filesystem::path& dir);

// Writes the three files into `dir`, which exists, each atomically. Points
// keep their position only (grey, no error, no track).
absl::Status WriteColmapBinary(const std::filesystem::path& dir, const ColmapModel& model);

}  // namespace ibr

#endif  // IBR_SCENE_IO_COLMAP_BINARY_H_
