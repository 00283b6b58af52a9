#ifndef IBR_RENDER_REFERENCE_DEPTH_H_
#define IBR_RENDER_REFERENCE_DEPTH_H_

#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "render/patch_match_options.h"
#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

// Depth maps of the references themselves, computed once per scene: each
// reference's depth is searched from its own pixels, whose colour is known,
// against its best neighbours. (Searching from a novel view's pixels, whose
// colour is unknown, lets every wrong depth at which all references see one
// uniform colour cost nothing: an object before a plain background takes the
// background's depth and vanishes.)
//
// The method is a reference-centric plane sweep with semi-global aggregation
// and a multi-view geometric consistency check (after Collins 1996, Kang et
// al. 2001, Hirschmuller 2008, and the filtering of Schonberger et al. 2016,
// COLMAP):
// 1. Fronto-parallel planes of the reference, uniform in inverse depth over
//    its depth range, one step moving the widest neighbour's pixels by
//    `plane_step_px`; each neighbour's grey image warped onto each plane.
// 2. Cost per pixel, plane and neighbour: (1 - ZNCC) / 2 over a
//    `window` x `window` window (normalised cross-correlation is blind to
//    exposure gain and offset, which real captures have); per pixel and plane,
//    the mean of the `best_of` lowest neighbour costs, so that a neighbour
//    that has the point occluded does not count.
// 3. Semi-global aggregation along 8 paths (penalties p1 for a one-plane step,
//    p2 for a jump), winner-take-all, a parabola through the minimum's
//    neighbours for the sub-plane depth.
// 4. Confidence in [0, 1]: 0 where the reference's window is textureless
//    (grey std under `min_texture`) or the best ZNCC poor (under `min_zncc`);
//    the rest by how well the best ZNCC matches.
// 5. With every reference's map at hand (ApplyGeometricConsistency): a pixel
//    keeps its confidence only where at least `min_consistent` neighbours'
//    maps (all of them, if it has fewer) agree, confidently, with its depth
//    (relative difference under `consistency_depth`, and the point
//    reprojected back within `consistency_px`); elsewhere it gets 0. A
//    confident wrong depth is what rendering must not get.
//
// Coarse to fine (`coarse_levels`): steps 1-4 run on the views at half the
// size, and the full-size map refines the half-size one: each pixel tries the
// depths `window` pixels away (the propagation of PatchMatch stereo, Bleyer et
// al. 2011, which puts back an edge the coarse level smeared), then
// `refine_steps` plane steps either side of its own and a parabola for the
// sub-step, every hypothesis scored by the same ZNCC, each window sample
// warped by its own pixel's depth (so a slanted surface matches); then a 3x3
// median, a pixel it moved by more than a plane step losing its confidence.
// One coarse level (the default) costs a fraction of the full-size sweep,
// and with the median its confident pixels are right more often than the
// full-size sweep's, though fewer are confident; a second level is cheaper
// still and less accurate.

// Which estimator computes a reference's map: the plane sweep above, or
// PatchMatch multi-view stereo (render/patch_match.h).
enum class DepthEstimator { kSweep, kPatchMatch };

struct ReferenceDepthOptions {
  DepthEstimator estimator = DepthEstimator::kSweep;
  PatchMatchOptions patch_match;    // for kPatchMatch, which of the fields below uses `neighbours`
  int neighbours = 4;               // views matched against each reference
  int best_of = 2;                  // neighbour costs averaged per pixel and plane (the lowest)
  int min_planes = 32;              // depth hypotheses per reference, at least
  int max_planes = 192;             // and at most
  double plane_step_px = 1.0;       // parallax of one plane step in the widest neighbour, pixels
  int window = 7;                   // ZNCC window side, pixels (odd)
  double min_texture = 2.5;         // grey std of the reference's window below which a pixel
                                    // is textureless (grey levels of 255)
  double min_zncc = 0.5;            // best ZNCC (averaged as the cost is) below which a pixel
                                    // is not confident
  double p1 = 0.03;                 // SGM penalty of a one-plane step, cost units
  double p2 = 0.2;                  // SGM penalty of a larger jump, cost units
  double consistency_depth = 0.01;  // relative depth agreement with a neighbour's map
  double consistency_px = 1.0;      // reprojection agreement, pixels
  int min_consistent = 1;           // neighbours that must agree
  // Coarse to fine: the sweep and aggregation run at half the size this many
  // times over (each level half the last), and each finer level refines the
  // coarser one's depth (RefineInverseDepth in the .cc: propagation from
  // `window` pixels away, then `refine_steps` plane steps either side);
  // 0: the sweep at full size. Levels stop where the image would get
  // narrower than 4 windows.
  int coarse_levels = 1;  // in [0, 4]
  int refine_steps = 2;   // plane steps of the finer level tried either side, [1, 8]

  // OK, or INVALID_ARGUMENT naming the field and the rule.
  absl::Status Validate() const;
};

// One reference as the depth search sees it.
struct DepthView {
  Camera camera;
  cv::Mat grey;            // CV_32FC1, grey levels 0..255, the camera's size
  DepthRange depth_range;  // where to search, the camera's optical axis
};

struct ReferenceDepth {
  cv::Mat depth;                // CV_32FC1 depth along the optical axis, everywhere; where the
                                // confidence is 0 it is what the aggregation carried in: a guess
  cv::Mat confidence;           // CV_32FC1 in [0, 1]
  // CV_8UC1 of DepthProvenance (scene/io/depth_io.h) once fused and completed
  // (render/depth_fusion.h); empty: estimated wherever confident.
  cv::Mat provenance;
  std::vector<int> neighbours;  // the views it was matched against
  int planes = 0;               // hypotheses searched
};

// The views best suited to match `index` against, best first: they see its
// focus point (the geometric mean of its depth range along its axis), look
// the same way within 60 degrees, and form a triangulation angle with it
// there closest to 12 degrees (wide enough to resolve depth, narrow enough to
// see the same surfaces). Fewer than `count` when fewer qualify.
std::vector<int> SelectDepthNeighbours(const std::vector<DepthView>& views, int index, int count);

// Steps 1-4 for one reference (with DepthEstimator::kPatchMatch,
// EstimatePatchMatchDepth with `options.patch_match` instead). INVALID_ARGUMENT
// for bad options, an index or neighbour out of range (or the reference
// itself), a grey image not of its camera's size, a bad depth range, or no
// neighbour.
absl::StatusOr<ReferenceDepth> EstimateReferenceDepth(const std::vector<DepthView>& views,
                                                      int index, const std::vector<int>& neighbours,
                                                      const ReferenceDepthOptions& options);

// Step 5 over all references' maps (`maps[i]` of `views[i]`; an empty map is
// skipped and checks nothing); with DepthEstimator::kPatchMatch, its own
// geometric consistency (RefineWithGeometricConsistency, render/patch_match.h).
void ApplyGeometricConsistency(const std::vector<DepthView>& views,
                               std::vector<ReferenceDepth>& maps,
                               const ReferenceDepthOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_REFERENCE_DEPTH_H_
