#include "scene/io/depth_io.h"

#include <algorithm>
#include <cmath>
#include <vector>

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

namespace {

constexpr double kLevels = 65534;  // codes 1..65535

bool ValidRange(const DepthRange& range) {
  return std::isfinite(range.far) && range.near > 0 && range.far > range.near;
}

// The pixel's bytes in OpenCV's BGR order: blue confidence, green the low
// byte, red the high byte of the depth code.
cv::Vec3b PackPixel(uint16_t code, float confidence) {
  const auto c = static_cast<uchar>(std::lround(std::clamp(confidence, 0.0f, 1.0f) * 255.0f));
  return {c, static_cast<uchar>(code & 0xff), static_cast<uchar>(code >> 8)};
}

}  // namespace

uint16_t QuantiseDepth(float depth, const DepthRange& range) {
  if (!(depth > 0) || !std::isfinite(depth)) return 0;
  const double z = std::clamp<double>(depth, range.near, range.far);
  const double t = (1 / z - 1 / range.far) / (1 / range.near - 1 / range.far);
  return static_cast<uint16_t>(1 + std::lround(std::clamp(t, 0.0, 1.0) * kLevels));
}

float DequantiseDepth(uint16_t code, const DepthRange& range) {
  if (code == 0) return 0;
  const double t = (code - 1) / kLevels;
  return static_cast<float>(1 / (1 / range.far + t * (1 / range.near - 1 / range.far)));
}

absl::StatusOr<std::string> EncodeDepthMap(const DepthMap& map, const DepthRange& range) {
  if (map.depth.type() != CV_32FC1 || map.confidence.type() != CV_32FC1 ||
      map.depth.size() != map.confidence.size() || map.depth.empty()) {
    return absl::InvalidArgumentError(
        "depth map: depth and confidence must be non-empty CV_32FC1 maps of one size");
  }
  if (!ValidRange(range)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth map: depth range near %g, far %g: need 0 < near < far < inf",
                        range.near, range.far));
  }
  cv::Mat packed(map.depth.size(), CV_8UC3);
  for (int r = 0; r < packed.rows; ++r) {
    const float* depth = map.depth.ptr<float>(r);
    const float* confidence = map.confidence.ptr<float>(r);
    cv::Vec3b* out = packed.ptr<cv::Vec3b>(r);
    for (int c = 0; c < packed.cols; ++c) {
      out[c] = PackPixel(QuantiseDepth(depth[c], range), confidence[c]);
    }
  }
  std::vector<uchar> buffer;
  if (!cv::imencode(".png", packed, buffer, {cv::IMWRITE_PNG_COMPRESSION, 6})) {
    return absl::InternalError("depth map: cannot encode as PNG");
  }
  return std::string(buffer.begin(), buffer.end());
}

absl::StatusOr<DepthMap> DecodeDepthMap(absl::string_view bytes, int width, int height,
                                        const DepthRange& range, absl::string_view source) {
  absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return Annotate(header.status(), source);
  if (header->encoding != ImageEncoding::kPng) {
    return absl::DataLossError(absl::StrCat(source, ": a depth map must be a PNG, not a JPEG"));
  }
  if (header->width != width || header->height != height) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: depth map is %dx%d pixels, its image %dx%d", source, header->width,
                        header->height, width, height));
  }
  if (!ValidRange(range)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: depth range near %g, far %g: need 0 < near < far < inf", source,
                        range.near, range.far));
  }
  IBR_ASSIGN_OR_RETURN(const cv::Mat packed,
                       DecodeImage(bytes, source, DecodedChannels::kAsStored));
  if (packed.type() != CV_8UC3 || packed.cols != width || packed.rows != height) {
    return absl::DataLossError(
        absl::StrCat(source,
                     ": not an 8-bit RGB PNG depth map (DEPTH_ENCODING_PNG_INVERSE16_"
                     "CONFIDENCE8)"));
  }
  DepthMap map{cv::Mat(packed.size(), CV_32FC1), cv::Mat(packed.size(), CV_32FC1)};
  for (int r = 0; r < packed.rows; ++r) {
    const cv::Vec3b* in = packed.ptr<cv::Vec3b>(r);
    float* depth = map.depth.ptr<float>(r);
    float* confidence = map.confidence.ptr<float>(r);
    for (int c = 0; c < packed.cols; ++c) {
      depth[c] = DequantiseDepth(static_cast<uint16_t>(in[c][2] << 8 | in[c][1]), range);
      confidence[c] = depth[c] > 0 ? in[c][0] / 255.0f : 0.0f;
    }
  }
  return map;
}

DepthMap QuantiseDepthMap(const DepthMap& map, const DepthRange& range) {
  DepthMap out{cv::Mat(map.depth.size(), CV_32FC1), cv::Mat(map.depth.size(), CV_32FC1)};
  for (int r = 0; r < map.depth.rows; ++r) {
    for (int c = 0; c < map.depth.cols; ++c) {
      const cv::Vec3b p = PackPixel(QuantiseDepth(map.depth.at<float>(r, c), range),
                                    map.confidence.at<float>(r, c));
      out.depth.at<float>(r, c) = DequantiseDepth(static_cast<uint16_t>(p[2] << 8 | p[1]), range);
      out.confidence.at<float>(r, c) = out.depth.at<float>(r, c) > 0 ? p[0] / 255.0f : 0.0f;
    }
  }
  return out;
}

absl::StatusOr<DepthMap> LoadDepthMap(const Scene& scene, const ReferenceImage& image) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadDepthMapFile(scene, image));
  const Camera camera = scene.manifest.CameraOf(image);
  return DecodeDepthMap(bytes, camera.intrinsics().width, camera.intrinsics().height,
                        image.depth_range, scene.DepthPath(image).string());
}

absl::Status WriteDepthMap(const fs::path& depth_dir, const DepthMap& map,
                           const std::string& inputs_sha256, ReferenceImage& image) {
  IBR_ASSIGN_OR_RETURN(std::string bytes, EncodeDepthMap(map, image.depth_range));
  std::error_code ec;
  fs::create_directories(depth_dir, ec);
  IBR_RETURN_IF_ERROR(WriteFileAtomic(depth_dir / DepthMapName(image.id), bytes));
  image.depth = DepthMapFile{bytes.size(), Sha256Hex(bytes), inputs_sha256};
  return absl::OkStatus();
}

}  // namespace ibr
