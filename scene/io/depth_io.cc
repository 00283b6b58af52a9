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

// The provenance a pixel is stored with, by the rule of DepthMap::provenance.
uchar StoredProvenance(uint16_t code, DepthProvenance provenance) {
  if (code == 0) {
    return static_cast<uchar>(provenance == DepthProvenance::kNoSurface ? DepthProvenance::kNoSurface
                                                                        : DepthProvenance::kNone);
  }
  if (provenance == DepthProvenance::kNone || provenance == DepthProvenance::kNoSurface) {
    return static_cast<uchar>(DepthProvenance::kEstimated);
  }
  return static_cast<uchar>(provenance);
}

// The pixel's bytes in OpenCV's BGRA order: blue confidence, green the low
// byte, red the high byte of the depth code, alpha the provenance.
cv::Vec4b PackPixel(float depth, float confidence, DepthProvenance provenance,
                    const DepthRange& range) {
  const uint16_t code = QuantiseDepth(depth, range);
  const auto c = static_cast<uchar>(std::lround(std::clamp(confidence, 0.0f, 1.0f) * 255.0f));
  return {code == 0 ? uchar{0} : c, static_cast<uchar>(code & 0xff),
          static_cast<uchar>(code >> 8), StoredProvenance(code, provenance)};
}

// Back from the bytes: depth, confidence, provenance.
void UnpackPixel(const cv::Vec4b& p, const DepthRange& range, float* depth, float* confidence,
                 uchar* provenance) {
  *depth = DequantiseDepth(static_cast<uint16_t>(p[2] << 8 | p[1]), range);
  *confidence = *depth > 0 ? p[0] / 255.0f : 0.0f;
  *provenance = p[3];
}

absl::Status CheckMaps(const DepthMap& map) {
  if (map.depth.type() != CV_32FC1 || map.confidence.type() != CV_32FC1 ||
      map.depth.size() != map.confidence.size() || map.depth.empty()) {
    return absl::InvalidArgumentError(
        "depth map: depth and confidence must be non-empty CV_32FC1 maps of one size");
  }
  if (!map.provenance.empty()) {
    double most = 0;
    if (map.provenance.type() == CV_8UC1 && map.provenance.size() == map.depth.size()) {
      cv::minMaxLoc(map.provenance, nullptr, &most);
    }
    if (map.provenance.type() != CV_8UC1 || map.provenance.size() != map.depth.size() ||
        most >= kDepthProvenanceCount) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "depth map: provenance must be empty or a CV_8UC1 map of the depth's size with values "
          "below %d",
          kDepthProvenanceCount));
    }
  }
  return absl::OkStatus();
}

// The map as stored: BGRA bytes per pixel.
cv::Mat Pack(const DepthMap& map, const DepthRange& range) {
  cv::Mat packed(map.depth.size(), CV_8UC4);
  for (int r = 0; r < packed.rows; ++r) {
    const float* depth = map.depth.ptr<float>(r);
    const float* confidence = map.confidence.ptr<float>(r);
    cv::Vec4b* out = packed.ptr<cv::Vec4b>(r);
    for (int c = 0; c < packed.cols; ++c) {
      out[c] = PackPixel(depth[c], confidence[c], ProvenanceAt(map, r, c), range);
    }
  }
  return packed;
}

DepthMap Unpack(const cv::Mat& packed, const DepthRange& range) {
  DepthMap map{cv::Mat(packed.size(), CV_32FC1), cv::Mat(packed.size(), CV_32FC1),
               cv::Mat(packed.size(), CV_8UC1)};
  for (int r = 0; r < packed.rows; ++r) {
    const cv::Vec4b* in = packed.ptr<cv::Vec4b>(r);
    for (int c = 0; c < packed.cols; ++c) {
      UnpackPixel(in[c], range, &map.depth.ptr<float>(r)[c], &map.confidence.ptr<float>(r)[c],
                  &map.provenance.ptr<uchar>(r)[c]);
    }
  }
  return map;
}

}  // namespace

const char* DepthProvenanceName(DepthProvenance provenance) {
  switch (provenance) {
    case DepthProvenance::kNone:
      return "none";
    case DepthProvenance::kEstimated:
      return "estimated";
    case DepthProvenance::kFused:
      return "fused";
    case DepthProvenance::kCompleted:
      return "completed";
    case DepthProvenance::kNoSurface:
      return "no surface";
  }
  return "?";
}

DepthProvenance ProvenanceAt(const DepthMap& map, int r, int c) {
  if (!map.provenance.empty()) return static_cast<DepthProvenance>(map.provenance.at<uchar>(r, c));
  return map.depth.at<float>(r, c) > 0 ? DepthProvenance::kEstimated : DepthProvenance::kNone;
}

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
  IBR_RETURN_IF_ERROR(CheckMaps(map));
  if (!ValidRange(range)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("depth map: depth range near %g, far %g: need 0 < near < far < inf",
                        range.near, range.far));
  }
  std::vector<uchar> buffer;
  if (!cv::imencode(".png", Pack(map, range), buffer, {cv::IMWRITE_PNG_COMPRESSION, 6})) {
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
  IBR_ASSIGN_OR_RETURN(cv::Mat packed, DecodeImage(bytes, source, DecodedChannels::kAsStored));
  if ((packed.type() != CV_8UC3 && packed.type() != CV_8UC4) || packed.cols != width ||
      packed.rows != height) {
    return absl::DataLossError(absl::StrCat(
        source,
        ": not an 8-bit RGB or RGBA PNG depth map (DEPTH_ENCODING_PNG_INVERSE16_CONFIDENCE8"
        "[_PROVENANCE8])"));
  }
  if (packed.type() == CV_8UC3) {
    // The RGB form: every depth estimated.
    cv::Mat alpha(packed.size(), CV_8UC1, cv::Scalar(0)), rgba;
    cv::merge(std::vector<cv::Mat>{packed, alpha}, rgba);
    for (int r = 0; r < rgba.rows; ++r) {
      for (int c = 0; c < rgba.cols; ++c) {
        cv::Vec4b& p = rgba.at<cv::Vec4b>(r, c);
        p[3] = (p[1] | p[2]) != 0 ? static_cast<uchar>(DepthProvenance::kEstimated) : uchar{0};
      }
    }
    packed = rgba;
  }
  DepthMap map = Unpack(packed, range);
  for (int r = 0; r < packed.rows; ++r) {
    for (int c = 0; c < packed.cols; ++c) {
      const uchar p = map.provenance.at<uchar>(r, c);
      const bool has_depth = map.depth.at<float>(r, c) > 0;
      const bool surface = p == static_cast<uchar>(DepthProvenance::kEstimated) ||
                           p == static_cast<uchar>(DepthProvenance::kFused) ||
                           p == static_cast<uchar>(DepthProvenance::kCompleted);
      if (p >= kDepthProvenanceCount || has_depth != surface) {
        return absl::DataLossError(absl::StrFormat(
            "%s: pixel (%d, %d): provenance %d %s depth (0 none, 1 estimated, 2 fused, 3 "
            "completed, 4 no surface; only 1-3 have depth)",
            source, c, r, p, has_depth ? "with" : "without"));
      }
    }
  }
  return map;
}

DepthMap QuantiseDepthMap(const DepthMap& map, const DepthRange& range) {
  return Unpack(Pack(map, range), range);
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
  image.depth = DepthMapFile{bytes.size(), Sha256Hex(bytes), inputs_sha256,
                             DepthEncoding::kInverse16Confidence8Provenance8};
  return absl::OkStatus();
}

}  // namespace ibr
