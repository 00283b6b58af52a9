#ifndef IBR_SCENE_IO_NPY_H_
#define IBR_SCENE_IO_NPY_H_

#include <filesystem>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ibr {

// A 2-D float64 array of NumPy's .npy format (format versions 1.0, 2.0, 3.0,
// https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html),
// row-major.
struct NpyMatrix {
  size_t rows = 0;
  size_t cols = 0;
  std::vector<double> values;  // rows * cols, row-major

  double at(size_t row, size_t col) const { return values[row * cols + col]; }
};

// Reads a .npy file holding a C-order little-endian float64 array of shape
// (rows, `cols`). Anything else (magic, version, 'descr', 'fortran_order',
// 'shape', a data size that disagrees with the shape) is INVALID_ARGUMENT
// naming the file and the header field.
absl::StatusOr<NpyMatrix> ReadNpyMatrix(const std::filesystem::path& path, size_t cols);

// Writes `matrix` as a version 1.0 .npy file, atomically.
absl::Status WriteNpyMatrix(const std::filesystem::path& path, const NpyMatrix& matrix);

}  // namespace ibr

#endif  // IBR_SCENE_IO_NPY_H_
