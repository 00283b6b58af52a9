#ifndef IBR_RENDER_REFERENCE_VIEW_H_
#define IBR_RENDER_REFERENCE_VIEW_H_

// A reference image as the renderer takes it: its camera, its pixels and,
// where the scene ships them, its own depth map and confidence.

#include <opencv2/core/mat.hpp>
#include <string>
#include <utility>

#include "common/ids.h"
#include "scene/camera.h"

namespace ibr {

struct ReferenceView {
  ReferenceView() = default;
  ReferenceView(ImageId id, Camera camera, cv::Mat bgr, cv::Mat depth = {}, cv::Mat confidence = {})
      : id(id),
        camera(std::move(camera)),
        bgr(std::move(bgr)),
        depth(std::move(depth)),
        confidence(std::move(confidence)) {}

  ImageId id;
  std::string name;  // the image's file name, for messages; empty: they say its id
  Camera camera;
  cv::Mat bgr;  // CV_8UC3, the camera's size
  // The reference's own depth map (render/reference_depth.h), when the scene
  // ships one: CV_32FC1 along its optical axis, 0 where none, and its
  // confidence (CV_32FC1 in [0, 1]). Empty: the reference has none. Where it
  // has one, the blend also skips the reference at a point it sees a nearer
  // surface in front of, and weighs its samples by their confidence.
  cv::Mat depth;
  cv::Mat confidence;
  // Where each pixel's depth came from (CV_8UC1 of DepthProvenance,
  // scene/io/depth_io.h); empty: every depth estimated.
  cv::Mat provenance;
  // What the depth method's meshes are drawn from (DeriveMeshDepth): derived
  // from the map once, where the reference is loaded. Empty with a depth map:
  // derived again every frame. `seen_mesh_depth` is the mesh of the surfaces
  // seen (estimated or fused pixels), empty where that is all of them (no
  // completed pixel): the renderer draws it first, and counts what only the
  // completed pixels cover as filled, not seen.
  cv::Mat mesh_depth;
  cv::Mat seen_mesh_depth;
  // Where its map says no surface (kNoSurface, known background): each such
  // pixel's distance to the nearest pixel that is not (NoSurfaceDistance,
  // render/known_background.h), and their median colour, the background's
  // (NoSurfaceColour; with `bgr` set). Derived with the meshes; empty where
  // the map has no such pixel. The depth method draws the background where
  // the references show that the target's ray meets no surface.
  cv::Mat no_surface_distance;
  cv::Vec3b background_bgr;
};

// Sets `ref.mesh_depth`, `ref.seen_mesh_depth`, `ref.no_surface_distance` and
// `ref.background_bgr` from its depth map (all empty without one).
void DeriveMeshDepth(ReferenceView& ref);

}  // namespace ibr

#endif  // IBR_RENDER_REFERENCE_VIEW_H_
