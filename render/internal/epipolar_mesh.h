#ifndef IBR_RENDER_INTERNAL_EPIPOLAR_MESH_H_
#define IBR_RENDER_INTERNAL_EPIPOLAR_MESH_H_

// The epipolar mesh (thesis §5.2.3), internal to render/: RenderView's depth
// for the epipolar method, and the plane test of its auto method.

#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "render/renderer.h"

namespace ibr {

// The options given to these functions are valid (RenderOptions::Validate).

// The target's depth (CV_32FC1, optical axis; 0 where unknown) from a 2D mesh
// of vertices whose depth is searched along the references' epipolar lines
// (see RenderOptions: coarse grid, semi-global aggregation, refinement where
// depth jumps), inverse depth interpolated linearly over each triangle.
cv::Mat EpipolarMeshDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                          const RenderOptions& options, RenderResult::MeshStats* stats);

// A plane seen by the target, as its inverse depth, affine in the pixel:
// 1/depth = a x + b y + c (exact for any plane).
struct InverseDepthPlane {
  double a = 0, b = 0, c = 0;
  double At(double x, double y) const { return a * x + b * y + c; }
};

// Whether the view shows a single plane, probed on a sparse grid (about 9x7)
// of vertices searched without aggregation: the plane fitted to them (least
// squares, then again without the probes off it) when at least 12 probes are
// textured and 90% of them lie within one hypothesis step, or `jump_px` if that
// is larger, of it in pixels of parallax; nullopt otherwise (an unsure probe
// says no, so the full mesh runs). `residual_px` gets that 90th percentile.
std::optional<InverseDepthPlane> ProbeScenePlane(const Camera& target,
                                                 const std::vector<ReferenceView>& refs,
                                                 const RenderOptions& options,
                                                 double* residual_px);

// Depth from a plane (0 where the plane is behind the target or at infinity).
cv::Mat PlaneDepthMap(const InverseDepthPlane& plane, int width, int height);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_EPIPOLAR_MESH_H_
