#ifndef IBR_RENDER_PATCH_MATCH_OPTIONS_H_
#define IBR_RENDER_PATCH_MATCH_OPTIONS_H_

#include "absl/status/status.h"

namespace ibr {

// The options of the PatchMatch depth estimator (render/patch_match.h). Apart
// from ReferenceDepthOptions so that reference_depth.h can hold them without
// the estimator's declarations, which need its types.
struct PatchMatchOptions {
  int max_neighbours = 4;  // of the neighbours given, the first this many are matched
  // The matching window: `window` x `window` pixels, every `window_step`th
  // sampled along each axis, weighted bilaterally (spatial sigma
  // `sigma_spatial` pixels, grey sigma `sigma_grey` grey levels of 255).
  int window = 11;  // odd, [3, 31]
  int window_step = 2;
  double sigma_spatial = 5.0;
  double sigma_grey = 12.0;
  // Scales: the estimate runs at `scales` sizes, each half the last, the
  // coarsest first (a pixel takes its parent's plane at the next finer one);
  // `coarse_iterations` red-black iterations at the coarsest, then
  // `fine_iterations` at each finer one of at most `max_iterated_pixels`
  // pixels; larger ones only carry the planes to each pixel's ray and score
  // them (an iteration costs in proportion to the pixels, so a reference's
  // cost stops growing with its size). Scales stop where the image would
  // get narrower than 4 windows.
  int scales = 4;  // [1, 6]
  int coarse_iterations = 4;
  int fine_iterations = 1;
  int max_iterated_pixels = 320 * 240;
  // Multi-hypothesis sampling: a pixel tries, of each of 8 regions around it
  // (4 V-shaped near ones, 4 long strips), the plane that has the lowest cost
  // there; the strips reach `far_reach` pixels out, every second pixel.
  int far_reach = 23;  // odd, [3, 63]
  // Per-pixel view selection (after ACMH): a neighbour weighs, for a pixel,
  // by how well the candidates match in it; a candidate's cost counts as
  // good below `good_cost` and bad above `bad_cost` ((1 - NCC) in [0, 2]).
  double good_cost = 0.8;
  double bad_cost = 1.2;
  // Confidence in [0, 1]: 0 where the reference's window is textureless
  // (grey std under `min_texture`) or the chosen plane's cost is over
  // `max_cost`; the rest falls linearly from 1 at cost 0 to 0 at max_cost.
  double min_texture = 2.5;
  double max_cost = 0.6;  // (0, 2)
  // Geometric consistency (RefineWithGeometricConsistency): iterations (at
  // the largest size of at most `max_iterated_pixels`, then carried to the
  // full size) whose cost adds `geometric_weight` times the forward-backward
  // reprojection error into each neighbour's map (clipped at
  // `max_geometric_px`); then a pixel keeps its confidence where at least
  // `min_consistent` neighbours' maps (all of them, if it has fewer) agree:
  // relative depth under `consistency_depth` and the point back within
  // max(`consistency_px`, `error_factor` x the pair's median
  // forward-backward error) pixels; the depth tolerance widens by the same
  // ratio.
  int geometric_iterations = 1;  // [0, 8]
  double geometric_weight = 0.2;
  double max_geometric_px = 3.0;
  double consistency_depth = 0.01;
  double consistency_px = 1.0;
  double error_factor = 2.0;
  int min_consistent = 1;
  unsigned seed = 1;  // of every pixel's random numbers (the output depends on nothing else)

  // OK, or INVALID_ARGUMENT naming the field and the rule.
  absl::Status Validate() const;
};

}  // namespace ibr

#endif  // IBR_RENDER_PATCH_MATCH_OPTIONS_H_
