#include "scene/ranking.h"

#include <algorithm>

#include <Eigen/Geometry>

namespace ibr {

ReferencePose ReferencePoseOf(const Rigid3d& cam_from_world) {
  const Eigen::Quaterniond world_from_cam = cam_from_world.rotation.conjugate();
  return {-(world_from_cam * cam_from_world.translation),
          world_from_cam * Eigen::Vector3d::UnitZ()};
}

Viewpoint ViewOf(const Camera& camera, double focus_depth) {
  const ReferencePose pose = ReferencePoseOf(camera.cam_from_world());
  Viewpoint view;
  view.position = pose.centre;
  view.forward = pose.forward;
  view.focus_depth = focus_depth;
  return view;
}

double InverseDistanceWeight(const Viewpoint& view, const ReferencePose& reference) {
  // The floor keeps a coincident centre finite and still the best.
  return 1.0 / std::max((reference.centre - view.position).norm(), 1e-12);
}

double AngularWeight(const Viewpoint& view, const ReferencePose& reference) {
  const Eigen::Vector3d focus = view.position + view.focus_depth * view.forward;
  const Eigen::Vector3d from_reference = focus - reference.centre;
  if (from_reference.dot(reference.forward) <= 0) return -2.0;
  const Eigen::Vector3d from_view = focus - view.position;
  return from_view.normalized().dot(from_reference.normalized());
}

Ranking::Ranking(const Viewpoint& view, const std::vector<ReferencePose>& references,
                 const WeightFunction& weight) {
  weights_.reserve(references.size());
  for (const ReferencePose& reference : references) weights_.push_back(weight(view, reference));
  Sort();
}

Ranking::Ranking(std::vector<double> weights) : weights_(std::move(weights)) { Sort(); }

void Ranking::Sort() {
  // A comparison sort: the thesis used counting sort, which needs integer keys
  // we do not have; for the hundreds to thousands of references of a scene this
  // takes microseconds.
  order_.clear();
  order_.reserve(weights_.size());
  for (size_t i = 0; i < weights_.size(); ++i) order_.emplace_back(static_cast<uint32_t>(i));
  std::stable_sort(order_.begin(), order_.end(),
                   [&](RefIndex a, RefIndex b) { return weight(a) > weight(b); });
  ranks_.assign(weights_.size(), 0);
  for (size_t i = 0; i < order_.size(); ++i) {
    const bool tie = i > 0 && weight(order_[i]) == weight(order_[i - 1]);
    ranks_[order_[i].value()] = tie ? rank(order_[i - 1]) : static_cast<int>(i) + 1;
  }
}

std::vector<RefIndex> Ranking::Top(int k) const {
  return std::vector<RefIndex>(order_.begin(),
                               order_.begin() + std::min<size_t>(k, order_.size()));
}

}  // namespace ibr
