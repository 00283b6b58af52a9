#ifndef IBR_SCENE_IO_IMAGE_IO_H_
#define IBR_SCENE_IO_IMAGE_IO_H_

#include <filesystem>
#include <string>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "scene/manifest.h"
#include "scene/scene.h"

namespace ibr {

// Image encode and decode (OpenCV). Images are 8-bit, 3-channel BGR cv::Mat
// (OpenCV order). Every decode in ibr goes through DecodeImage.

// What DecodeImage returns: 8-bit BGR (reference images), or the file's own
// channels and bit depth (depth maps, imports that look at alpha).
enum class DecodedChannels { kBgr, kAsStored };

// How hard a PNG's zlib works: kSmall (level 6) for what a scene stores and
// peers serve; kFast (level 1, about 4x faster, a fifth larger) for rendered
// output such as frames and snapshots.
enum class PngEffort { kSmall, kFast };

// PNG, or JPEG (quality 95).
absl::StatusOr<std::string> EncodeImage(const cv::Mat& bgr, ImageEncoding encoding,
                                        PngEffort effort = PngEffort::kSmall);

// Decodes a PNG or JPEG after reading its header (ReadImageHeader) and
// refusing more than kMaxImagePixels before any pixel memory is taken.
// DATA_LOSS names `source` for bytes that do not decode, OpenCV's exceptions
// included: this never throws.
absl::StatusOr<cv::Mat> DecodeImage(absl::string_view bytes, absl::string_view source,
                                    DecodedChannels channels = DecodedChannels::kBgr);

// Reads, checks and decodes one image of a scene.
absl::StatusOr<cv::Mat> LoadImage(const Scene& scene, const ReferenceImage& image);

// Encodes `bgr` into `images_dir / image.name` and fills in image.byte_size,
// image.sha256 and image.encoding (from the name's extension: .png or .jpg).
absl::Status WriteReferenceImage(const std::filesystem::path& images_dir, const cv::Mat& bgr,
                                 ReferenceImage& image);

}  // namespace ibr

#endif  // IBR_SCENE_IO_IMAGE_IO_H_
