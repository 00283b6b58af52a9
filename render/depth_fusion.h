#ifndef IBR_RENDER_DEPTH_FUSION_H_
#define IBR_RENDER_DEPTH_FUSION_H_

// What the references' depth maps become once every one of them is
// estimated and checked for consistency (render/reference_depth.h): each
// map's holes are filled first from the others (fusion), then from the
// image itself (completion), and each pixel says which (its provenance,
// scene/io/depth_io.h).
//
// 1. Fusion (after the stereo fusion of COLMAP, Schonberger et al. 2016, run
//    the other way round): the confident depth of up to `fusion_maps` other
//    references that see what this one sees (its depth neighbours, and those
//    that have it as theirs) is drawn as a mesh into this reference's camera
//    (render/depth_warp.h); a hole takes the front-most depth on which at
//    least `min_fused_support` of those maps agree, within `fusion_depth` of
//    each other, their mean: a depth that only one other reference saw is
//    not fused (one map's outlier would be copied into every hole behind it).
// 2. Completion: what is left without depth is cut into regions along the
//    image's edges (a grey gradient over `edge_gradient`), so that a region
//    is one uniformly coloured patch; a region whose bordering pixels with
//    depth lie on one plane (affine in inverse depth over the pixel grid,
//    which a plane is, found by RANSAC within `plane_tolerance` of the
//    inverse depth and refitted) takes that plane, where at least
//    `min_plane_support` of its border pixels and half of them fit it and
//    they span it in both directions. A region beside a silhouette borders
//    two surfaces, and the larger share of its border is not always its own
//    (a uniform box face whose edges the match gave the floor's depth): the
//    plane RANSAC finds in the border the first plane leaves is a candidate
//    too, and in FuseAndCompleteDepthMaps the reference's neighbours judge
//    a region of 64 pixels or more: its pixels near its edge, lifted onto a
//    candidate, land on the same patch in a neighbour only at the right
//    depth; of two candidates, one clearly cheaper there than the other is
//    taken, even the second, even where the first fits under half the
//    border (a lone candidate is not judged: on a uniform background every
//    plane lands on the same patch). A
//    textureless wall between textured ones is completed so; a hole that no
//    plane explains (a background behind an object's silhouette, a curved
//    patch) stays a hole.
// Filled pixels carry the confidence of what filled them: `fused_confidence`
// and `completed_confidence` times the share of the border that fits.

#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/status.h"
#include "render/reference_depth.h"

namespace ibr {

struct DepthFusionOptions {
  int fusion_maps = 8;             // other references drawn into each one, at most
  int min_fused_support = 2;       // of them that must agree on a hole's depth
  double fusion_depth = 0.01;      // relative agreement between them
  float fused_confidence = 0.5f;   // of a fused pixel
  double edge_gradient = 6.0;      // grey levels per pixel (Sobel / 8) where a region ends
  int min_plane_support = 12;      // border pixels on a region's plane, at least
  double plane_tolerance = 0.005;  // of the inverse depth, a border pixel on the plane
  float completed_confidence = 0.25f;  // of a completed pixel, where every border pixel fits
  bool fuse = true;
  bool complete = true;

  // OK, or INVALID_ARGUMENT naming the field and the rule.
  absl::Status Validate() const;
};

// How a reference's map came out: shares of its pixels by provenance.
struct DepthFillStats {
  double estimated = 0, fused = 0, completed = 0, none = 0;
};

// Fusion, then completion, of every map in `maps` (`maps[i]` of `views[i]`,
// empty ones skipped), in place: their depth, confidence and provenance
// (set where it was empty: estimated wherever confident). Deterministic.
void FuseAndCompleteDepthMaps(const std::vector<DepthView>& views,
                              std::vector<ReferenceDepth>& maps, const DepthFusionOptions& options);

// Completion alone, of one map of a reference whose grey image is `grey`:
// with no neighbours to judge, a region takes the plane of half its border
// or none.
void CompleteDepthMap(const cv::Mat& grey, const DepthRange& range, ReferenceDepth& map,
                      const DepthFusionOptions& options);

DepthFillStats FillStatsOf(const ReferenceDepth& map);

}  // namespace ibr

#endif  // IBR_RENDER_DEPTH_FUSION_H_
