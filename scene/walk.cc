#include "scene/walk.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "scene/ranking.h"

namespace ibr {
namespace {

Rigid3d PoseAt(const Eigen::Vector3d& centre, const Eigen::Quaterniond& cam_from_world) {
  Rigid3d pose;
  pose.rotation = cam_from_world.normalized();
  pose.translation = -(pose.rotation * centre);
  return pose;
}

// A camera at `centre` looking along `forward`, with image y along `down`
// (projected to be orthogonal to forward).
Rigid3d LookAlong(const Eigen::Vector3d& centre, const Eigen::Vector3d& forward,
                  const Eigen::Vector3d& down) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = down.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  return PoseAt(centre, Eigen::Quaterniond(world_from_cam.transpose()));
}
}  // namespace

absl::StatusOr<std::vector<Rigid3d>> MakeWalk(const SceneManifest& manifest,
                                              const std::string& kind, int frames, uint64_t seed) {
  if (manifest.images.empty()) return absl::InvalidArgumentError("the scene has no image");
  if (frames < 1) return absl::InvalidArgumentError("a walk needs at least one frame");
  std::vector<Eigen::Vector3d> centres;
  Eigen::Vector3d mean_centre = Eigen::Vector3d::Zero(), mean_forward = Eigen::Vector3d::Zero(),
                  mean_down = Eigen::Vector3d::Zero();
  for (const ReferenceImage& image : manifest.images) {
    const ReferencePose pose = ReferencePoseOf(image.cam_from_world);
    centres.push_back(pose.centre);
    mean_centre += pose.centre;
    mean_forward += pose.forward;
    mean_down += image.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitY();
  }
  const double n = static_cast<double>(centres.size());
  mean_centre /= n;
  mean_forward.normalize();
  mean_down.normalize();
  const double focus = std::sqrt(manifest.depth_range.near * manifest.depth_range.far);
  std::vector<Rigid3d> poses;
  if (kind == "seed") {
    const int segments = std::max<int>(1, static_cast<int>(centres.size()) - 1);
    for (int f = 0; f < frames; ++f) {
      const double s = frames == 1 ? 0 : static_cast<double>(f) * segments / (frames - 1);
      const int i = std::min(static_cast<int>(s), segments - 1);
      const int j = std::min<int>(i + 1, static_cast<int>(centres.size()) - 1);
      const double t = s - i;
      const Eigen::Quaterniond qi = manifest.images[i].cam_from_world.rotation;
      const Eigen::Quaterniond qj = manifest.images[j].cam_from_world.rotation;
      poses.push_back(PoseAt((1 - t) * centres[i] + t * centres[j], qi.slerp(t, qj)));
    }
  } else if (kind == "orbit") {
    const Eigen::Vector3d target = mean_centre + focus * mean_forward;
    double radius = 0;
    for (const auto& c : centres) radius += (c - target).norm() / n;
    // The circle lies in the plane orthogonal to `down`, starting behind the
    // references' mean centre.
    Eigen::Vector3d u = mean_centre - target;
    u -= u.dot(mean_down) * mean_down;
    if (u.norm() < 1e-9) u = mean_down.unitOrthogonal();
    u.normalize();
    const Eigen::Vector3d v = mean_down.cross(u);
    const Eigen::Vector3d height = (mean_centre - target).dot(mean_down) * mean_down;
    for (int f = 0; f < frames; ++f) {
      const double a = 2 * M_PI * f / frames;
      const Eigen::Vector3d c = target + height + radius * (std::cos(a) * u + std::sin(a) * v);
      poses.push_back(LookAlong(c, target - c, mean_down));
    }
  } else if (kind == "random") {
    Eigen::Vector3d lo = centres[0], hi = centres[0];
    double baseline = 0;
    for (size_t i = 0; i < centres.size(); ++i) {
      lo = lo.cwiseMin(centres[i]);
      hi = hi.cwiseMax(centres[i]);
      double nearest = 1e300;
      for (size_t j = 0; j < centres.size(); ++j) {
        if (i != j) nearest = std::min(nearest, (centres[i] - centres[j]).norm());
      }
      if (centres.size() > 1) baseline += nearest / n;
    }
    if (baseline <= 0) baseline = 0.1 * focus;
    lo.array() -= baseline;
    hi.array() += baseline;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> turn(0, 0.15);
    std::uniform_real_distribution<double> uniform(0, 2 * M_PI);
    Eigen::Vector3d c = centres[0];
    const Eigen::Vector3d side = mean_down.cross(mean_forward).normalized();
    double heading = 0, direction = uniform(rng);
    for (int f = 0; f < frames; ++f) {
      const Eigen::Vector3d forward = std::cos(heading) * mean_forward + std::sin(heading) * side;
      poses.push_back(LookAlong(c, forward, mean_down));
      heading = std::clamp(heading + turn(rng), -0.5, 0.5);
      direction += turn(rng);
      Eigen::Vector3d next =
          c + 0.25 * baseline * (std::cos(direction) * mean_forward + std::sin(direction) * side);
      if ((next.array() < lo.array()).any() || (next.array() > hi.array()).any()) {
        direction += M_PI;  // turn back at the edge
        next = c;
      }
      c = next;
    }
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown walk '", kind, "' (seed, orbit or random)"));
  }
  return poses;
}
}  // namespace ibr
