#ifndef IBR_RENDER_RENDER_OPTIONS_H_
#define IBR_RENDER_RENDER_OPTIONS_H_

// How to render a view: the method and every method's parameters, each with
// its rule, and their validation (render/renderer.h renders with them).

#include <opencv2/core/mat.hpp>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "scene/manifest.h"

namespace ibr {

enum class RenderMethod {
  kAuto,        // choose per view (see RenderView), and say why
  kEpipolar,    // the thesis's: a 2D mesh, depth per vertex by epipolar search
  kPlaneSweep,  // Yang et al.'s baseline: fronto-parallel planes, per-pixel depth
  kNearest,     // the best reference, shown as it is (the movie map, §2.7.2)
  kHomography,  // one plane (or infinite depth) as the proxy
  kOracle,      // texture mapping with the ground-truth depth: the floor. Given more
                // references than RenderOptions::refs, it blends them as kDepth does
                // (the first `refs`, the rest only where those see nothing, no black)
  kDepth,       // the references' own depth maps, computed once per scene, warped: no search.
                // It blends the first RenderOptions::refs references given (the best
                // first) and uses any after them only where those see nothing; no pixel
                // is left black (what no reference sees takes the colour around it)
};
const char* RenderMethodName(RenderMethod method);
absl::StatusOr<RenderMethod> ParseRenderMethod(const std::string& name);

// How to render a view. Each field's rule is in its comment; Validate checks
// them all.
struct RenderOptions {
  RenderMethod method = RenderMethod::kAuto;
  int refs = 3;                     // references used per view (the best by angular weight), >= 1
  DepthRange depth_range{0.5, 50};  // where depth is searched, target camera's axis;
                                    // 0 < near < far < infinity

  // Epipolar mesh. The search starts on a coarse grid of vertices `mesh_step`
  // pixels apart, each searched over the whole depth range and the grid's costs
  // aggregated semi-globally; then each coarse cell where depth jumps is split
  // in four, again and again down to `min_step`, the new vertices searched
  // over the depths of the cell's corners; elsewhere new vertices are
  // interpolated, not searched.
  int mesh_step = 16;         // pixels between coarse vertices, >= min_step
  int min_step = 4;           // the finest step refinement goes down to, >= 1
                              // (= mesh_step: a uniform mesh, no refinement)
  int depth_samples = 64;     // hypotheses per coarse vertex, >= 2
  int refine_samples = 12;    // hypotheses per refined vertex, >= 2
  double jump_px = 4.0;       // a coarse cell is refined where the second difference of
                              // inverse depth over its vertices moves pixels by more
                              // than this (depth jumps or folds; planes never), >= 0
  int patch_radius = 2;       // matching patch is (2r+1)^2 pixels; >= 0, and 1 to 3
                              // for kZncc and kCensus (a census holds 64 taps)
  bool inverse_depth = true;  // hypotheses uniform in 1/depth (else in depth)
  // The colour-consistency cost of two patches, each in [0, 1]: truncated
  // |grey difference| (kSad, truncated at `truncation` grey levels), (1 - ZNCC)/2
  // (kZncc), or the Hamming distance of census transforms over the taps (kCensus).
  // The cost of a hypothesis is the mean over the pairs of the anchor (the
  // reference best aligned with the target, which most likely sees what the
  // target sees) with each other reference, a pair where one does not see the
  // point costing 1, so that a hypothesis is not favoured for being seen by
  // fewer references. (All pairs would cost k(k-1)/2 and match no better.)
  enum class MatchCost { kSad, kZncc, kCensus };
  MatchCost match_cost = MatchCost::kSad;
  double truncation = 30;        // kSad, and plane sweep: grey levels, > 0 and finite
  double textureless_std = 2.0;  // a vertex whose patch in the best reference has a
                                 // grey std under this along the whole epipolar segment
                                 // is not searched: it takes its depth from neighbours;
                                 // >= 0 (0: every vertex searched)
  // Semi-global aggregation over the coarse grid (Hirschmuller's SGM on the
  // mesh's vertices, 4 paths): neighbouring vertices pay `smoothness` (in cost
  // units) for a depth jump, and smoothness / 8 per pixel of parallax for a
  // smaller change. 0: winner-take-all per vertex, the textureless ones filled
  // from their neighbours. >= 0 and finite.
  double smoothness = 1.0;

  // Plane sweep.
  int planes = 48;  // fronto-parallel planes, uniform in 1/depth, >= 2
  int window = 7;   // box window of the cost aggregation, pixels, odd and >= 1

  // Texture mapping. The thesis weighs each reference by the cosine of the
  // angle between its ray and the target's (kCosine); kRelativeAngle (after
  // Buehler et al.'s unstructured lumigraph) weighs by 1 - angle / the largest
  // angle among the references that see the point, so the best-aligned
  // reference dominates and a reference that disagrees in depth blurs less.
  enum class Blending { kCosine, kRelativeAngle };
  Blending blending = Blending::kRelativeAngle;
  // kRelativeAngle only, >= 0: where more than this many references see a
  // point, the angles are taken relative to that of the first one past the
  // `blend_nearest` best (which, and those after it, get 0) rather than to
  // the worst: the unstructured lumigraph's k-nearest falloff. 0: off, every
  // reference that sees the point blends.
  int blend_nearest = 0;
  // Skip a reference at a pixel it cannot see for a nearer surface of the
  // depth map in the way: each reference gets a z-buffer of the target's depth
  // splatted into it, and a point more than 3% behind it is occluded there.
  // Off by default: with the true depth it removes the ghosts, but a searched
  // depth's wrong near blobs then hide the right reference from correct
  // pixels.
  bool occlusion = false;
  // Photo-consistency weighting, grey levels, >= 0: a reference's sample that
  // differs from the best-aligned reference's by a mean |colour difference| d
  // has its weight divided by 1 + (d / consistency)^2. 0: off, the default: it
  // gives up the averaging of the references' resampling noise, which the
  // built-in scenes gain more from.
  double consistency = 0;
  // Exposure compensation: each reference's gain against the others' is
  // estimated from the grey levels they give the same points of the view (the
  // confident ones, unsaturated), and its samples are divided by it, so that
  // references shot at different exposures blend without seams and the view
  // comes out at their mean exposure. Off: samples are blended as they are.
  bool compensate_exposure = true;

  // Depth method: the references' maps are rasterised into the view at
  // 1 / `depth_scale` of its width and height where that leaves at least
  // 160 x 120 pixels (else at its size), and each pixel takes the depth of
  // the cell it lies in: at 2, a quarter of the pixels and, through the
  // meshes' stride (about a target pixel per vertex), of the triangles, for
  // a loss at depth edges. In [1, 4]; 1: at the view's size.
  int depth_scale = 1;

  // Homography: the proxy plane's depth, >= 0 and finite; 0 = geometric mean of
  // depth_range.
  double plane_depth = 0;

  // Oracle: the ground-truth depth of the target (CV_32FC1, the target's size;
  // required for kOracle).
  cv::Mat oracle_depth;

  // OK, or INVALID_ARGUMENT naming the first field that breaks its rule, the
  // rule and the value (after Ceres' Solver::Options::IsValid), e.g.
  // "RenderOptions.mesh_step: must be >= RenderOptions.min_step (got 2 < 4)".
  // What needs the target (oracle_depth's size) is RenderView's to check.
  absl::Status Validate() const;
};

// "sad", "zncc", "census".
const char* MatchCostName(RenderOptions::MatchCost cost);
absl::StatusOr<RenderOptions::MatchCost> ParseMatchCost(const std::string& name);

}  // namespace ibr

#endif  // IBR_RENDER_RENDER_OPTIONS_H_
