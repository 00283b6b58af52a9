#include "scene/image_header.h"

#include <cstdint>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/sha256.h"
#include "common/status.h"

namespace ibr {
namespace {

constexpr absl::string_view kPngSignature("\x89PNG\r\n\x1a\n", 8);

uint32_t BigEndian(absl::string_view bytes, size_t at, int width) {
  uint32_t value = 0;
  for (int i = 0; i < width; ++i) value = value << 8 | static_cast<uint8_t>(bytes[at + i]);
  return value;
}

absl::StatusOr<ImageHeader> ReadPngHeader(absl::string_view bytes) {
  // Signature, then the IHDR chunk: length (4), "IHDR", width (4), height (4).
  if (bytes.size() < 24 || bytes.substr(12, 4) != "IHDR") {
    return absl::DataLossError("PNG without an IHDR chunk where the format puts it");
  }
  return ImageHeader{ImageEncoding::kPng, static_cast<int>(BigEndian(bytes, 16, 4)),
                     static_cast<int>(BigEndian(bytes, 20, 4))};
}

// Walks the JPEG segments to the first start-of-frame (SOF0..SOF15 but DHT,
// JPG and DAC, which share the range), whose payload is precision (1),
// height (2), width (2).
absl::StatusOr<ImageHeader> ReadJpegHeader(absl::string_view bytes) {
  size_t at = 2;
  while (at < bytes.size()) {
    if (static_cast<uint8_t>(bytes[at]) != 0xFF) {
      return absl::DataLossError(absl::StrFormat("JPEG: no marker at byte %d", at));
    }
    while (at < bytes.size() && static_cast<uint8_t>(bytes[at]) == 0xFF) ++at;  // fill bytes
    if (at >= bytes.size()) break;
    const uint8_t marker = static_cast<uint8_t>(bytes[at++]);
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // no length
    if (marker == 0xD9 || marker == 0xDA) {
      return absl::DataLossError("JPEG: image data before any frame header");
    }
    if (at + 2 > bytes.size()) break;
    const uint32_t length = BigEndian(bytes, at, 2);
    if (length < 2) return absl::DataLossError("JPEG: segment shorter than its length field");
    const bool frame = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                       marker != 0xCC;
    if (frame) {
      if (length < 7 || at + 7 > bytes.size()) break;
      return ImageHeader{ImageEncoding::kJpeg, static_cast<int>(BigEndian(bytes, at + 5, 2)),
                         static_cast<int>(BigEndian(bytes, at + 3, 2))};
    }
    at += length;
  }
  return absl::DataLossError("JPEG cut before its frame header");
}

const char* EncodingName(ImageEncoding encoding) {
  return encoding == ImageEncoding::kJpeg ? "JPEG" : "PNG";
}

}  // namespace

absl::StatusOr<ImageHeader> ReadImageHeader(absl::string_view bytes) {
  absl::StatusOr<ImageHeader> header =
      absl::StartsWith(bytes, kPngSignature) ? ReadPngHeader(bytes)
      : bytes.size() >= 2 && static_cast<uint8_t>(bytes[0]) == 0xFF &&
              static_cast<uint8_t>(bytes[1]) == 0xD8
          ? ReadJpegHeader(bytes)
          : absl::DataLossError("neither a PNG nor a JPEG file (unknown signature)");
  if (header.ok() && (header->width <= 0 || header->height <= 0)) {
    return absl::DataLossError(
        absl::StrFormat("%s header says %dx%d pixels", EncodingName(header->encoding),
                        header->width, header->height));
  }
  return header;
}

namespace {

// What CheckImageBytes and CheckDepthMapBytes check; `field` names the
// manifest entry's fields ("" for the image's own, ".depth" for its map's).
absl::Status CheckBytes(const SceneManifest& manifest, const ReferenceImage& image,
                        uint64_t byte_size, const std::string& sha256, ImageEncoding encoding,
                        absl::string_view bytes, absl::string_view label,
                        absl::string_view field) {
  if (bytes.size() != byte_size) {
    return absl::DataLossError(absl::StrFormat("%s%s.byte_size: manifest says %d bytes, file has %d",
                                               label, field, byte_size, bytes.size()));
  }
  const std::string digest = Sha256Hex(bytes);
  if (digest != sha256) {
    return absl::DataLossError(absl::StrFormat(
        "%s%s.sha256: mismatch: manifest says %s, file hashes to %s", label, field, sha256, digest));
  }
  absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return Annotate(header.status(), label);
  if (header->encoding != encoding) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s%s.encoding: manifest says %s, the file is %s", label, field,
                        EncodingName(encoding), EncodingName(header->encoding)));
  }
  const SceneCamera* camera = manifest.FindCamera(image.camera_id);
  if (camera == nullptr) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ".camera_id: no camera with id ", image.camera_id.value()));
  }
  const Intrinsics& k = camera->intrinsics;
  if (header->width != k.width || header->height != k.height) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %s is %dx%d pixels but its camera %d (cameras.intrinsics.width/height) says %dx%d",
        label, field.empty() ? "image" : "depth map", header->width, header->height,
        image.camera_id.value(), k.width, k.height));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckImageBytes(const SceneManifest& manifest, const ReferenceImage& image,
                             absl::string_view bytes, absl::string_view label) {
  return CheckBytes(manifest, image, image.byte_size, image.sha256, image.encoding, bytes, label,
                    "");
}

absl::Status CheckDepthMapBytes(const SceneManifest& manifest, const ReferenceImage& image,
                                absl::string_view bytes, absl::string_view label) {
  if (!image.depth.has_value()) {
    return absl::NotFoundError(absl::StrCat(label, ".depth: the manifest lists no depth map"));
  }
  return CheckBytes(manifest, image, image.depth->byte_size, image.depth->sha256,
                    ImageEncoding::kPng, bytes, label, ".depth");
}

}  // namespace ibr
