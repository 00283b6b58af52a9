// COLMAP's binary model (cameras.bin, images.bin, points3D.bin, as the three
// parts of the input) through ReadColmapModel and on to the pinhole cameras
// an import makes of it.
#include <cstddef>
#include <cstdint>

#include "scene/io/colmap.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  const fs::path dir = ibr::fuzz::ScratchDir() / "colmap-binary";
  fs::create_directories(dir);
  const std::vector<std::string> parts =
      ibr::fuzz::SplitParts(absl::string_view(reinterpret_cast<const char*>(data), size), 3);
  const char* names[] = {"cameras.bin", "images.bin", "points3D.bin"};
  for (int i = 0; i < 3; ++i) {
    if (i == 2 && parts[i].empty()) {
      fs::remove(dir / names[i]);  // points3D is optional
    } else {
      ibr::fuzz::PutFile(dir / names[i], parts[i]);
    }
  }
  absl::StatusOr<ibr::ColmapModel> model = ibr::ReadColmapModel(dir);
  if (model.ok()) (void)ibr::ColmapPinholeCameras(*model);
  return 0;
}
