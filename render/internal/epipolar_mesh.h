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

// Semi-global aggregation (H. Hirschmuller, "Stereo Processing by Semiglobal
// Matching and Mutual Information", PAMI 2008), on the coarse grid's vertices
// rather than on pixels: `cost` is a volume of rows x cols vertices (row after
// row) of n hypotheses each (contiguous), and each of 4 paths (both ways along
// the rows and along the columns) adds, vertex after vertex, the cheapest way
// to reach each hypothesis from the previous vertex's, where neighbours at
// hypotheses i and j pay min(p1 |i - j|, p2), minus the previous vertex's
// minimum (so that the sums stay bounded). Returns the sum of the 4 paths'
// costs, the same layout as `cost`.
std::vector<float> AggregateSemiGlobal(const std::vector<float>& cost, int rows, int cols, int n,
                                       float p1, float p2);

// The best of `count` hypotheses' costs as a fractional index: the lowest
// finite cost's (the first of equal ones), moved to the vertex of the parabola
// through it and its two neighbours where they make a minimum (not at the
// ends nor next to an infinite cost). nullopt when every cost is infinite.
std::optional<double> BestHypothesis(const float* cost, int count);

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
                                                 const RenderOptions& options, double* residual_px);

// Depth from a plane (0 where the plane is behind the target or at infinity).
cv::Mat PlaneDepthMap(const InverseDepthPlane& plane, int width, int height);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_EPIPOLAR_MESH_H_
