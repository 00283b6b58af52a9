// COLMAP's text model (cameras.txt, images.txt, points3D.txt, as the three
// parts of the input) through ReadColmapModel and on to the pinhole cameras
// an import makes of it.
#include <cstddef>
#include <cstdint>

#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const kNames[3] = {"cameras.txt", "images.txt", "points3D.txt"};
  ibr::fuzz::FuzzColmapModel(absl::string_view(reinterpret_cast<const char*>(data), size),
                             "colmap-text", kNames);
  return 0;
}
