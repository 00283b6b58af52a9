#ifndef IBR_RENDER_KNOWN_BACKGROUND_H_
#define IBR_RENDER_KNOWN_BACKGROUND_H_

// Known background in a view rendered from the references' depth maps: a
// reference pixel whose map says no surface (DepthProvenance::kNoSurface,
// from a foreground mask, render/foreground_mask.h) has a ray that passes
// through nothing, so every point of that ray is empty space. A target ray
// all of whose points within the depth range some reference proves empty so
// meets no surface: the view shows the background there, in the background's
// colour, and never an object's texture smeared over it.

#include <opencv2/core/mat.hpp>
#include <optional>
#include <vector>

#include "render/reference_view.h"
#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

// CV_32FC1 of `provenance`'s size (CV_8UC1 of DepthProvenance): at each
// kNoSurface pixel, the Euclidean distance in pixels from its centre to the
// nearest pixel centre that is not kNoSurface (exact), 0 elsewhere. Empty
// where `provenance` is empty or holds no kNoSurface pixel.
cv::Mat NoSurfaceDistance(const cv::Mat& provenance);

// The per-channel median of `bgr` (CV_8UC3) over the kNoSurface pixels of
// `provenance` (black where there is none): the colour of the background, as
// an import composited it.
cv::Vec3b NoSurfaceColour(const cv::Mat& bgr, const cv::Mat& provenance);

struct KnownBackground {
  cv::Mat mask;    // CV_8UC1 of the target's size: 255 where the view shows the background
  cv::Vec3b bgr;   // the colour drawn there: the median of the references' background colours
  int pixels = 0;  // set in `mask`
};

// The pixels of the target's `depth` (CV_32FC1) still at 0 whose ray is empty
// over `range`: every point of it between range.near and range.far projects,
// in one of `refs` with no-surface pixels (ReferenceView::no_surface_distance;
// derived here for a reference without its meshes), into one of them. The ray
// is walked from far to near, the references tried best first (their order);
// a no-surface pixel at distance D from any other proves the stretch of the
// ray whose projection stays within D - 1.5 px of it (a stretch of a ray
// projects onto a segment), so that deep background costs a few projections
// per pixel; each step goes at least a pixel in that reference and a 32nd of
// the range's inverse depth (the proof is sampled that finely near a
// silhouette). A point projecting behind a reference or outside its image is
// not proven by it. One colour for all (an import composites onto one):
// sampled per pixel, the references' exposures and vignetting would show as
// seams. nullopt where no reference has a no-surface pixel or no pixel is
// proven.
std::optional<KnownBackground> FindKnownBackground(const Camera& target,
                                                   const std::vector<ReferenceView>& refs,
                                                   const cv::Mat& depth, const DepthRange& range);

}  // namespace ibr

#endif  // IBR_RENDER_KNOWN_BACKGROUND_H_
