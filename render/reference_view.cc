#include "render/reference_view.h"

#include <opencv2/core.hpp>

#include "render/depth_warp.h"
#include "render/known_background.h"
#include "scene/io/depth_io.h"

namespace ibr {

void DeriveMeshDepth(ReferenceView& ref) {
  ref.mesh_depth.release();
  ref.seen_mesh_depth.release();
  ref.no_surface_distance.release();
  ref.background_bgr = cv::Vec3b();
  if (ref.depth.empty()) return;
  const float floor = DepthWarpOptions().min_confidence;
  ref.mesh_depth = MeshDepth({ref.camera, ref.depth, ref.confidence}, floor, HoleClosing());
  if (ref.provenance.empty()) return;
  ref.no_surface_distance = NoSurfaceDistance(ref.provenance);
  if (!ref.no_surface_distance.empty() && !ref.bgr.empty()) {
    ref.background_bgr = NoSurfaceColour(ref.bgr, ref.provenance);
  }
  const cv::Mat completed = ref.provenance == static_cast<uchar>(DepthProvenance::kCompleted);
  if (cv::countNonZero(completed) == 0) return;
  cv::Mat seen = ref.depth.clone();
  seen.setTo(0.0f, completed);
  ref.seen_mesh_depth = MeshDepth({ref.camera, seen, ref.confidence}, floor, HoleClosing());
}

}  // namespace ibr
