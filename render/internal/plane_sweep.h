#ifndef IBR_RENDER_INTERNAL_PLANE_SWEEP_H_
#define IBR_RENDER_INTERNAL_PLANE_SWEEP_H_

// The plane sweep method (RenderMethod::kPlaneSweep), internal to render/.

#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/reference_view.h"
#include "render/render_options.h"
#include "scene/camera.h"

namespace ibr {

// The target's depth (CV_32FC1, optical axis) by a plane sweep (R. Yang et
// al.'s multi-view baseline, after Collins' space sweep): RenderOptions::planes
// fronto-parallel planes of the target, uniform in inverse depth over
// depth_range; on each, every reference's grey image warped into the target,
// the cost the truncated differences of the best-aligned reference with each
// other one (as the epipolar search's), box-filtered over a
// RenderOptions::window square; each pixel takes the depth of its cheapest
// plane. At least 2 references; the options are valid.
cv::Mat PlaneSweepDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                        const RenderOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_PLANE_SWEEP_H_
