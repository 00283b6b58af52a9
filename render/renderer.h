#ifndef IBR_RENDER_RENDERER_H_
#define IBR_RENDER_RENDERER_H_

#include <cstddef>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "render/blend.h"
#include "render/reference_view.h"
#include "render/render_options.h"
#include "scene/camera.h"
#include "scene/manifest.h"

namespace ibr {

// View synthesis from calibrated reference images (thesis ch. 5): by depth
// search without depth maps, or by warping the references' own depth maps
// where the scene ships them. All methods blend the references with the same
// texture mapping (BlendWithDepth) and differ in where the depth comes from.

// The view RenderView renders, and how it got there.
struct RenderResult {
  cv::Mat bgr;                                // CV_8UC3, the target's size
  cv::Mat coverage;                           // CV_8UC1: 255 where some reference sees the pixel
  cv::Mat depth;                              // CV_32FC1 depth used (empty for nearest);
                                              // 0 where `background` is set
  // The depth method's known background (render/known_background.h): 255
  // where the references show the target's ray to meet no surface, drawn in
  // the background's colour; empty where there is none.
  cv::Mat background;
  RenderMethod method = RenderMethod::kAuto;  // the method that ran
  std::string reason;                         // why auto chose it, or the method's name
  // The epipolar mesh's work (zero for the other methods).
  struct MeshStats {
    int coarse = 0;        // coarse vertices
    int textureless = 0;   // vertices not searched for lack of texture
    int refined = 0;       // vertices added where depth jumps, searched
    int interpolated = 0;  // vertices added elsewhere, interpolated
  };
  MeshStats mesh;
  // The depth method's share of pixels filled rather than seen: where no
  // reference's surface, as estimated or fused, covers the pixel, but one
  // it completed does (render/depth_fusion.h), or none does and the depth
  // around is taken; known background counts as seen. 0 for the other
  // methods.
  double filled = 0;
};

// The `k` references most useful for a target, best first: by the angular
// weight of thesis ch. 5 (cosine, at the target's focus point, between the
// rays from the target and the reference), ties broken by centre distance.
std::vector<size_t> SelectReferences(const Camera& target, const std::vector<Camera>& cameras,
                                     int k, double focus_depth);

// Where to search depth for a target: the scene's (references') depth range,
// widened by the target's largest distance from the references used, since a
// target that far off sees depths up to that much nearer or farther.
DepthRange TargetDepthRange(const DepthRange& scene, const Camera& target,
                            const std::vector<ReferenceView>& refs);

// Renders one target view. INVALID_ARGUMENT for no references, a reference
// image not of its camera's size, fewer than 2 references for a method that
// compares them, options that fail Validate, an oracle depth not of the
// target's size, or a reference depth map or confidence not CV_32FC1 of its
// size; FAILED_PRECONDITION when no reference overlaps the view (nothing to
// render from) instead of a black image, or for kDepth when no reference has
// a depth map.
absl::StatusOr<RenderResult> RenderView(const Camera& target,
                                        const std::vector<ReferenceView>& refs,
                                        const RenderOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_RENDERER_H_