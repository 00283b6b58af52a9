#include "render/reference_view.h"

#include "render/depth_warp.h"

namespace ibr {

cv::Mat MeshDepthOf(const ReferenceView& ref) {
  if (ref.depth.empty()) return {};
  return MeshDepth({ref.camera, ref.depth, ref.confidence}, DepthWarpOptions().min_confidence,
                   HoleClosing());
}

}  // namespace ibr
