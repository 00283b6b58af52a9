#include "scene/io/synth.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <glog/logging.h>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/colmap.h"
#include "scene/io/image_io.h"
#include "scene/scene.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------- textures

enum class Pattern { kFlat, kNoise, kBricks, kChecker, kStripes, kMarble, kTiles };

// A surface's albedo as a function of its 2D surface coordinates (scene units).
struct Material {
  Pattern pattern = Pattern::kFlat;
  Vector3d a{0.5, 0.5, 0.5};  // main colour, RGB in [0, 1]
  Vector3d b{0.5, 0.5, 0.5};  // second colour
  double scale = 1.0;         // feature size (period, brick width), scene units
  uint32_t seed = 0;
  double specular = 0.0;      // Blinn-Phong highlight strength (0: Lambertian only)
  double shininess = 30.0;    // Blinn-Phong exponent
};

uint32_t Hash(int32_t x, int32_t y, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B9u ^ static_cast<uint32_t>(x) * 0x85EBCA6Bu ^
               static_cast<uint32_t>(y) * 0xC2B2AE35u;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

double Lattice(int32_t x, int32_t y, uint32_t seed) {
  return static_cast<double>(Hash(x, y, seed)) / 4294967296.0;
}

// Value noise in [0, 1) with a C2 (quintic) interpolant.
double ValueNoise(const Vector2d& p, uint32_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y());
  const auto x = static_cast<int32_t>(fx), y = static_cast<int32_t>(fy);
  auto fade = [](double t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  const double u = fade(p.x() - fx), v = fade(p.y() - fy);
  const double a = Lattice(x, y, seed), b = Lattice(x + 1, y, seed);
  const double c = Lattice(x, y + 1, seed), d = Lattice(x + 1, y + 1, seed);
  return (a + (b - a) * u) * (1 - v) + (c + (d - c) * u) * v;
}

// Fractal sum of `octaves` noise layers, normalized to [0, 1).
double Fbm(const Vector2d& p, uint32_t seed, int octaves) {
  double sum = 0, amplitude = 1, total = 0, frequency = 1;
  for (int i = 0; i < octaves; ++i) {
    sum += amplitude * ValueNoise(p * frequency, seed + static_cast<uint32_t>(i) * 101u);
    total += amplitude;
    amplitude *= 0.55;
    frequency *= 2.03;
  }
  return sum / total;
}

Vector3d Mix(const Vector3d& a, const Vector3d& b, double t) { return a + (b - a) * t; }

Vector3d Albedo(const Material& m, const Vector2d& uv_world) {
  const Vector2d uv = uv_world / m.scale;
  switch (m.pattern) {
    case Pattern::kFlat:
      return m.a;
    case Pattern::kNoise: {
      const double coarse = Fbm(uv, m.seed, 6);
      const double fine = ValueNoise(uv * 9.0, m.seed + 7u) - 0.5;
      return Mix(m.a, m.b, std::clamp(1.6 * coarse - 0.3, 0.0, 1.0)) * (1.0 + 0.25 * fine);
    }
    case Pattern::kBricks: {
      const double row = std::floor(uv.y() * 2.5);
      const double u = uv.x() + (static_cast<int64_t>(row) % 2 ? 0.5 : 0.0);
      const double col = std::floor(u);
      const double du = u - col, dv = uv.y() * 2.5 - row;
      const bool mortar = du < 0.05 || dv < 0.12;
      if (mortar) return Vector3d(0.78, 0.76, 0.72) * (0.9 + 0.2 * ValueNoise(uv * 20, m.seed));
      const double tone = Lattice(static_cast<int32_t>(col), static_cast<int32_t>(row), m.seed);
      return Mix(m.a, m.b, tone) * (0.8 + 0.35 * Fbm(uv * 6.0, m.seed + 3u, 3));
    }
    case Pattern::kChecker: {
      const auto parity = static_cast<int64_t>(std::floor(uv.x()) + std::floor(uv.y()));
      return (parity % 2 == 0) ? m.a : m.b;
    }
    case Pattern::kStripes:
      return std::sin(2 * M_PI * uv.x()) > 0 ? m.a : m.b;
    case Pattern::kMarble: {
      const double t = 0.5 + 0.5 * std::sin(2 * M_PI * (uv.x() + 3.0 * Fbm(uv, m.seed, 5)));
      return Mix(m.b, m.a, std::sqrt(t));
    }
    case Pattern::kTiles: {
      const Vector2d cell(std::floor(uv.x()), std::floor(uv.y()));
      const Vector2d f = uv - cell;
      if (f.x() < 0.04 || f.y() < 0.04) return Vector3d(0.2, 0.2, 0.22);
      const double tone =
          Lattice(static_cast<int32_t>(cell.x()), static_cast<int32_t>(cell.y()), m.seed);
      return Mix(m.a, m.b, tone) * (0.85 + 0.3 * Fbm(uv * 4.0, m.seed + 11u, 4));
    }
  }
  return m.a;
}

// -------------------------------------------------------------- primitives

struct Hit {
  double t = kInf;
  Vector3d normal;  // unit, facing the incoming ray
  Vector2d uv;      // surface coordinates, scene units
  int material = -1;
};

// A plane through `origin` spanned by unit axes u, v; bounded to
// |s| <= half_u, |r| <= half_v in those axes (infinite extents allowed).
struct Plane {
  Vector3d origin, u, v;
  double half_u = kInf, half_v = kInf;
  int material = 0;

  void Intersect(const Ray& ray, Hit& hit) const {
    const Vector3d n = u.cross(v);
    const double denom = n.dot(ray.direction);
    if (std::abs(denom) < 1e-12) return;
    const double t = n.dot(origin - ray.origin) / denom;
    if (!(t > 1e-9) || t >= hit.t) return;
    const Vector3d q = ray.origin + t * ray.direction - origin;
    const double s = q.dot(u), r = q.dot(v);
    if (std::abs(s) > half_u || std::abs(r) > half_v) return;
    hit = {t, denom > 0 ? Vector3d(-n) : n, Vector2d(s, r), material};
  }
};

// An oriented box: centre, world_from_box rotation, half extents. Seen from
// inside (a room) it intersects its far wall.
struct Box {
  Vector3d center;
  Eigen::Matrix3d world_from_box = Eigen::Matrix3d::Identity();
  Vector3d half;
  int material = 0;

  void Intersect(const Ray& ray, Hit& hit) const {
    const Vector3d o = world_from_box.transpose() * (ray.origin - center);
    const Vector3d d = world_from_box.transpose() * ray.direction;
    double t_near = -kInf, t_far = kInf;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(d[i]) < 1e-15) {
        if (std::abs(o[i]) > half[i]) return;
        continue;
      }
      double t0 = (-half[i] - o[i]) / d[i], t1 = (half[i] - o[i]) / d[i];
      if (t0 > t1) std::swap(t0, t1);
      t_near = std::max(t_near, t0);
      t_far = std::min(t_far, t1);
    }
    if (t_near > t_far) return;
    const double t = t_near > 1e-9 ? t_near : t_far;
    if (!(t > 1e-9) || t >= hit.t) return;
    const Vector3d p = o + t * d;
    int axis = 0;
    double best = kInf;
    for (int i = 0; i < 3; ++i) {
      const double gap = std::abs(std::abs(p[i]) - half[i]);
      if (gap < best) best = gap, axis = i;
    }
    Vector3d n_box = Vector3d::Zero();
    n_box[axis] = p[axis] > 0 ? 1 : -1;
    Vector3d n = world_from_box * n_box;
    if (n.dot(ray.direction) > 0) n = -n;
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    // Offset each face's coordinates so that faces do not repeat each other.
    const double offset = 17.0 * axis + (p[axis] > 0 ? 0 : 7.0);
    hit = {t, n, Vector2d(p[a] + offset, p[b]), material};
  }
};

struct Sphere {
  Vector3d center;
  double radius = 1;
  int material = 0;

  void Intersect(const Ray& ray, Hit& hit) const {
    const Vector3d oc = ray.origin - center;
    const double b = oc.dot(ray.direction);
    const double c = oc.squaredNorm() - radius * radius;
    const double disc = b * b - c;
    if (disc < 0) return;
    const double sq = std::sqrt(disc);
    double t = -b - sq;
    if (!(t > 1e-9)) t = -b + sq;
    if (!(t > 1e-9) || t >= hit.t) return;
    const Vector3d n = (oc + t * ray.direction) / radius;
    const double phi = std::atan2(n.z(), n.x());
    const double theta = std::acos(std::clamp(n.y(), -1.0, 1.0));
    hit = {t, n.dot(ray.direction) > 0 ? Vector3d(-n) : n,
           Vector2d(radius * phi, radius * theta), material};
  }
};

Eigen::Matrix3d Yaw(double degrees, const Vector3d& axis) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

// cam_from_world for a camera at `eye` looking at `target`; image y points
// along `down` projected onto the image plane.
Rigid3d LookAt(const Vector3d& eye, const Vector3d& target, const Vector3d& down,
               double roll_degrees = 0) {
  const Vector3d forward = (target - eye).normalized();
  const Vector3d right = down.cross(forward).normalized();
  const Vector3d image_down = forward.cross(right);
  Eigen::Matrix3d r;
  r.row(0) = right;
  r.row(1) = image_down;
  r.row(2) = forward;
  r = Yaw(roll_degrees, Vector3d::UnitZ()) * r;
  Rigid3d cam_from_world;
  cam_from_world.rotation = Eigen::Quaterniond(r).normalized();
  cam_from_world.translation = -(r * eye);
  return cam_from_world;
}

}  // namespace

// ------------------------------------------------------------------- world

class SynthWorld {
 public:
  std::vector<Material> materials;
  std::vector<Plane> planes;
  std::vector<Box> boxes;
  std::vector<Sphere> spheres;
  Vector3d to_light = Vector3d(0, -1, 0);  // unit vector towards the light
  double ambient = 0.35;
  // What a ray that meets no surface sees (the presets without one are closed).
  Vector3d background = Vector3d::Zero();

  int AddMaterial(Pattern pattern, Vector3d a, Vector3d b, double scale, double specular = 0,
                  double shininess = 30) {
    materials.push_back({pattern, a, b, scale,
                         static_cast<uint32_t>(materials.size() * 7919 + 13), specular,
                         shininess});
    return static_cast<int>(materials.size()) - 1;
  }

  Hit Trace(const Ray& ray) const {
    Hit hit;
    for (const Plane& p : planes) p.Intersect(ray, hit);
    for (const Box& b : boxes) b.Intersect(ray, hit);
    for (const Sphere& s : spheres) s.Intersect(ray, hit);
    return hit;
  }

  // The light leaving the hit point towards the ray's origin.
  Vector3d Radiance(const Hit& hit, const Vector3d& ray_direction) const {
    if (hit.material < 0) return background;
    const Material& m = materials[hit.material];
    const double lambert = std::max(0.0, hit.normal.dot(to_light));
    Vector3d radiance = Albedo(m, hit.uv) * (ambient + (1 - ambient) * lambert);
    if (m.specular > 0 && lambert > 0) {
      const Vector3d half = (to_light - ray_direction).normalized();
      radiance += Vector3d::Constant(
          m.specular * std::pow(std::max(0.0, hit.normal.dot(half)), m.shininess));
    }
    return radiance;
  }
};

namespace {

Intrinsics MakeIntrinsics(int width, int height) {
  // About 58 degrees of horizontal field of view whatever the size.
  const double f = 0.9 * width;
  return Intrinsics{f, f, width / 2.0, height / 2.0, width, height};
}

std::string ViewName(const char* prefix, size_t index) {
  return absl::StrFormat("%s_%03d.png", prefix, index);
}

// The thesis's Fig. 4.3: cameras on a line (x axis), all looking along +z,
// perpendicular to it; world y points down. Targets stand behind the line.
SynthPreset MakeCorridor(const Intrinsics& k) {
  auto world = std::make_shared<SynthWorld>();
  SynthWorld& w = *world;
  w.to_light = Vector3d(-0.35, -1.0, -0.6).normalized();
  const int bricks = w.AddMaterial(Pattern::kBricks, {0.62, 0.28, 0.2}, {0.8, 0.5, 0.35}, 0.8);
  const int floor = w.AddMaterial(Pattern::kTiles, {0.55, 0.55, 0.5}, {0.3, 0.35, 0.4}, 1.0);
  const int walls = w.AddMaterial(Pattern::kNoise, {0.2, 0.45, 0.3}, {0.85, 0.8, 0.6}, 1.5);
  const int marble = w.AddMaterial(Pattern::kMarble, {0.92, 0.9, 0.86}, {0.35, 0.3, 0.4}, 0.9);
  const int colourful = w.AddMaterial(Pattern::kNoise, {0.9, 0.6, 0.1}, {0.1, 0.3, 0.8}, 0.35);
  const int flat = w.AddMaterial(Pattern::kFlat, {0.7, 0.7, 0.72}, {}, 1.0);
  const int checker = w.AddMaterial(Pattern::kChecker, {0.1, 0.1, 0.1}, {0.95, 0.95, 0.9}, 0.25);
  const int stripes = w.AddMaterial(Pattern::kStripes, {0.85, 0.15, 0.15}, {0.95, 0.9, 0.8}, 0.2);
  const int flat_panel = w.AddMaterial(Pattern::kFlat, {0.35, 0.55, 0.75}, {}, 1.0);
  const int moss = w.AddMaterial(Pattern::kNoise, {0.3, 0.5, 0.1}, {0.7, 0.8, 0.3}, 0.2);

  const Vector3d x = Vector3d::UnitX(), y = Vector3d::UnitY(), z = Vector3d::UnitZ();
  w.planes.push_back({Vector3d(0, 0, 14), x, y, kInf, kInf, bricks});         // back wall
  w.planes.push_back({Vector3d(0, 1.5, 0), x, z, kInf, kInf, floor});         // floor
  w.planes.push_back({Vector3d(-9, 0, 0), z, y, kInf, kInf, walls});          // left wall
  w.planes.push_back({Vector3d(9, 0, 0), z, y, kInf, kInf, walls});           // right wall
  w.planes.push_back({Vector3d(-3.5, -0.8, 8), x, y, 1.5, 1.3, checker});     // repetitive
  w.planes.push_back({Vector3d(4, -1.5, 13.9), x, y, 2.0, 1.5, flat_panel});  // textureless
  w.spheres.push_back({Vector3d(-2.2, 0.5, 5), 1.0, marble});
  w.spheres.push_back({Vector3d(0.3, 1.1, 3.2), 0.4, moss});
  w.boxes.push_back({Vector3d(1.5, 0.8, 6), Yaw(25, y), Vector3d(0.7, 0.7, 0.7), colourful});
  w.boxes.push_back({Vector3d(4.0, 0.6, 4.5), Yaw(-10, y), Vector3d(0.6, 0.9, 0.6), flat});
  w.boxes.push_back({Vector3d(-0.5, 1.0, 9), Yaw(5, y), Vector3d(1.2, 0.5, 0.4), stripes});

  SynthPreset preset{"corridor", world, {}, {}};
  constexpr int kCameras = 16;
  constexpr double kSpacing = 0.5;
  const Vector3d down = Vector3d::UnitY();
  for (int i = 0; i < kCameras; ++i) {
    const Vector3d eye(-3.75 + kSpacing * i, 0, 0);
    preset.references.push_back({ViewName("ref", i), Camera(k, LookAt(eye, eye + z, down)), {}});
  }
  // Behind the line, between cameras, some turned a little; the last one
  // coincides with reference 8.
  struct Target { double x, y, z, yaw; };
  constexpr Target kTargets[] = {{-3.2, 0, -0.8, 0},  {-2.05, 0, -0.5, 4}, {-1.1, -0.2, -1.2, -3},
                                 {-0.25, 0, -0.4, 0}, {0.6, 0, -1.0, 6},   {1.45, 0.1, -0.6, -5},
                                 {2.7, 0, -1.5, 0},   {0.25, 0, 0, 0}};
  for (size_t i = 0; i < std::size(kTargets); ++i) {
    const Target& t = kTargets[i];
    const Vector3d eye(t.x, t.y, t.z);
    const Vector3d forward = Yaw(t.yaw, down) * z;
    preset.targets.push_back({ViewName("tgt", i), Camera(k, LookAt(eye, eye + forward, down)), {}});
  }
  return preset;
}

// Objects on a floor inside a room, world y up; used by orbit and rotation.
void AddRoomWithObjects(SynthWorld& w, double room_half) {
  w.to_light = Vector3d(0.35, 1.0, 0.5).normalized();
  const Vector3d up = Vector3d::UnitY();
  w.ambient = 0.5;
  const int room = w.AddMaterial(Pattern::kNoise, {0.85, 0.75, 0.55}, {0.2, 0.3, 0.55}, 0.8);
  const int floor = w.AddMaterial(Pattern::kTiles, {0.6, 0.55, 0.5}, {0.35, 0.3, 0.3}, 0.7);
  const int marble = w.AddMaterial(Pattern::kMarble, {0.95, 0.92, 0.88}, {0.3, 0.35, 0.3}, 0.7);
  const int bricks = w.AddMaterial(Pattern::kBricks, {0.6, 0.25, 0.2}, {0.75, 0.45, 0.3}, 0.4);
  const int flat = w.AddMaterial(Pattern::kFlat, {0.8, 0.78, 0.7}, {}, 1.0);
  const int checker = w.AddMaterial(Pattern::kChecker, {0.1, 0.1, 0.12}, {0.9, 0.9, 0.85}, 0.15);
  const int stripes = w.AddMaterial(Pattern::kStripes, {0.1, 0.3, 0.7}, {0.9, 0.85, 0.7}, 0.12);
  const int colourful = w.AddMaterial(Pattern::kNoise, {0.95, 0.55, 0.1}, {0.15, 0.5, 0.25}, 0.3);

  w.boxes.push_back({Vector3d(0, room_half / 2 - 0.05, 0), Eigen::Matrix3d::Identity(),
                     Vector3d(room_half, room_half / 2, room_half), room});
  w.planes.push_back({Vector3d(0, 0, 0), Vector3d::UnitZ(), Vector3d::UnitX(), room_half,
                      room_half, floor});
  w.spheres.push_back({Vector3d(0, 0.9, 0), 0.9, marble});
  w.spheres.push_back({Vector3d(-1.8, 0.4, 0.9), 0.4, colourful});
  w.boxes.push_back({Vector3d(1.6, 0.45, 0.6), Yaw(30, up), Vector3d(0.45, 0.45, 0.45), bricks});
  w.boxes.push_back({Vector3d(-1.3, 0.6, -1.0), Yaw(-15, up), Vector3d(0.5, 0.6, 0.5), flat});
  w.boxes.push_back({Vector3d(-0.6, 0.35, 1.5), Yaw(10, up), Vector3d(0.35, 0.35, 0.35), checker});
  w.boxes.push_back({Vector3d(0.9, 0.9, -1.6), Yaw(45, up), Vector3d(0.3, 0.9, 0.3), stripes});
}

Vector3d OnRing(double degrees, double radius, double height) {
  const double a = degrees * M_PI / 180.0;
  return Vector3d(radius * std::sin(a), height, radius * std::cos(a));
}

SynthPreset MakeOrbit(const Intrinsics& k) {
  auto world = std::make_shared<SynthWorld>();
  AddRoomWithObjects(*world, 14.0);
  SynthPreset preset{"orbit", world, {}, {}};
  const Vector3d look(0, 0.7, 0), down = -Vector3d::UnitY();
  constexpr int kCameras = 24;
  for (int i = 0; i < kCameras; ++i) {
    const Vector3d eye = OnRing(360.0 * i / kCameras, 5.5, 2.0);
    preset.references.push_back({ViewName("ref", i), Camera(k, LookAt(eye, look, down)), {}});
  }
  for (int i = 0; i < 8; ++i) {
    const Vector3d eye = OnRing(7.5 + 45.0 * i, i % 2 ? 6.2 : 4.8, i % 3 ? 1.6 : 2.5);
    preset.targets.push_back({ViewName("tgt", i), Camera(k, LookAt(eye, look, down)), {}});
  }
  return preset;
}

// One centre of projection, many orientations: a pure-rotation set.
SynthPreset MakeRotation(const Intrinsics& k) {
  auto world = std::make_shared<SynthWorld>();
  AddRoomWithObjects(*world, 7.0);
  SynthWorld& w = *world;
  const Vector3d eye(0.2, 1.6, 3.2), down = -Vector3d::UnitY();
  // Something to look at in every direction: a ring of objects around the eye.
  const int bricks = w.AddMaterial(Pattern::kBricks, {0.55, 0.3, 0.25}, {0.8, 0.6, 0.4}, 0.5);
  const int marble = w.AddMaterial(Pattern::kMarble, {0.9, 0.88, 0.8}, {0.2, 0.3, 0.45}, 0.6);
  const int colourful = w.AddMaterial(Pattern::kNoise, {0.2, 0.7, 0.9}, {0.9, 0.2, 0.5}, 0.4);
  for (int i = 0; i < 8; ++i) {
    const Vector3d at = eye + OnRing(22.5 + 45.0 * i, 3.0 + 0.4 * (i % 3), 0) -
                        Vector3d(0, eye.y(), 0);
    if (i % 2 == 0) {
      w.boxes.push_back({at + Vector3d(0, 0.5 + 0.2 * i, 0), Yaw(17.0 * i, Vector3d::UnitY()),
                         Vector3d(0.4, 0.5 + 0.2 * i, 0.4), i % 4 ? bricks : colourful});
    } else {
      w.spheres.push_back({at + Vector3d(0, 0.5 + 0.15 * i, 0), 0.5, marble});
    }
  }
  SynthPreset preset{"rotation", world, {}, {}};
  auto view = [&](double yaw, double pitch, double roll) {
    const double a = yaw * M_PI / 180.0, e = pitch * M_PI / 180.0;
    const Vector3d forward(std::sin(a) * std::cos(e), std::sin(e), -std::cos(a) * std::cos(e));
    return Camera(k, LookAt(eye, eye + forward, down, roll));
  };
  int index = 0;
  for (int i = 0; i < 12; ++i) {
    preset.references.push_back({ViewName("ref", index++), view(30.0 * i, -12, 0), {}});
  }
  for (int i = 0; i < 6; ++i) {
    preset.references.push_back({ViewName("ref", index++), view(15.0 + 60.0 * i, 15, 0), {}});
  }
  for (int i = 0; i < 8; ++i) {
    preset.targets.push_back(
        {ViewName("tgt", i), view(12.0 + 45.0 * i, -4 + 2 * (i % 3), i % 2 ? 5 : -3), {}});
  }
  return preset;
}

// A standard normal deviate as a function of (seed, pixel, channel): two
// hashed uniforms through Box-Muller, so that noise does not depend on the
// order threads render pixels in.
double PixelNoise(uint32_t seed, int col, int row, int channel) {
  const uint32_t s = seed * 3u + static_cast<uint32_t>(channel);
  const double u1 = (Lattice(col, row, s) * 4294967295.0 + 1.0) / 4294967297.0;
  const double u2 = Lattice(col, row, s + 0x5bd1e995u);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

// The sensor's response to a pixel's radiance: exposure gain, vignetting by
// the off-axis angle, additive noise.
Vector3d Expose(const Vector3d& radiance, const Camera& camera, int col, int row,
                const SynthPhotometry& p) {
  if (p.exposure == 1.0 && p.vignetting == 0.0 && p.noise_sigma == 0.0) return radiance;
  double gain = p.exposure;
  if (p.vignetting > 0) {
    const Intrinsics& k = camera.intrinsics();
    const double x = (col + 0.5 - k.cx) / k.fx, y = (row + 0.5 - k.cy) / k.fy;
    const double cos2 = 1.0 / (1.0 + x * x + y * y);  // cos^2 of the off-axis angle
    gain *= 1.0 - p.vignetting * (1.0 - cos2 * cos2);
  }
  Vector3d out = radiance * gain;
  if (p.noise_sigma > 0) {
    for (int ch = 0; ch < 3; ++ch)
      out[ch] += p.noise_sigma * PixelNoise(p.noise_seed, col, row, ch);
  }
  return out;
}

// A uniform deviate in [lo, hi) for (index, slot) of a preset: jitter that is
// the same on every platform (no std:: distribution).
double Jitter(int index, int slot, double lo, double hi) {
  return lo + (hi - lo) * Lattice(index, slot, 0xA5A5u);
}

// The standard 360-degree object benchmark, made: an object of textured,
// specular, textureless and repetitive parts floating over nothing, seen
// against a uniform white background from about 100 cameras on a hemisphere,
// with held-out targets on the same hemisphere between them. World y up.
SynthPreset MakeObject(const Intrinsics& k) {
  auto world = std::make_shared<SynthWorld>();
  SynthWorld& w = *world;
  w.to_light = Vector3d(0.4, 1.0, 0.3).normalized();
  w.ambient = 0.45;
  w.background = Vector3d::Constant(1.0);
  const Vector3d up = Vector3d::UnitY();
  const int marble =
      w.AddMaterial(Pattern::kMarble, {0.92, 0.88, 0.8}, {0.35, 0.25, 0.3}, 0.35, 0.35, 40);
  const int bricks = w.AddMaterial(Pattern::kBricks, {0.6, 0.3, 0.2}, {0.8, 0.55, 0.35}, 0.25);
  const int colourful =
      w.AddMaterial(Pattern::kNoise, {0.9, 0.5, 0.1}, {0.1, 0.35, 0.8}, 0.12, 0.2, 25);
  const int stripes = w.AddMaterial(Pattern::kStripes, {0.15, 0.3, 0.7}, {0.9, 0.88, 0.8}, 0.06);
  const int flat = w.AddMaterial(Pattern::kFlat, {0.85, 0.45, 0.15}, {}, 1.0, 0.25, 60);
  const int checker = w.AddMaterial(Pattern::kChecker, {0.1, 0.1, 0.1}, {0.92, 0.92, 0.9}, 0.08);
  const int moss = w.AddMaterial(Pattern::kNoise, {0.25, 0.45, 0.1}, {0.7, 0.75, 0.3}, 0.1);
  w.boxes.push_back({Vector3d(0, -0.45, 0), Yaw(20, up), Vector3d(0.75, 0.14, 0.6), bricks});
  w.spheres.push_back({Vector3d(0.05, 0.12, 0.05), 0.45, marble});
  w.spheres.push_back({Vector3d(0.55, -0.12, 0.35), 0.18, colourful});
  w.boxes.push_back(
      {Vector3d(-0.5, -0.05, -0.3), Yaw(-25, up), Vector3d(0.08, 0.3, 0.08), stripes});
  w.boxes.push_back({Vector3d(0.45, -0.17, -0.35), Yaw(35, up), Vector3d(0.14, 0.14, 0.14), flat});
  w.boxes.push_back(
      {Vector3d(-0.45, -0.22, 0.35), Yaw(10, up), Vector3d(0.09, 0.09, 0.09), checker});
  w.spheres.push_back({Vector3d(-0.1, 0.62, -0.05), 0.12, moss});

  SynthPreset preset{"object", world, {}, {}};
  const Vector3d look(0, -0.05, 0), down = -up;
  constexpr double kRadius = 3.0;
  // Points of a Fibonacci spiral over the upper hemisphere, elevations 8 to 80
  // degrees; `offset` in [0, 1) shifts the spiral (the targets sit between).
  auto on_hemisphere = [&](int i, int n, double offset) {
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    const double s = (i + offset) / n;
    const double elevation = (8.0 + 72.0 * s) * M_PI / 180.0;
    const double azimuth = golden * (i + offset) * n / 7.0;
    Vector3d eye = look;
    eye.x() += kRadius * std::cos(elevation) * std::cos(azimuth);
    eye.y() += kRadius * std::sin(elevation);
    eye.z() += kRadius * std::cos(elevation) * std::sin(azimuth);
    return eye;
  };
  const SynthPhotometry sensor{1.0, 0.3, 1.0 / 255.0, 0};
  constexpr int kCameras = 100;
  for (int i = 0; i < kCameras; ++i) {
    SynthPhotometry p = sensor;
    p.exposure = Jitter(i, 0, 0.9, 1.1);
    p.noise_seed = 1000u + static_cast<uint32_t>(i);
    preset.references.push_back(
        {ViewName("ref", i), Camera(k, LookAt(on_hemisphere(i, kCameras, 0), look, down)), p});
  }
  constexpr int kTargets = 8;
  for (int i = 0; i < kTargets; ++i) {
    SynthPhotometry p = sensor;
    p.noise_seed = 2000u + static_cast<uint32_t>(i);
    const int slot = (i * kCameras) / kTargets + 3;
    preset.targets.push_back(
        {ViewName("tgt", i), Camera(k, LookAt(on_hemisphere(slot, kCameras, 0.5), look, down)),
         p});
  }
  return preset;
}

// The standard forward-facing capture, made: 20 hand-held photos in a rough
// 5x4 grid facing a cluttered scene 1.5 to 9 units deep, each with its own
// small pose error and exposure, all with vignetting, noise and highlights;
// targets at cells of the grid between them. World y down.
SynthPreset MakeForward(const Intrinsics& k) {
  auto world = std::make_shared<SynthWorld>();
  SynthWorld& w = *world;
  w.to_light = Vector3d(-0.3, -1.0, -0.5).normalized();
  w.ambient = 0.4;
  const Vector3d x = Vector3d::UnitX(), y = Vector3d::UnitY(), z = Vector3d::UnitZ();
  const int wall = w.AddMaterial(Pattern::kNoise, {0.75, 0.7, 0.55}, {0.3, 0.35, 0.5}, 0.9);
  const int bricks = w.AddMaterial(Pattern::kBricks, {0.6, 0.28, 0.2}, {0.8, 0.5, 0.35}, 0.5);
  const int table =
      w.AddMaterial(Pattern::kMarble, {0.9, 0.88, 0.82}, {0.4, 0.3, 0.3}, 0.6, 0.3, 50);
  const int leaves = w.AddMaterial(Pattern::kNoise, {0.15, 0.45, 0.1}, {0.55, 0.75, 0.25}, 0.05);
  const int glossy =
      w.AddMaterial(Pattern::kNoise, {0.8, 0.2, 0.15}, {0.95, 0.6, 0.2}, 0.15, 0.6, 80);
  const int poster = w.AddMaterial(Pattern::kFlat, {0.3, 0.5, 0.7}, {}, 1.0);
  const int checker = w.AddMaterial(Pattern::kChecker, {0.12, 0.12, 0.12}, {0.9, 0.9, 0.85}, 0.12);
  w.planes.push_back({Vector3d(0, 0, 9), x, y, kInf, kInf, wall});                   // back wall
  w.planes.push_back({Vector3d(-1.6, 0, 8.95), x, y, 1.2, 0.9, bricks});             // brick panel
  w.planes.push_back({Vector3d(1.9, -0.9, 8.9), x, y, 0.9, 0.6, poster});            // textureless
  w.planes.push_back({Vector3d(0, 1.6, 0), x, z, kInf, kInf, wall});                 // floor
  w.boxes.push_back({Vector3d(0.3, 1.1, 5.0), Yaw(12, y), Vector3d(1.6, 0.5, 0.9), table});
  w.spheres.push_back({Vector3d(0.9, 0.25, 4.6), 0.35, glossy});
  w.boxes.push_back({Vector3d(-1.1, 0.2, 6.2), Yaw(-20, y), Vector3d(0.35, 0.4, 0.35), checker});
  // A plant: a cluster of small leaves in front, the fine, layered detail
  // forward-facing captures are known for.
  for (int i = 0; i < 24; ++i) {
    const Vector3d at(-0.6 + Jitter(i, 1, -0.45, 0.45), -0.1 + Jitter(i, 2, -0.5, 0.4),
                      2.4 + Jitter(i, 3, -0.3, 0.3));
    w.spheres.push_back({at, Jitter(i, 4, 0.06, 0.14), leaves});
  }
  w.boxes.push_back({Vector3d(-0.6, 0.75, 2.5), Eigen::Matrix3d::Identity(),
                     Vector3d(0.04, 0.45, 0.04), leaves});  // the stem

  SynthPreset preset{"forward", world, {}, {}};
  const Vector3d down = y;
  constexpr int kColumns = 5, kRows = 4;
  constexpr double kDx = 0.16, kDy = 0.12;
  // A hand-held shot at grid position (gx, gy): the centre and the aim jitter.
  auto shot = [&](double gx, double gy, int index) {
    const Vector3d eye((gx - (kColumns - 1) / 2.0) * kDx + Jitter(index, 5, -0.03, 0.03),
                       (gy - (kRows - 1) / 2.0) * kDy + Jitter(index, 6, -0.03, 0.03),
                       Jitter(index, 7, -0.04, 0.04));
    const Vector3d aim(Jitter(index, 8, -0.03, 0.03), Jitter(index, 9, -0.025, 0.025), 1.0);
    return Camera(k, LookAt(eye, eye + aim, down, Jitter(index, 10, -1.0, 1.0)));
  };
  const SynthPhotometry sensor{1.0, 0.5, 2.0 / 255.0, 0};
  int index = 0;
  for (int gy = 0; gy < kRows; ++gy) {
    for (int gx = 0; gx < kColumns; ++gx, ++index) {
      SynthPhotometry p = sensor;
      p.exposure = Jitter(index, 11, 0.8, 1.2);
      p.noise_seed = 3000u + static_cast<uint32_t>(index);
      preset.references.push_back({ViewName("ref", index), shot(gx, gy, index), p});
    }
  }
  const double kTargetCells[][2] = {{0.5, 0.5}, {2.5, 0.5}, {1.5, 1.5}, {3.5, 1.5},
                                    {0.5, 2.5}, {2.5, 2.5}};
  for (size_t i = 0; i < std::size(kTargetCells); ++i) {
    SynthPhotometry p = sensor;
    p.noise_seed = 4000u + static_cast<uint32_t>(i);
    preset.targets.push_back(
        {ViewName("tgt", i),
         shot(kTargetCells[i][0], kTargetCells[i][1], 100 + static_cast<int>(i)), p});
  }
  return preset;
}

cv::Mat ToBgr8(const std::vector<Vector3d>& rgb, int width, int height) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    auto* row = bgr.ptr<cv::Vec3b>(r);
    for (int c = 0; c < width; ++c) {
      const Vector3d& v = rgb[static_cast<size_t>(r) * width + c];
      for (int ch = 0; ch < 3; ++ch) {
        row[c][2 - ch] = static_cast<uint8_t>(std::lround(std::clamp(v[ch], 0.0, 1.0) * 255.0));
      }
    }
  }
  return bgr;
}

}  // namespace

const std::vector<std::string>& SynthPresetNames() {
  static const std::vector<std::string> kNames = {"corridor", "orbit", "rotation", "object",
                                                   "forward"};
  return kNames;
}

absl::StatusOr<SynthPreset> MakeSynthPreset(const std::string& name, int width, int height) {
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "image size %dx%d: width and height must be in [16, 8192]", width, height));
  }
  const Intrinsics k = MakeIntrinsics(width, height);
  if (name == "corridor") return MakeCorridor(k);
  if (name == "orbit") return MakeOrbit(k);
  if (name == "rotation") return MakeRotation(k);
  if (name == "object") return MakeObject(k);
  if (name == "forward") return MakeForward(k);
  return absl::InvalidArgumentError(absl::StrFormat(
      "unknown preset '%s' (known: %s)", name, absl::StrJoin(SynthPresetNames(), ", ")));
}

void RenderSynthView(const SynthWorld& world, const Camera& camera, int supersample,
                     cv::Mat* bgr, cv::Mat* depth, const SynthPhotometry& photometry) {
  CHECK_GE(supersample, 1);
  const int width = camera.width(), height = camera.height();
  std::vector<Vector3d> rgb(static_cast<size_t>(width) * height);
  if (depth != nullptr) depth->create(height, width, CV_32FC1);
  const double inv = 1.0 / supersample;
#pragma omp parallel for schedule(dynamic, 4)
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      Vector3d sum = Vector3d::Zero();
      for (int sy = 0; sy < supersample; ++sy) {
        for (int sx = 0; sx < supersample; ++sx) {
          const Vector2d img(c + (sx + 0.5) * inv, r + (sy + 0.5) * inv);
          const Ray ray = camera.RayThrough(img);
          sum += world.Radiance(world.Trace(ray), ray.direction);
        }
      }
      rgb[static_cast<size_t>(r) * width + c] =
          Expose(sum * (inv * inv), camera, c, r, photometry);
      if (depth != nullptr) {
        const Ray ray = camera.RayThrough(Vector2d(c + 0.5, r + 0.5));
        const Hit hit = world.Trace(ray);
        const double z =
            hit.material < 0
                ? 0.0
                : (camera.cam_from_world() * (ray.origin + hit.t * ray.direction)).z();
        depth->at<float>(r, c) = static_cast<float>(z);
      }
    }
  }
  *bgr = ToBgr8(rgb, width, height);
}

absl::StatusOr<cv::Mat> ReadDepthMap(const fs::path& path) {
  cv::Mat depth = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (depth.empty() || depth.type() != CV_32FC1) {
    return absl::DataLossError(path.string() + ": not a single-channel float PFM depth map");
  }
  return depth;
}

namespace {

// "ref_003.png" -> "ref_003.pfm".
std::string DepthFileName(const std::string& view_name) {
  return fs::path(view_name).replace_extension(".pfm").string();
}

absl::Status WriteDepthMap(const fs::path& path, const cv::Mat& depth) {
  if (!cv::imwrite(path.string(), depth)) {
    return absl::InternalError(path.string() + ": cannot write depth map");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<SynthSummary> WriteSynthScene(const SynthOptions& options,
                                             const std::function<void(int, int)>& progress) {
  if (options.supersample < 1 || options.supersample > 8) {
    return absl::InvalidArgumentError("supersample must be in [1, 8]");
  }
  IBR_ASSIGN_OR_RETURN(SynthPreset preset,
                       MakeSynthPreset(options.preset, options.width, options.height));
  IBR_ASSIGN_OR_RETURN(StagingDir staging, StagingDir::Create(options.out));
  const fs::path root = staging.path();
  const int total = static_cast<int>(preset.references.size() + preset.targets.size());
  int done = 0;

  SceneManifest manifest;
  manifest.name = preset.name;
  const CameraId camera_id(1);
  manifest.cameras.push_back({camera_id, MakeIntrinsics(options.width, options.height)});
  // Ray-casts one view and writes its image into `images_dir`; its depth goes to `depth`.
  auto write_view = [&](const NamedCamera& view, size_t index, const fs::path& images_dir,
                        cv::Mat* depth) -> absl::StatusOr<ReferenceImage> {
    cv::Mat bgr;
    RenderSynthView(*preset.world, view.camera, options.supersample, &bgr, depth, view.photometry);
    ReferenceImage image;
    image.id = ImageId(static_cast<uint32_t>(index + 1));
    image.name = view.name;
    image.camera_id = camera_id;
    image.cam_from_world = view.camera.cam_from_world();
    IBR_RETURN_IF_ERROR(WriteReferenceImage(images_dir, bgr, image));
    if (progress) progress(++done, total);
    return image;
  };
  const fs::path truth_dir = root / "truth" / "depth";
  IBR_RETURN_IF_ERROR(CreateDirectories(truth_dir));
  for (size_t i = 0; i < preset.references.size(); ++i) {
    const NamedCamera& view = preset.references[i];
    cv::Mat depth;
    IBR_ASSIGN_OR_RETURN(ReferenceImage image,
                         write_view(view, i, root / kImagesDirName, &depth));
    double min_depth, max_depth;
    cv::minMaxLoc(depth, &min_depth, &max_depth, nullptr, nullptr, depth > 0);
    if (!(max_depth > 0)) {
      return absl::InternalError(view.name + ": the preset's reference sees no surface");
    }
    image.depth_range = {min_depth / 1.05, max_depth * 1.05};
    IBR_RETURN_IF_ERROR(WriteDepthMap(truth_dir / DepthFileName(view.name), depth));
    manifest.images.push_back(std::move(image));
  }
  UpdateSceneDepthRange(manifest);
  IBR_RETURN_IF_ERROR(WriteManifest(root, manifest));

  SceneManifest targets = manifest;  // same camera; the targets' poses
  targets.images.clear();
  const fs::path target_dir = root / "targets";
  for (const char* sub : {"images", "depth"})
    IBR_RETURN_IF_ERROR(CreateDirectories(target_dir / sub));
  for (size_t i = 0; i < preset.targets.size(); ++i) {
    const NamedCamera& view = preset.targets[i];
    cv::Mat depth;
    IBR_ASSIGN_OR_RETURN(ReferenceImage image, write_view(view, i, target_dir / "images", &depth));
    IBR_RETURN_IF_ERROR(WriteDepthMap(target_dir / "depth" / DepthFileName(view.name), depth));
    targets.images.push_back(std::move(image));
  }
  IBR_RETURN_IF_ERROR(WriteColmapModel(target_dir / "sparse", ColmapModelFromManifest(targets)));
  IBR_RETURN_IF_ERROR(staging.Commit(options.force));
  return SynthSummary{static_cast<int>(preset.references.size()),
                      static_cast<int>(preset.targets.size())};
}

}  // namespace ibr
