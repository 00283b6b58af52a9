#include "render/foreground_mask.h"

#include <glog/logging.h>

#include <opencv2/core.hpp>

#include "scene/io/depth_io.h"
#include "scene/io/mask_io.h"

namespace ibr {

void ApplyForegroundMask(const cv::Mat& mask, ReferenceDepth& map) {
  if (mask.empty() || map.depth.empty()) return;
  CHECK_EQ(mask.type(), CV_8UC1);
  CHECK(mask.size() == map.depth.size()) << "mask " << mask.size() << ", map " << map.depth.size();
  if (map.provenance.empty()) {
    map.provenance = cv::Mat(map.depth.size(), CV_8UC1,
                             cv::Scalar(static_cast<uchar>(DepthProvenance::kNone)));
    map.provenance.setTo(static_cast<uchar>(DepthProvenance::kEstimated),
                         (map.confidence > 0) & (map.depth > 0));
  }
  const cv::Mat background = mask == kMaskBackground;
  map.depth.setTo(0.0f, background);
  map.confidence.setTo(0.0f, background);
  map.provenance.setTo(static_cast<uchar>(DepthProvenance::kNoSurface), background);
}

std::vector<cv::Mat> LoadForegroundMasks(const Scene& scene) {
  std::vector<cv::Mat> masks(scene.manifest.images.size());
  for (size_t i = 0; i < masks.size(); ++i) {
    const ReferenceImage& image = scene.manifest.images[i];
    if (!scene.HasMask(image.id)) continue;
    absl::StatusOr<cv::Mat> mask = LoadMask(scene, image);
    if (mask.ok()) {
      masks[i] = *std::move(mask);
    } else {
      LOG(WARNING) << mask.status().message() << "; the mask is not used";
    }
  }
  return masks;
}

}  // namespace ibr
