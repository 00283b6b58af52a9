#include "scene/io/ground_truth.h"

#include <system_error>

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
  // Asked first, so that a missing file is called missing (imread only warns).
  std::error_code error;
  if (!fs::is_regular_file(path, error)) {
    return absl::NotFoundError(path.string() + ": no such depth map");
  }
  cv::Mat depth = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (depth.empty() || depth.type() != CV_32FC1) {
    return absl::DataLossError(path.string() + ": not a single-channel float PFM depth map");
  }
  return depth;
}

}  // namespace ibr
