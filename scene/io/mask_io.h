#ifndef IBR_SCENE_IO_MASK_IO_H_
#define IBR_SCENE_IO_MASK_IO_H_

#include <filesystem>
#include <string>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "scene/manifest.h"
#include "scene/scene.h"

namespace ibr {

// Foreground mask files (scene.proto's ForegroundMask), `masks/<image id>.png`:
// an 8-bit grey PNG of the image's size, 255 where the image shows a surface
// of the scene, 0 where it shows only the background (no surface along the
// ray). Masks come from the import (an RGBA image's alpha, MaskFromAlpha) or
// the built-in scenes (where the ray tracer's rays meet nothing), and are an
// input of `ibr scene depth`, which gives the background no depth; viewers
// never fetch them.

inline constexpr uint8_t kMaskForeground = 255;
inline constexpr uint8_t kMaskBackground = 0;

// The foreground of an RGBA image (CV_8UC4, straight alpha): where its alpha
// is at least half (128 of 255), kMaskForeground; below, kMaskBackground.
cv::Mat MaskFromAlpha(const cv::Mat& rgba);

// PNG bytes of `mask` (CV_8UC1; a pixel other than 0 is foreground and is
// written as 255). INVALID_ARGUMENT for another type.
absl::StatusOr<std::string> EncodeMask(const cv::Mat& mask);

// Decodes a mask file for an image of `width` x `height` pixels: CV_8UC1,
// kMaskForeground where the file's value is at least 128, kMaskBackground
// elsewhere. DATA_LOSS names `source` for bytes that are no 8-bit grey PNG or
// do not decode; INVALID_ARGUMENT for another pixel size.
absl::StatusOr<cv::Mat> DecodeMask(absl::string_view bytes, int width, int height,
                                   absl::string_view source);

// Reads, checks (ReadMaskFile) and decodes the mask of an image.
absl::StatusOr<cv::Mat> LoadMask(const Scene& scene, const ReferenceImage& image);

// Encodes `mask` into `masks_dir / MaskName(image.id)` (a temporary file
// renamed into place) and sets image.mask (byte size, SHA-256).
absl::Status WriteMask(const std::filesystem::path& masks_dir, const cv::Mat& mask,
                       ReferenceImage& image);

}  // namespace ibr

#endif  // IBR_SCENE_IO_MASK_IO_H_
