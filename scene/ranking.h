#ifndef IBR_SCENE_RANKING_H_
#define IBR_SCENE_RANKING_H_

#include <functional>
#include <vector>

#include <Eigen/Core>

#include "common/ids.h"
#include "scene/camera.h"

namespace ibr {

// The virtual camera, as the buffer manager sees it.
struct Viewpoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // camera centre, world
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();  // unit viewing direction, world
  double focus_depth = 5.0;  // distance to the point the view is about, scene units
};

// What ranking needs of a reference image.
struct ReferencePose {
  Eigen::Vector3d centre;   // camera centre, world
  Eigen::Vector3d forward;  // unit viewing direction, world
};

// The centre and viewing direction (+z of the camera) of a pose.
ReferencePose ReferencePoseOf(const Rigid3d& cam_from_world);

// A camera as the viewpoint the buffer manager ranks for, looking at the point
// `focus_depth` in front of it.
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

  std::vector<double> weights_;   // by index
  std::vector<RefIndex> order_;
  std::vector<int> ranks_;        // by index
};

}  // namespace ibr

#endif  // IBR_SCENE_RANKING_H_
