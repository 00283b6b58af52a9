#include "scene/walk.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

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

// What every kind of path is made from: the references' poses in id order.
struct References {
  std::vector<Eigen::Vector3d> centres;
  std::vector<Eigen::Vector3d> forwards;
  std::vector<Eigen::Quaterniond> rotations;  // cam_from_world
  Eigen::Vector3d mean_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d mean_forward = Eigen::Vector3d::Zero();  // unit
  Eigen::Vector3d mean_down = Eigen::Vector3d::Zero();     // unit
  double nearest = 0;  // the closest any reference's depth range starts
  double farthest = 0;
  double focus = 0;  // the geometric mean of the scene's depth range

  explicit References(const SceneManifest& manifest) {
    nearest = manifest.depth_range.far;
    for (const ReferenceImage& image : manifest.images) {
      const ReferencePose pose = ReferencePoseOf(image.cam_from_world);
      centres.push_back(pose.centre);
      forwards.push_back(pose.forward);
      rotations.push_back(image.cam_from_world.rotation.normalized());
      mean_centre += pose.centre;
      mean_forward += pose.forward;
      mean_down += image.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitY();
      nearest = std::min(nearest, image.depth_range.near);
      farthest = std::max(farthest, image.depth_range.far);
    }
    mean_centre /= static_cast<double>(centres.size());
    if (mean_forward.norm() < 1e-9) mean_forward = forwards.front();
    mean_forward.normalize();
    if (mean_down.norm() < 1e-9) mean_down = mean_forward.unitOrthogonal();
    mean_down.normalize();
    focus = std::sqrt(manifest.depth_range.near * manifest.depth_range.far);
  }
};

// Uniform Catmull-Rom between p1 and p2 at t in [0, 1].
template <typename V>
V CatmullRom(const V& p0, const V& p1, const V& p2, const V& p3, double t) {
  const double t2 = t * t, t3 = t2 * t;
  return 0.5 * (2 * p1 + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                (3 * p1 - p0 - 3 * p2 + p3) * t3);
}

std::vector<Rigid3d> Seed(const References& r, int frames) {
  const int n = static_cast<int>(r.centres.size());
  const int segments = std::max(1, n - 1);
  std::vector<Rigid3d> poses;
  for (int f = 0; f < frames; ++f) {
    const double s = frames == 1 ? 0 : static_cast<double>(f) * segments / (frames - 1);
    const int i = std::min(static_cast<int>(s), segments - 1);
    const int j = std::min(i + 1, n - 1);
    const double t = s - i;
    poses.push_back(
        PoseAt((1 - t) * r.centres[i] + t * r.centres[j], r.rotations[i].slerp(t, r.rotations[j])));
  }
  return poses;
}

std::vector<Rigid3d> Interpolate(const References& r, int frames) {
  const int n = static_cast<int>(r.centres.size());
  // Quaternions on one side of the sphere, so that neighbours blend the short way.
  std::vector<Eigen::Vector4d> q(n);
  for (int i = 0; i < n; ++i) {
    q[i] = r.rotations[i].coeffs();
    if (i > 0 && q[i].dot(q[i - 1]) < 0) q[i] = -q[i];
  }
  // Each segment's length: how far its centre moves plus how far a point at
  // the focus depth swings with its rotation, so that turning in place also
  // takes frames.
  std::vector<double> start(n, 0.0);
  for (int i = 1; i < n; ++i) {
    const double turn = r.rotations[i - 1].angularDistance(r.rotations[i]);
    start[i] = start[i - 1] + (r.centres[i] - r.centres[i - 1]).norm() + r.focus * turn;
  }
  const double total = start.back();
  std::vector<Rigid3d> poses;
  for (int f = 0; f < frames; ++f) {
    const double s = frames == 1 || total <= 0 ? 0 : total * f / (frames - 1);
    int i = 0;
    while (i + 2 < n && start[i + 1] <= s) ++i;
    const int j = std::min(i + 1, n - 1);
    const double length = start[j] - start[i];
    const double t = length > 0 ? std::clamp((s - start[i]) / length, 0.0, 1.0) : 0.0;
    // Past either end, the last step mirrored: evenly spaced references on a
    // line are walked at an even pace to the ends.
    const auto control = [n](const auto& points, int at) {
      using V = std::decay_t<decltype(points[0])>;
      if (at < 0) return V(2 * points[0] - points[std::min(1, n - 1)]);
      if (at >= n) return V(2 * points[n - 1] - points[std::max(n - 2, 0)]);
      return points[at];
    };
    const Eigen::Vector3d c = CatmullRom(control(r.centres, i - 1), r.centres[i], r.centres[j],
                                         control(r.centres, j + 1), t);
    const Eigen::Vector4d coeffs = CatmullRom(control(q, i - 1), q[i], q[j], control(q, j + 1), t);
    poses.push_back(PoseAt(c, Eigen::Quaterniond(coeffs)));
  }
  return poses;
}

std::vector<Rigid3d> Orbit(const References& r, int frames) {
  const double n = static_cast<double>(r.centres.size());
  // The point nearest every optical axis, in least squares: the sum over axes
  // of (I - d d^T)(x - c) = 0. Near-parallel axes leave it undetermined along
  // them; then the point at the focus depth ahead is the target.
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < r.centres.size(); ++i) {
    const Eigen::Matrix3d off_axis =
        Eigen::Matrix3d::Identity() - r.forwards[i] * r.forwards[i].transpose();
    a += off_axis;
    b += off_axis * r.centres[i];
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(a / n);
  // The smallest eigenvalue is the mean squared sine between the axes and
  // its direction: 0.05 is about 13 degrees of spread.
  const Eigen::Vector3d target = eigen.eigenvalues()(0) > 0.05
                                     ? Eigen::Vector3d(a.ldlt().solve(b))
                                     : Eigen::Vector3d(r.mean_centre + r.focus * r.mean_forward);
  const Eigen::Vector3d down = r.mean_down;
  double height = 0, radius = 0;
  for (const Eigen::Vector3d& c : r.centres) {
    const Eigen::Vector3d offset = c - target;
    height += offset.dot(down) / n;
    radius += (offset - offset.dot(down) * down).norm() / n;
  }
  // From the first reference's side, around `down`.
  Eigen::Vector3d u = r.centres.front() - target;
  u -= u.dot(down) * down;
  if (u.norm() < 1e-9) u = down.unitOrthogonal();
  u.normalize();
  if (radius < 1e-9) radius = (r.centres.front() - target).norm();
  const Eigen::Vector3d v = down.cross(u);
  std::vector<Rigid3d> poses;
  for (int f = 0; f < frames; ++f) {
    const double angle = 2 * M_PI * f / frames;
    const Eigen::Vector3d c =
        target + height * down + radius * (std::cos(angle) * u + std::sin(angle) * v);
    poses.push_back(LookAlong(c, target - c, down));
  }
  return poses;
}

// numpy's percentile (linear between order statistics) of `values`.
double Percentile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  const double at = p / 100 * static_cast<double>(values.size() - 1);
  const size_t i = static_cast<size_t>(at);
  const size_t j = std::min(i + 1, values.size() - 1);
  return values[i] + (at - static_cast<double>(i)) * (values[j] - values[i]);
}

// LLFF's render_path_spiral (Mildenhall et al. 2019, load_llff.py): 2 turns,
// the forward radius turning at half the rate, the focus depth
// 1 / (0.25 / close + 0.75 / far) with close 0.9 x the nearest bound and far
// 5 x the farthest.
std::vector<Rigid3d> Spiral(const References& r, int frames) {
  const Rigid3d mean = LookAlong(r.mean_centre, r.mean_forward, r.mean_down);
  const Eigen::Matrix3d world_from_mean = mean.rotation.conjugate().toRotationMatrix();
  std::vector<double> offsets[3];
  for (const Eigen::Vector3d& c : r.centres) {
    const Eigen::Vector3d local = world_from_mean.transpose() * (c - r.mean_centre);
    for (int axis = 0; axis < 3; ++axis) offsets[axis].push_back(std::abs(local(axis)));
  }
  const Eigen::Vector3d radii(Percentile(offsets[0], 90), Percentile(offsets[1], 90),
                              Percentile(offsets[2], 90));
  const double close = 0.9 * r.nearest, far = 5 * r.farthest, dt = 0.75;
  const double focal = 1.0 / ((1 - dt) / close + dt / far);
  const Eigen::Vector3d focus = r.mean_centre + focal * r.mean_forward;
  std::vector<Rigid3d> poses;
  for (int f = 0; f < frames; ++f) {
    const double theta = 2 * 2 * M_PI * f / frames;
    const Eigen::Vector3d local(std::cos(theta), std::sin(theta), std::sin(0.5 * theta));
    const Eigen::Vector3d c = r.mean_centre + world_from_mean * radii.cwiseProduct(local);
    poses.push_back(LookAlong(c, focus - c, r.mean_down));
  }
  return poses;
}

std::vector<Rigid3d> RandomWalk(const References& r, int frames, uint64_t seed) {
  const std::vector<Eigen::Vector3d>& centres = r.centres;
  const double n = static_cast<double>(centres.size());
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
  if (baseline <= 0) baseline = 0.1 * r.focus;
  lo.array() -= baseline;
  hi.array() += baseline;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> turn(0, 0.15);
  std::uniform_real_distribution<double> uniform(0, 2 * M_PI);
  Eigen::Vector3d c = centres[0];
  const Eigen::Vector3d side = r.mean_down.cross(r.mean_forward).normalized();
  double heading = 0, direction = uniform(rng);
  std::vector<Rigid3d> poses;
  for (int f = 0; f < frames; ++f) {
    const Eigen::Vector3d forward = std::cos(heading) * r.mean_forward + std::sin(heading) * side;
    poses.push_back(LookAlong(c, forward, r.mean_down));
    heading = std::clamp(heading + turn(rng), -0.5, 0.5);
    direction += turn(rng);
    Eigen::Vector3d next =
        c + 0.25 * baseline * (std::cos(direction) * r.mean_forward + std::sin(direction) * side);
    if ((next.array() < lo.array()).any() || (next.array() > hi.array()).any()) {
      direction += M_PI;  // turn back at the edge
      next = c;
    }
    c = next;
  }
  return poses;
}

}  // namespace

absl::StatusOr<std::vector<Rigid3d>> MakeWalk(const SceneManifest& manifest,
                                              const std::string& kind, int frames, uint64_t seed) {
  if (manifest.images.empty()) return absl::InvalidArgumentError("the scene has no image");
  if (frames < 1) return absl::InvalidArgumentError("a camera path needs at least one frame");
  const References references(manifest);
  if (kind == "seed") return Seed(references, frames);
  if (kind == "interpolate") return Interpolate(references, frames);
  if (kind == "orbit") return Orbit(references, frames);
  if (kind == "spiral") return Spiral(references, frames);
  if (kind == "walk") return RandomWalk(references, frames, seed);
  return absl::InvalidArgumentError(
      absl::StrCat("unknown camera path '", kind, "' (", kWalkKinds, ")"));
}
}  // namespace ibr
