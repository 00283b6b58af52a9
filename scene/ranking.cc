#include "scene/ranking.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace ibr {

FieldOfView FieldOfViewOf(const Intrinsics& k) {
  if (!(k.fx > 0 && k.fy > 0 && k.width > 0 && k.height > 0)) return {};
  return {-k.cx / k.fx, (k.width - k.cx) / k.fx, -k.cy / k.fy, (k.height - k.cy) / k.fy};
}

ReferencePose ReferencePoseOf(const Rigid3d& cam_from_world) {
  const Eigen::Quaterniond world_from_cam = cam_from_world.rotation.conjugate();
  ReferencePose pose(-(world_from_cam * cam_from_world.translation),
                     world_from_cam * Eigen::Vector3d::UnitZ());
  pose.cam_from_world_rotation = cam_from_world.rotation;
  return pose;
}

ReferencePose ReferencePoseOf(const Camera& camera) {
  ReferencePose pose = ReferencePoseOf(camera.cam_from_world());
  pose.fov = FieldOfViewOf(camera.intrinsics());
  return pose;
}

Viewpoint ViewOf(const Camera& camera, double focus_depth) {
  const ReferencePose pose = ReferencePoseOf(camera);
  Viewpoint view;
  view.position = pose.centre;
  view.forward = pose.forward;
  view.focus_depth = focus_depth;
  view.cam_from_world_rotation = pose.cam_from_world_rotation;
  view.fov = pose.fov;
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

double ViewCoverageWeight(const Viewpoint& view, const ReferencePose& reference) {
  const int grid = view.fov.known() ? kCoverageGrid : 1;
  const Eigen::Quaterniond world_from_view = view.cam_from_world_rotation.conjugate();
  double sum = 0;
  for (int row = 0; row < grid; ++row) {
    for (int col = 0; col < grid; ++col) {
      // The sample's point at the focus depth: on the central ray without a
      // field of view, else at the centre of its cell of the image.
      Eigen::Vector3d point = view.position + view.focus_depth * view.forward;
      if (view.fov.known()) {
        const double x = view.fov.left + (col + 0.5) / grid * (view.fov.right - view.fov.left);
        const double y = view.fov.top + (row + 0.5) / grid * (view.fov.bottom - view.fov.top);
        point = view.position + view.focus_depth * (world_from_view * Eigen::Vector3d(x, y, 1));
      }
      const Eigen::Vector3d from_reference = point - reference.centre;
      if (from_reference.dot(reference.forward) <= 0) continue;  // behind the reference
      if (reference.fov.known()) {
        const Eigen::Vector3d in_reference = reference.cam_from_world_rotation * from_reference;
        const double x = in_reference.x() / in_reference.z();
        const double y = in_reference.y() / in_reference.z();
        if (x < reference.fov.left || x > reference.fov.right || y < reference.fov.top ||
            y > reference.fov.bottom) {
          continue;  // outside its image
        }
      }
      const Eigen::Vector3d from_view = point - view.position;
      sum += std::max(0.0, from_view.normalized().dot(from_reference.normalized()));
    }
  }
  // Rounded, so that references placed symmetrically about the view tie
  // exactly (their samples' sums round differently), as ties share a rank.
  return std::round(sum / (grid * grid) * 1e12) / 1e12;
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
  return std::vector<RefIndex>(order_.begin(), order_.begin() + std::min<size_t>(k, order_.size()));
}

}  // namespace ibr
