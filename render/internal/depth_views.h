#ifndef IBR_RENDER_INTERNAL_DEPTH_VIEWS_H_
#define IBR_RENDER_INTERNAL_DEPTH_VIEWS_H_

// What both depth estimators of the references (reference_depth.h,
// patch_match.h) need of their views, internal to render/.

#include <vector>

#include "absl/status/status.h"
#include "render/reference_depth.h"

namespace ibr {

// OK where `index` and `neighbours` are among `views` (no neighbour the
// reference itself), their grey images are CV_32FC1 of their cameras' size,
// the reference's depth range is 0 < near < far, finite, and there is a
// neighbour at all; otherwise INVALID_ARGUMENT saying which.
absl::Status CheckDepthViews(const std::vector<DepthView>& views, int index,
                             const std::vector<int>& neighbours);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_DEPTH_VIEWS_H_
