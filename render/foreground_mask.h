#ifndef IBR_RENDER_FOREGROUND_MASK_H_
#define IBR_RENDER_FOREGROUND_MASK_H_

// What `ibr scene depth` makes of a reference's foreground mask
// (scene/io/mask_io.h): the pixels it calls background are known to show no
// surface, so the reference's depth map says so (DepthProvenance::kNoSurface)
// rather than leaving them holes for fusion and completion to fill with an
// object's depth.

#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/reference_depth.h"
#include "scene/scene.h"

namespace ibr {

// Where `mask` is kMaskBackground, `map`'s pixel gets no depth, confidence 0
// and provenance kNoSurface, which fusion and completion
// (render/depth_fusion.h) never fill; elsewhere the map is as estimated (its
// provenance set where it was empty: estimated wherever confident). An empty
// mask or map changes nothing; a mask of another size than the map is a
// broken invariant (CHECK).
void ApplyForegroundMask(const cv::Mat& mask, ReferenceDepth& map);

// The foreground masks of `scene`'s references, by manifest index: decoded
// where listed and present (Scene::HasMask), empty elsewhere. One that does
// not decode is left empty with a warning, as loading leaves a corrupt one.
std::vector<cv::Mat> LoadForegroundMasks(const Scene& scene);

}  // namespace ibr

#endif  // IBR_RENDER_FOREGROUND_MASK_H_
