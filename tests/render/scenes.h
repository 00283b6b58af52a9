#ifndef IBR_TESTS_RENDER_SCENES_H_
#define IBR_TESTS_RENDER_SCENES_H_

// Scenes the render tests share: a built-in preset at a small size, a
// slanted textured plane and two textured layers, each with its truth.

#include <absl/status/statusor.h>

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "render/depth_warp.h"
#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/io/synth.h"

namespace ibr::testing {

// A preset at 160x120, its references rendered (named ref_000.png, ...),
// and the depth range the tests search.
struct SmallPreset {
  SynthPreset preset;
  std::vector<ReferenceView> all;
  RenderOptions options;

  explicit SmallPreset(const std::string& name);
  // The `k` references best for `target` (SelectReferences, focus at 6).
  std::vector<ReferenceView> Select(const Camera& target, int k) const;
  // PSNR over the covered pixels of `target` rendered by `method` from the
  // best `k` (the oracle given the truth's depth); expects more than half
  // of the view covered.
  double Quality(const Camera& target, RenderMethod method, int k = 3) const;
  // `options` with `method`.
  RenderOptions OptionsFor(RenderMethod method) const;
  // What `target` sees, rendered 2x2 per pixel.
  cv::Mat Truth(const Camera& target) const;
};

// A slanted textured plane seen by cameras on a line (all looking along +z):
// references at x = -b, 0, b and a target between them, with a narrower field
// of view so that every reference sees all of it. Ray-cast exactly, 2x2
// supersampled; `distance` is the plane's depth on the optical axis.
struct PlaneScene {
  std::vector<ReferenceView> refs;
  Camera target;
  cv::Mat truth;
  Eigen::Vector3d point, normal;

  PlaneScene(double baseline, double distance);
  cv::Mat Render(const Camera& camera) const;
  // The target rendered by `method` (depth range 2 to 30).
  absl::StatusOr<RenderResult> Render(RenderMethod method, RenderOptions o = {}) const;
  double Quality(const RenderResult& result) const;
  // The target's true depth (CV_32FC1).
  cv::Mat TargetDepth() const;
  // BlendWithDepth of `refs` into the target at its true depth.
  cv::Mat Blend(const std::vector<ReferenceView>& refs, const RenderOptions& options,
                cv::Mat* coverage) const;
};

// Two textured layers seen along +z: a square of half-side 0.6 at z = 3
// before a wall at z = 6. Cameras at (x, y, 0) look along +z.
struct TwoLayers {
  static Camera At(double x, double y);
  // The surface a ray meets: its point and whether it is the square.
  static Eigen::Vector3d Hit(const Ray& ray, bool* square);
  // The view of `camera`, ray-cast 2x2 per pixel, and into `depth` the world
  // z of what its pixel centres' rays meet.
  static ReferenceView Render(const Camera& camera, uint32_t id, cv::Mat* depth);
  // The depth of a camera looking along +z, from wherever on the z axis.
  static cv::Mat Depth(const Camera& camera);
  // The map of the camera At(x, y): its Depth, with `confidence`.
  static DepthMapView Map(double x, double y, cv::Mat confidence = {});
  // Of a rasterised depth against the `truth` of Depth: the pixels covered,
  // those within 1e-4 of the truth, and those between the layers (a rubber
  // sheet across the jump).
  struct Counts {
    int covered = 0, right = 0, between = 0;
  };
  static Counts Agreement(const cv::Mat& depth, const cv::Mat& truth);
};

}  // namespace ibr::testing

#endif  // IBR_TESTS_RENDER_SCENES_H_
