#ifndef IBR_SCENE_RANKING_H_
#define IBR_SCENE_RANKING_H_

#include <functional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/ids.h"
#include "scene/camera.h"

namespace ibr {

// A camera's image in normalized coordinates (x/z, y/z of points in the
// camera's frame; x right, y down): the pixel rectangle [0, width] x [0,
// height] through the intrinsics. Unknown (all 0) where only a pose is given.
struct FieldOfView {
  double left = 0, right = 0;  // x/z at the image's left and right edges
  double top = 0, bottom = 0;  // y/z at its top and bottom edges
  bool known() const { return right > left && bottom > top; }
};
FieldOfView FieldOfViewOf(const Intrinsics& intrinsics);

// The virtual camera, as the buffer manager sees it.
struct Viewpoint {
  Viewpoint() = default;
  Viewpoint(const Eigen::Vector3d& position, const Eigen::Vector3d& forward, double focus_depth)
      : position(position), forward(forward), focus_depth(focus_depth) {}

  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // camera centre, world
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();  // unit viewing direction, world
  double focus_depth = 5.0;  // distance to the point the view is about, scene units
  // The frustum, for ViewCoverageWeight: the camera's rotation (its +z is
  // `forward`) and image. With the image unknown the view is its central ray.
  Eigen::Quaterniond cam_from_world_rotation = Eigen::Quaterniond::Identity();
  FieldOfView fov;
};

// What ranking needs of a reference image.
struct ReferencePose {
  ReferencePose() = default;
  // A pose alone (the simulator's, the thesis's): the frustum unknown.
  ReferencePose(const Eigen::Vector3d& centre, const Eigen::Vector3d& forward)
      : centre(centre), forward(forward) {}

  Eigen::Vector3d centre = Eigen::Vector3d::Zero();    // camera centre, world
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();  // unit viewing direction, world
  // For ViewCoverageWeight: the rotation (its +z is `forward`) and image; with
  // the image unknown the reference sees everything in front of it.
  Eigen::Quaterniond cam_from_world_rotation = Eigen::Quaterniond::Identity();
  FieldOfView fov;
};

// The centre and viewing direction (+z of the camera) of a pose, with its
// rotation; the field of view unknown.
ReferencePose ReferencePoseOf(const Rigid3d& cam_from_world);
// The same with the camera's field of view.
ReferencePose ReferencePoseOf(const Camera& camera);

// A camera as the viewpoint the buffer manager ranks for, looking at the point
// `focus_depth` in front of it, with its frustum.
Viewpoint ViewOf(const Camera& camera, double focus_depth);

// A weight function: larger is more useful for rendering the viewpoint. Only
// the order it induces matters to the buffer (thesis §4.3: policies need the
// relative order of the references, not their absolute weights).
using WeightFunction = std::function<double(const Viewpoint&, const ReferencePose&)>;

// Thesis ch. 3: the inverse of the distance between the centres.
double InverseDistanceWeight(const Viewpoint& view, const ReferencePose& reference);

// Thesis ch. 5 (after Buehler et al.'s unstructured lumigraph): the cosine of
// the angle, at the focus point in front of the viewpoint, between the ray
// from the viewpoint and the ray from the reference; a reference that has the
// focus point behind it gets -2, below any cosine.
double AngularWeight(const Viewpoint& view, const ReferencePose& reference);

// Beyond the thesis (its rankings look at the centres, or at one focus point):
// what a reference can texture of the view. The view's image is sampled on a
// kCoverageGrid x kCoverageGrid grid of rays, each to the point at
// `focus_depth` along the optical axis; a sample counts where that point lies
// in front of the reference and inside its image, weighted by the cosine of
// the angle at the point between the view's ray and the reference's (0 past
// 90 degrees, as after Buehler et al.'s angular penalty). The weight is the
// mean over the samples, in [0, 1]: the share of the view the reference sees,
// discounted by how obliquely. So a camera turned or pitched in place ranks
// first the references looking where it now looks, which centre distance and
// AngularWeight (whose one point may sit at the edge of a reference that sees
// nothing else of the view) do not. Where neither field of view is known it is
// AngularWeight's cosine at the focus point, 0 when the point is behind.
inline constexpr int kCoverageGrid = 5;
double ViewCoverageWeight(const Viewpoint& view, const ReferencePose& reference);

// The order of all references for one viewpoint. Ranks are 1-based order
// statistics with ties sharing the best rank ("1224"): two references at the
// same distance both rank 1, which is why the thesis's ideal average rank of
// two images is 1.0 or 1.5. References are named by their RefIndex: the
// position of their pose in `references` (of their weight in `weights`).
class Ranking {
 public:
  Ranking() = default;
  Ranking(const Viewpoint& view, const std::vector<ReferencePose>& references,
          const WeightFunction& weight);
  // Weights given directly (tests, replays).
  explicit Ranking(std::vector<double> weights);

  int size() const { return static_cast<int>(weights_.size()); }
  double weight(RefIndex image) const { return weights_[image.value()]; }
  int rank(RefIndex image) const { return ranks_[image.value()]; }
  // All references, best first; ties in index order.
  const std::vector<RefIndex>& order() const { return order_; }
  // The `k` best references (the ideal set for k texture slots).
  std::vector<RefIndex> Top(int k) const;

 private:
  void Sort();

  std::vector<double> weights_;  // by index
  std::vector<RefIndex> order_;
  std::vector<int> ranks_;  // by index
};

}  // namespace ibr

#endif  // IBR_SCENE_RANKING_H_
