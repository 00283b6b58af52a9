#ifndef IBR_RENDER_BLEND_H_
#define IBR_RENDER_BLEND_H_

// The texture mapping every rendering method ends with: the references'
// colours blended at a per-pixel depth of the target.

#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/known_background.h"
#include "render/reference_view.h"
#include "render/render_options.h"
#include "scene/camera.h"

namespace ibr {

// Texture mapping with a per-pixel depth (thesis §5.2.3): each pixel's 3D point
// is projected into every reference that sees it (in front, inside the image;
// any number of references) and the bilinear samples are blended with
// normalized weights from the angle between the reference ray and the target
// ray (RenderOptions::blending), lowered where a sample disagrees with the
// best-aligned one (RenderOptions::consistency); with RenderOptions::occlusion,
// a reference is skipped where the depth itself says it is hidden. `depth` is
// CV_32FC1 of the target's size, not positive or not finite where unknown
// (black and uncovered there).
void BlendWithDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                    const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                    cv::Mat* coverage);

// The depth method's blend (RenderMethod::kDepth, and kOracle given more
// references than RenderOptions::refs): the first RenderOptions::refs of
// `refs` (the best first) blend as BlendWithDepth does, the rest only where
// those see nothing, all under one set of exposure gains; what none sees
// takes the colour around it, so that no pixel is left black. `coverage`
// says what some reference sees. With `background` (not null), its pixels
// take its colour and count as covered before the colour around is taken.
void BlendReferenceDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                         const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                         cv::Mat* coverage, const KnownBackground* background = nullptr);

}  // namespace ibr

#endif  // IBR_RENDER_BLEND_H_
