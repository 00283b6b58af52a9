#ifndef IBR_RENDER_INTERNAL_BLEND_H_
#define IBR_RENDER_INTERNAL_BLEND_H_

// What RenderView takes from render/blend.cc beyond BlendWithDepth,
// internal to render/.

#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/reference_view.h"
#include "render/render_options.h"
#include "scene/camera.h"

namespace ibr {

// kDepth's blend: the used references, then the spare ones where those see
// nothing, then the colour around what no reference sees, never black.
void BlendReferenceDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                         const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                         cv::Mat* coverage);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_BLEND_H_
