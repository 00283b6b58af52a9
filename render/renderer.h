#ifndef IBR_RENDER_RENDERER_H_
#define IBR_RENDER_RENDERER_H_

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "common/ids.h"
#include "render/camera.h"
#include "render/scene.h"

namespace ibr {

// View synthesis from calibrated reference images, without depth maps
// (thesis ch. 5). All methods blend the references with the same texture
// mapping (BlendWithDepth) and differ in where the depth comes from.

enum class RenderMethod {
  kAuto,        // choose per view (see RenderView), and say why
  kEpipolar,    // the thesis's: a 2D mesh, depth per vertex by epipolar search
  kPlaneSweep,  // Yang et al.'s baseline: fronto-parallel planes, per-pixel depth
  kNearest,     // the best reference, shown as it is (the movie map, §2.7.2)
  kHomography,  // one plane (or infinite depth) as the proxy
  kOracle,      // texture mapping with the ground-truth depth: the floor
};
const char* RenderMethodName(RenderMethod method);
absl::StatusOr<RenderMethod> ParseRenderMethod(const std::string& name);

struct ReferenceView {
  ImageId id;
  Camera camera;
  cv::Mat bgr;  // CV_8UC3, the camera's size
};

struct RenderOptions {
  RenderMethod method = RenderMethod::kAuto;
  int refs = 3;  // references used per view (the best by angular weight)
  DepthRange depth_range{0.5, 50};  // where depth is searched, target camera's axis

  // Epipolar mesh.
  int mesh_step = 8;              // pixels between mesh vertices
  int depth_samples = 48;         // hypotheses per vertex (the coarse search)
  int refine_samples = 0;         // if >= 3: a second search with this many
                                  // hypotheses over the 2 coarse steps around
                                  // the winner (coarse to fine)
  int patch_radius = 2;           // matching patch is (2r+1)^2 pixels
  bool inverse_depth = true;      // hypotheses uniform in 1/depth (else in depth)
  double textureless_std = 2.0;   // patch std (grey levels) under which a vertex
                                  // takes its depth from its neighbours
  double ambiguity = 0.9;         // best cost over the best away from it, above
                                  // which a vertex is ambiguous (repetitive
                                  // texture) and takes its neighbours' depth too
  // Both depth searches: the matching cost is the mean over reference pairs of
  // |grey difference| truncated at this, a pair with a reference that does not
  // see the point costing the full truncation (so a hypothesis is not favoured
  // for being seen by fewer references, nor broken by one occluded view).
  double truncation = 30;

  // Plane sweep.
  int planes = 48;   // fronto-parallel planes, uniform in 1/depth
  int window = 7;    // box window of the cost aggregation, pixels

  // Texture mapping. The thesis weighs each reference by the cosine of the
  // angle between its ray and the target's (kCosine); kRelativeAngle (after
  // Buehler et al.'s unstructured lumigraph) weighs by 1 - angle / the largest
  // angle among the references that see the point, so the best-aligned
  // reference dominates and a reference that disagrees in depth blurs less.
  enum class Blending { kCosine, kRelativeAngle };
  Blending blending = Blending::kRelativeAngle;

  // Homography: the proxy plane's depth; 0 = geometric mean of depth_range.
  double plane_depth = 0;

  // Oracle: the ground-truth depth of the target (CV_32FC1).
  cv::Mat oracle_depth;
};

struct RenderResult {
  cv::Mat bgr;                     // CV_8UC3, the target's size
  cv::Mat coverage;                // CV_8UC1: 255 where some reference sees the pixel
  cv::Mat depth;                   // CV_32FC1 depth used (empty for nearest)
  RenderMethod method = RenderMethod::kAuto;  // the method that ran
  std::string reason;              // why auto chose it, or the method's name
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

// Texture mapping with a per-pixel depth (thesis §5.2.3): each pixel's 3D point
// is projected into every reference that sees it (in front, inside the image)
// and the bilinear samples are blended with normalized weights from the angle
// between the reference ray and the target ray (see RenderOptions::blending).
void BlendWithDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                    const cv::Mat& depth, RenderOptions::Blending blending, cv::Mat* bgr,
                    cv::Mat* coverage);

// Renders one target view. INVALID_ARGUMENT for no references, a bad option
// or an oracle without depth; FAILED_PRECONDITION when no reference overlaps
// the view (nothing to render from) instead of a black image.
absl::StatusOr<RenderResult> RenderView(const Camera& target,
                                        const std::vector<ReferenceView>& refs,
                                        const RenderOptions& options);

}  // namespace ibr

#endif  // IBR_RENDER_RENDERER_H_
