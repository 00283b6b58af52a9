#include "scene/io/mask_io.h"

#include <vector>

#include <glog/logging.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/sha256.h"
#include "common/status.h"
#include "scene/image_header.h"
#include "scene/io/image_io.h"

namespace ibr {
namespace fs = std::filesystem;

cv::Mat MaskFromAlpha(const cv::Mat& rgba) {
  CHECK_EQ(rgba.type(), CV_8UC4);
  cv::Mat alpha;
  cv::extractChannel(rgba, alpha, 3);
  return alpha >= 128;
}

absl::StatusOr<std::string> EncodeMask(const cv::Mat& mask) {
  if (mask.type() != CV_8UC1 || mask.empty()) {
    return absl::InvalidArgumentError("mask: must be a non-empty CV_8UC1 image");
  }
  const cv::Mat binary = mask != 0;
  std::vector<uchar> buffer;
  if (!cv::imencode(".png", binary, buffer, {cv::IMWRITE_PNG_COMPRESSION, 6})) {
    return absl::InternalError("mask: cannot encode as PNG");
  }
  return std::string(buffer.begin(), buffer.end());
}

absl::StatusOr<cv::Mat> DecodeMask(absl::string_view bytes, int width, int height,
                                   absl::string_view source) {
  absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return Annotate(header.status(), source);
  if (header->encoding != ImageEncoding::kPng) {
    return absl::DataLossError(absl::StrCat(source, ": a mask must be a PNG, not a JPEG"));
  }
  if (header->width != width || header->height != height) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: mask is %dx%d pixels, its image %dx%d",
                                                      source, header->width, header->height,
                                                      width, height));
  }
  IBR_ASSIGN_OR_RETURN(cv::Mat grey, DecodeImage(bytes, source, DecodedChannels::kAsStored));
  if (grey.type() != CV_8UC1) {
    return absl::DataLossError(absl::StrCat(source, ": not an 8-bit grey PNG mask"));
  }
  return cv::Mat(grey >= 128);
}

absl::StatusOr<cv::Mat> LoadMask(const Scene& scene, const ReferenceImage& image) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadMaskFile(scene, image));
  const Camera camera = scene.manifest.CameraOf(image);
  return DecodeMask(bytes, camera.width(), camera.height(), scene.MaskPath(image).string());
}

absl::Status WriteMask(const fs::path& masks_dir, const cv::Mat& mask, ReferenceImage& image) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, EncodeMask(mask));
  IBR_RETURN_IF_ERROR(CreateDirectories(masks_dir));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(masks_dir / MaskName(image.id), bytes));
  image.mask = MaskFile{bytes.size(), Sha256Hex(bytes)};
  return absl::OkStatus();
}

}  // namespace ibr
