#include "scene/io/ground_truth.h"

#include <opencv2/imgcodecs.hpp>

namespace ibr {
namespace fs = std::filesystem;

std::string GroundTruthDepthName(const std::string& view_name) {
  return fs::path(view_name).replace_extension(".pfm").string();
}

absl::Status WriteGroundTruthDepth(const fs::path& path, const cv::Mat& depth) {
  if (!cv::imwrite(path.string(), depth)) {
    return absl::InternalError(path.string() + ": cannot write depth map");
  }
  return absl::OkStatus();
}

absl::StatusOr<cv::Mat> ReadGroundTruthDepth(const fs::path& path) {
  cv::Mat depth = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (depth.empty() || depth.type() != CV_32FC1) {
    return absl::DataLossError(path.string() + ": not a single-channel float PFM depth map");
  }
  return depth;
}

}  // namespace ibr
