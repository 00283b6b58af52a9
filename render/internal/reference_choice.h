#ifndef IBR_RENDER_INTERNAL_REFERENCE_CHOICE_H_
#define IBR_RENDER_INTERNAL_REFERENCE_CHOICE_H_

// Which reference and which plane the methods start from, and how the depth
// method splits its references, internal to render/: shared by the method
// choice (render/renderer.cc), the blend and the plane sweep.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

#include "render/reference_view.h"
#include "render/render_options.h"
#include "render/renderer.h"
#include "scene/camera.h"

namespace ibr {

// The homography's proxy plane: RenderOptions::plane_depth, or where that is
// 0 the geometric mean of the depth range.
inline double PlaneDepth(const RenderOptions& options) {
  return options.plane_depth > 0 ? options.plane_depth
                                 : std::sqrt(options.depth_range.near * options.depth_range.far);
}

// The reference best aligned with the target (SelectReferences' first).
inline size_t BestAligned(const Camera& target, const std::vector<ReferenceView>& refs,
                          double focus_depth) {
  std::vector<Camera> cameras;
  for (const ReferenceView& ref : refs) cameras.push_back(ref.camera);
  return SelectReferences(target, cameras, 1, focus_depth)[0];
}

// kDepth's references: the first `options.refs` (the caller's best) blend;
// the rest only fill what those do not see.
inline std::pair<std::vector<ReferenceView>, std::vector<ReferenceView>> SplitForDepth(
    const std::vector<ReferenceView>& refs, const RenderOptions& options) {
  const size_t used = std::min(refs.size(), static_cast<size_t>(options.refs));
  return {{refs.begin(), refs.begin() + static_cast<std::ptrdiff_t>(used)},
          {refs.begin() + static_cast<std::ptrdiff_t>(used), refs.end()}};
}

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_REFERENCE_CHOICE_H_
