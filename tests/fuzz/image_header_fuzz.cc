// The image header reader on any bytes, then the check a peer and a viewer
// run before a decode, against the tiny scene's first entry (a PNG) and
// second (a JPEG).
#include <cstddef>
#include <cstdint>

#include "scene/image_header.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const ibr::SceneManifest* manifest =
      new ibr::SceneManifest(ibr::fuzz::WriteTinyScene(ibr::fuzz::ScratchDir() / "scene", 2));
  const absl::string_view bytes(reinterpret_cast<const char*>(data), size);
  (void)ibr::ReadImageHeader(bytes);
  for (const ibr::ReferenceImage& image : manifest->images) {
    (void)ibr::CheckImageBytes(*manifest, image, bytes, image.name);
  }
  return 0;
}
