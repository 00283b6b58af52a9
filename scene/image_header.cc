#include "scene/image_header.h"

#include <zlib.h>

#include <cstdint>
#include <vector>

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
  // Then bit depth (1) and colour type (1).
  if (bytes.size() < 26 || bytes.substr(12, 4) != "IHDR") {
    return absl::DataLossError("PNG without an IHDR chunk where the format puts it");
  }
  return ImageHeader{ImageEncoding::kPng, static_cast<int>(BigEndian(bytes, 16, 4)),
                     static_cast<int>(BigEndian(bytes, 20, 4)),
                     static_cast<int>(BigEndian(bytes, 25, 1)),
                     static_cast<int>(BigEndian(bytes, 24, 1))};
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
    const bool frame =
        marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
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
    return absl::DataLossError(absl::StrFormat("%s header says %dx%d pixels",
                                               EncodingName(header->encoding), header->width,
                                               header->height));
  }
  return header;
}

namespace {

// Bytes per pixel row for IHDR's colour type and bit depth, or 0 for a
// combination the PNG specification does not allow.
uint64_t PngRowBytes(uint64_t width, int colour_type, int bit_depth) {
  int samples = 0;
  bool depth_ok = false;
  switch (colour_type) {
    case 0:  // greyscale
      samples = 1;
      depth_ok =
          bit_depth == 1 || bit_depth == 2 || bit_depth == 4 || bit_depth == 8 || bit_depth == 16;
      break;
    case 3:  // palette
      samples = 1;
      depth_ok = bit_depth == 1 || bit_depth == 2 || bit_depth == 4 || bit_depth == 8;
      break;
    case 2:  // RGB
    case 4:  // greyscale + alpha
    case 6:  // RGBA
      samples = colour_type == 2 ? 3 : colour_type == 4 ? 2 : 4;
      depth_ok = bit_depth == 8 || bit_depth == 16;
      break;
    default:
      break;
  }
  if (!depth_ok) return 0;
  return (width * static_cast<uint64_t>(samples * bit_depth) + 7) / 8;
}

// The filtered (pre-compression) byte count of an image: one filter byte per
// row, per Adam7 pass when interlaced (a pass without pixels has no rows).
uint64_t PngFilteredBytes(uint64_t width, uint64_t height, int colour_type, int bit_depth,
                          bool interlaced) {
  struct Pass {
    uint64_t x0, y0, dx, dy;
  };
  static constexpr Pass kAdam7[] = {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4},
                                    {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}};
  if (!interlaced) return height * (1 + PngRowBytes(width, colour_type, bit_depth));
  uint64_t total = 0;
  for (const Pass& pass : kAdam7) {
    const uint64_t w = width > pass.x0 ? (width - pass.x0 + pass.dx - 1) / pass.dx : 0;
    const uint64_t h = height > pass.y0 ? (height - pass.y0 + pass.dy - 1) / pass.dy : 0;
    if (w > 0 && h > 0) total += h * (1 + PngRowBytes(w, colour_type, bit_depth));
  }
  return total;
}

// Inflates the concatenated IDAT data, counting the output without keeping
// it; stops at the first byte past `expected`.
absl::Status CheckPngImageData(const std::vector<absl::string_view>& idat, uint64_t expected) {
  z_stream stream{};
  if (inflateInit(&stream) != Z_OK) return absl::InternalError("PNG: zlib inflateInit failed");
  unsigned char out[1 << 15];
  uint64_t produced = 0;
  int result = Z_OK;
  for (size_t i = 0; i < idat.size() && result != Z_STREAM_END; ++i) {
    stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(idat[i].data()));
    stream.avail_in = static_cast<uInt>(idat[i].size());
    while (stream.avail_in > 0 && result == Z_OK && produced <= expected) {
      stream.next_out = out;
      stream.avail_out = sizeof(out);
      result = inflate(&stream, Z_NO_FLUSH);
      produced += sizeof(out) - stream.avail_out;
    }
    if (result != Z_OK || produced > expected) break;
  }
  // Output still held back by zlib once all input is in.
  while (result == Z_OK && produced <= expected) {
    stream.next_out = out;
    stream.avail_out = sizeof(out);
    result = inflate(&stream, Z_SYNC_FLUSH);
    const uint64_t n = sizeof(out) - stream.avail_out;
    produced += n;
    if (n == 0 && result == Z_OK) break;
  }
  inflateEnd(&stream);
  if (produced > expected) {
    return absl::DataLossError(absl::StrFormat(
        "PNG: image data inflates to more than the %d bytes its IHDR size implies", expected));
  }
  if (result != Z_STREAM_END) {
    return absl::DataLossError(absl::StrFormat(
        "PNG: image data (IDAT) is cut or damaged: the zlib stream %s after %d of %d bytes",
        result == Z_DATA_ERROR ? "is invalid" : "does not end", produced, expected));
  }
  if (produced != expected) {
    return absl::DataLossError(absl::StrFormat(
        "PNG: image data inflates to %d bytes, its IHDR size implies %d", produced, expected));
  }
  return absl::OkStatus();
}

bool IsChunkType(absl::string_view type) {
  for (char c : type) {
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'))) return false;
  }
  return true;
}

absl::Status CheckPngStructure(absl::string_view bytes) {
  size_t at = kPngSignature.size();
  std::vector<absl::string_view> idat;
  uint64_t filtered_bytes = 0;
  bool idat_ended = false;
  for (int index = 0;; ++index) {
    if (at == bytes.size()) return absl::DataLossError("PNG cut: no IEND chunk at its end");
    if (bytes.size() - at < 12) {
      return absl::DataLossError(absl::StrFormat("PNG cut inside the chunk at byte %d", at));
    }
    const uint64_t length = BigEndian(bytes, at, 4);
    const absl::string_view type = bytes.substr(at + 4, 4);
    if (!IsChunkType(type)) {
      return absl::DataLossError(
          absl::StrFormat("PNG: the chunk at byte %d has no valid type (4 letters)", at));
    }
    if (length > bytes.size() - at - 12) {
      return absl::DataLossError(
          absl::StrFormat("PNG cut: chunk %s at byte %d says %d bytes, the file has %d more", type,
                          at, length, bytes.size() - at - 12));
    }
    const absl::string_view data = bytes.substr(at + 8, length);
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(type.data()),
                            static_cast<uInt>(4 + length));
    if (crc != BigEndian(bytes, at + 8 + length, 4)) {
      return absl::DataLossError(
          absl::StrFormat("PNG: chunk %s at byte %d fails its CRC", type, at));
    }
    if (index == 0) {
      if (type != "IHDR" || length != 13) {
        return absl::DataLossError("PNG: the first chunk is not a 13-byte IHDR");
      }
      const int bit_depth = static_cast<uint8_t>(data[8]);
      const int colour_type = static_cast<uint8_t>(data[9]);
      const int interlace = static_cast<uint8_t>(data[12]);
      const uint64_t width = BigEndian(data, 0, 4);
      const int compression = static_cast<uint8_t>(data[10]);
      const int filter = static_cast<uint8_t>(data[11]);
      if (PngRowBytes(width, colour_type, bit_depth) == 0 || interlace > 1 || compression != 0 ||
          filter != 0) {
        return absl::DataLossError(absl::StrFormat(
            "PNG: IHDR has colour type %d, bit depth %d, compression %d, filter %d, interlace %d: "
            "not a combination the format allows",
            colour_type, bit_depth, compression, filter, interlace));
      }
      filtered_bytes =
          PngFilteredBytes(width, BigEndian(data, 4, 4), colour_type, bit_depth, interlace == 1);
    } else if (type == "IHDR") {
      return absl::DataLossError(absl::StrFormat("PNG: a second IHDR at byte %d", at));
    } else if (type == "IDAT") {
      if (idat_ended) {
        return absl::DataLossError(
            absl::StrFormat("PNG: IDAT at byte %d after another chunk ended the image data", at));
      }
      idat.push_back(data);
    } else if (!idat.empty()) {
      idat_ended = true;
    }
    at += 12 + length;
    if (type == "IEND") {
      if (at != bytes.size()) {
        return absl::DataLossError(
            absl::StrFormat("PNG: %d bytes after the IEND chunk", bytes.size() - at));
      }
      break;
    }
  }
  if (idat.empty()) return absl::DataLossError("PNG without image data (no IDAT chunk)");
  return CheckPngImageData(idat, filtered_bytes);
}

// Segments from SOI to the first scan (SOS), each within the file, a frame
// header among them; the entropy-coded data after it has no lengths, so only
// its end is checked: the EOI marker.
absl::Status CheckJpegStructure(absl::string_view bytes) {
  size_t at = 2;
  bool frame = false;
  while (true) {
    if (at + 4 > bytes.size()) {
      return absl::DataLossError(absl::StrFormat("JPEG cut before its scan, at byte %d", at));
    }
    if (static_cast<uint8_t>(bytes[at]) != 0xFF) {
      return absl::DataLossError(absl::StrFormat("JPEG: no marker at byte %d", at));
    }
    const uint8_t marker = static_cast<uint8_t>(bytes[at + 1]);
    if (marker == 0xFF) {  // fill byte
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {
      at += 2;
      continue;
    }
    if (marker == 0xD9) return absl::DataLossError("JPEG: EOI before any scan");
    const size_t length = BigEndian(bytes, at + 2, 2);
    if (length < 2 || at + 2 + length > bytes.size()) {
      return absl::DataLossError(
          absl::StrFormat("JPEG cut: the segment at byte %d says %d bytes, the file has %d more",
                          at, length, bytes.size() - at - 2));
    }
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      frame = true;
    }
    if (marker == 0xDA) {
      if (!frame) return absl::DataLossError("JPEG: a scan before any frame header");
      break;
    }
    at += 2 + length;
  }
  if (!absl::EndsWith(bytes, "\xFF\xD9")) {
    return absl::DataLossError("JPEG cut: the file does not end with the EOI marker");
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckImageStructure(absl::string_view bytes) {
  if (absl::StartsWith(bytes, kPngSignature)) return CheckPngStructure(bytes);
  if (bytes.size() >= 2 && static_cast<uint8_t>(bytes[0]) == 0xFF &&
      static_cast<uint8_t>(bytes[1]) == 0xD8) {
    return CheckJpegStructure(bytes);
  }
  return absl::DataLossError("neither a PNG nor a JPEG file (unknown signature)");
}

namespace {

// What CheckImageBytes and CheckDepthMapBytes check; `field` names the
// manifest entry's fields ("" for the image's own, ".depth" for its map's,
// ".mask" for its mask's).
absl::Status CheckBytes(const SceneManifest& manifest, const ReferenceImage& image,
                        uint64_t byte_size, const std::string& sha256, ImageEncoding encoding,
                        absl::string_view bytes, absl::string_view label, absl::string_view field) {
  if (bytes.size() != byte_size) {
    return absl::DataLossError(
        absl::StrFormat("%s%s.byte_size: manifest says %d bytes, file has %d", label, field,
                        byte_size, bytes.size()));
  }
  const std::string digest = Sha256Hex(bytes);
  if (digest != sha256) {
    return absl::DataLossError(
        absl::StrFormat("%s%s.sha256: mismatch: manifest says %s, file hashes to %s", label, field,
                        sha256, digest));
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
        label, field.empty() ? "image" : field == ".mask" ? "mask" : "depth map", header->width, header->height,
        image.camera_id.value(), k.width, k.height));
  }
  return Annotate(CheckImageStructure(bytes), absl::StrCat(label, field));
}

}  // namespace

absl::Status CheckImageBytes(const SceneManifest& manifest, const ReferenceImage& image,
                             absl::string_view bytes, absl::string_view label) {
  return CheckBytes(manifest, image, image.byte_size, image.sha256, image.encoding, bytes, label,
                    "");
}

namespace {

// INVALID_ARGUMENT unless the PNG `bytes` (whose header was read) has 8-bit
// samples of `colour_type` (`what` names it for the message).
absl::Status CheckPngLayout(absl::string_view bytes, int colour_type, absl::string_view what,
                            absl::string_view label, absl::string_view field) {
  absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return Annotate(header.status(), label);
  if (header->png_bit_depth != 8 || header->png_colour_type != colour_type) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s%s: the file is a PNG of colour type %d at %d bits, not %s", label, field,
        header->png_colour_type, header->png_bit_depth, what));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckDepthMapBytes(const SceneManifest& manifest, const ReferenceImage& image,
                                absl::string_view bytes, absl::string_view label) {
  if (!image.depth.has_value()) {
    return absl::NotFoundError(absl::StrCat(label, ".depth: the manifest lists no depth map"));
  }
  IBR_RETURN_IF_ERROR(CheckBytes(manifest, image, image.depth->byte_size, image.depth->sha256,
                                 ImageEncoding::kPng, bytes, label, ".depth"));
  return image.depth->encoding == DepthEncoding::kInverse16Confidence8
             ? CheckPngLayout(bytes, 2, "8-bit RGB as its encoding says", label, ".depth")
             : CheckPngLayout(bytes, 6, "8-bit RGBA as its encoding says", label, ".depth");
}

absl::Status CheckMaskBytes(const SceneManifest& manifest, const ReferenceImage& image,
                            absl::string_view bytes, absl::string_view label) {
  if (!image.mask.has_value()) {
    return absl::NotFoundError(absl::StrCat(label, ".mask: the manifest lists no mask"));
  }
  IBR_RETURN_IF_ERROR(CheckBytes(manifest, image, image.mask->byte_size, image.mask->sha256,
                                 ImageEncoding::kPng, bytes, label, ".mask"));
  return CheckPngLayout(bytes, 0, "8-bit grey", label, ".mask");
}

}  // namespace ibr
