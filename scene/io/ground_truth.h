#ifndef IBR_SCENE_IO_GROUND_TRUTH_H_
#define IBR_SCENE_IO_GROUND_TRUTH_H_

#include <filesystem>
#include <opencv2/core/mat.hpp>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ibr {

// The true depth of a view, as the synthetic scenes write it beside their
// images (synth.h: OUT/truth/depth/, OUT/targets/depth/): a single-channel
// float PFM file of depth along the optical axis, 0 where the view sees no
// surface. Unlike the depth maps a scene ships (depth_io.h), it is exact:
// float32, not quantised, and never part of the manifest.

// The ground-truth file of a view: "ref_003.png" -> "ref_003.pfm".
std::string GroundTruthDepthName(const std::string& view_name);

// Writes `depth` (CV_32FC1) to `path`. INTERNAL when it cannot be written.
absl::Status WriteGroundTruthDepth(const std::filesystem::path& path, const cv::Mat& depth);

// Reads a file that WriteGroundTruthDepth wrote (CV_32FC1). DATA_LOSS names
// `path` when it is missing or not a single-channel float image.
absl::StatusOr<cv::Mat> ReadGroundTruthDepth(const std::filesystem::path& path);

}  // namespace ibr

#endif  // IBR_SCENE_IO_GROUND_TRUTH_H_
