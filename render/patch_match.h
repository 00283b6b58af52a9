#ifndef IBR_RENDER_PATCH_MATCH_H_
#define IBR_RENDER_PATCH_MATCH_H_

#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "render/patch_match_options.h"
#include "render/reference_depth.h"

namespace ibr {

// PatchMatch multi-view stereo from each reference (after Schonberger et al.
// 2016, COLMAP, and Xu and Tao 2019, ACMH and ACMM), the alternative to the
// plane sweep of reference_depth.h (ReferenceDepthOptions::estimator):
// 1. A slanted plane per pixel (depth along the optical axis and a normal,
//    in the reference's camera frame), random at the coarsest scale.
// 2. Red-black iterations: the pixels of one colour update in parallel,
//    reading only the other colour's planes. Each tries its own plane and,
//    of each of 8 regions around it (ACMH's multi-hypothesis sampling: 4
//    V-shaped near ones, 4 long strips), the plane of lowest cost there,
//    carried to its own ray; then the best one perturbed in depth, normal
//    or both (and at the coarsest scale random planes as well), the
//    perturbation halving per iteration.
// 3. A plane's cost in a neighbour: 1 - the bilaterally weighted NCC of the
//    reference's sparse window (`window` x `window`, every `window_step`th
//    pixel) against the neighbour sampled through the plane's homography.
//    Across neighbours: ACMH's per-pixel view selection, each neighbour
//    weighed by how well the candidates match in it (a neighbour that has
//    the point occluded matches none well and gets no weight); where none
//    qualifies, the mean of the best two.
// 4. Coarse to fine: `scales` sizes, each half the last; each finer scale
//    starts from its parent pixels' planes, so a weakly textured area keeps
//    what the coarse scale's wider window found.
// 5. Confidence in [0, 1]: 0 where the reference's window is textureless or
//    the cost over `max_cost`; otherwise falling linearly with the cost.
// 6. With every reference's map (RefineWithGeometricConsistency, ACMM's
//    geometric consistency): full-size iterations whose cost adds the
//    forward-backward reprojection error through each neighbour's map, then
//    the filter that keeps a pixel's confidence only where enough
//    neighbours' maps agree, its tolerance set from each pair's measured
//    median reprojection error, so that a calibration error of a pixel or so
//    widens it rather than rejecting everything.
// Deterministic: every pixel's random numbers come from a fixed seed, and
// red-black writes are disjoint.

// Steps 1-5 for one reference against the first `max_neighbours` of
// `neighbours`; the map's `neighbours` are those matched and `planes` 0.
// INVALID_ARGUMENT as EstimateReferenceDepth, or for bad options.
absl::StatusOr<ReferenceDepth> EstimatePatchMatchDepth(const std::vector<DepthView>& views,
                                                       int index,
                                                       const std::vector<int>& neighbours,
                                                       const PatchMatchOptions& options);

// The median forward-backward reprojection error, pixels, of `maps[from]`'s
// confident pixels through `maps[to]`: each pixel's point projected into
// `to`, lifted at its map's depth there (where that is confident) and
// projected back. A well calibrated pair measures a fraction of a pixel; a
// camera off by a pixel, about that. nullopt where no pixel reprojects (an
// empty map, nothing seen by both).
std::optional<double> MedianReprojectionError(const std::vector<DepthView>& views,
                                              const std::vector<ReferenceDepth>& maps, int from,
                                              int to);

// Step 6 over all references' maps (`maps[i]` of `views[i]`, as
// EstimatePatchMatchDepth gives them; an empty map is skipped and checks
// nothing). Every map is refined from the others' unrefined ones, so the
// result does not depend on the order.
void RefineWithGeometricConsistency(const std::vector<DepthView>& views,
                                    std::vector<ReferenceDepth>& maps,
                                    const PatchMatchOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_PATCH_MATCH_H_
