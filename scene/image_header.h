#ifndef IBR_SCENE_IMAGE_HEADER_H_
#define IBR_SCENE_IMAGE_HEADER_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "scene/manifest.h"

namespace ibr {

// What the first bytes of an encoded image say, read without decoding it: a
// peer checks what it serves with this (the daemon links no image codec), and
// everyone checks it before a decode, so that a header claiming 60000x60000
// pixels is refused before it costs memory.
struct ImageHeader {
  ImageEncoding encoding = ImageEncoding::kPng;
  int width = 0;   // pixels
  int height = 0;  // pixels
  // PNG only (0 for a JPEG): IHDR's colour type (0 grey, 2 RGB, 3 palette,
  // 4 grey and alpha, 6 RGBA) and bits per sample.
  int png_colour_type = 0;
  int png_bit_depth = 0;
};

// PNG (the IHDR chunk) or baseline/progressive JPEG (the first SOFn segment).
// DATA_LOSS when the bytes are neither, or are cut before the size.
absl::StatusOr<ImageHeader> ReadImageHeader(absl::string_view bytes);

// Checks the structure of a PNG or JPEG file without an image codec, so that a
// file cut short (or damaged) whose SHA-256 was recomputed into the manifest is
// refused by a peer before it is served. PNG: the signature, IHDR first (a
// valid bit depth and colour type), every chunk's length within the file and
// its CRC, at least one IDAT, the IDATs consecutive and inflating (zlib) to
// exactly the filtered byte count that IHDR's size implies, IEND last with
// nothing after it. JPEG: SOI, every segment's length within the file up to
// the first scan, a frame header before it, EOI at the end. DATA_LOSS says
// what is wrong and at which byte. Costs one inflate, no pixel memory.
absl::Status CheckImageStructure(absl::string_view bytes);

// Checks encoded bytes against their manifest entry: byte size, SHA-256, the
// header's format and pixel size against the entry's encoding and camera, and
// then the file's structure (CheckImageStructure).
// DATA_LOSS for a size or hash mismatch, INVALID_ARGUMENT for a header that
// disagrees; `label` (a file or image name) goes in front of the message.
absl::Status CheckImageBytes(const SceneManifest& manifest, const ReferenceImage& image,
                             absl::string_view bytes, absl::string_view label);

// The same for an image's depth map file (its entry's `depth`: a PNG of the
// camera's pixel size, 8-bit RGB or RGBA as its encoding says); NOT_FOUND
// when the entry lists no depth map.
absl::Status CheckDepthMapBytes(const SceneManifest& manifest, const ReferenceImage& image,
                                absl::string_view bytes, absl::string_view label);

// The same for an image's foreground mask (its entry's `mask`: an 8-bit grey
// PNG of the camera's pixel size); NOT_FOUND when the entry lists no mask.
absl::Status CheckMaskBytes(const SceneManifest& manifest, const ReferenceImage& image,
                            absl::string_view bytes, absl::string_view label);

}  // namespace ibr

#endif  // IBR_SCENE_IMAGE_HEADER_H_
