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
  // What the depth method's mesh is drawn from (MeshDepthOf): derived from
  // `depth` and `confidence` once, where the reference is loaded. Empty with
  // a depth map: derived again every frame.
  cv::Mat mesh_depth;
};

// The mesh depth of `ref` (ReferenceView::mesh_depth), from its depth map;
// empty without one.
cv::Mat MeshDepthOf(const ReferenceView& ref);

}  // namespace ibr

#endif  // IBR_RENDER_REFERENCE_VIEW_H_
