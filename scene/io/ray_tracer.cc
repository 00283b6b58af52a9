#include "scene/io/ray_tracer.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace ibr {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------- textures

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

}  // namespace

double LatticeUniform(int32_t x, int32_t y, uint32_t seed) {
  return static_cast<double>(Hash(x, y, seed)) / 4294967296.0;
}

namespace {

// Value noise in [0, 1) with a C2 (quintic) interpolant.
double ValueNoise(const Vector2d& p, uint32_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y());
  const auto x = static_cast<int32_t>(fx), y = static_cast<int32_t>(fy);
  auto fade = [](double t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  const double u = fade(p.x() - fx), v = fade(p.y() - fy);
  const double a = LatticeUniform(x, y, seed), b = LatticeUniform(x + 1, y, seed);
  const double c = LatticeUniform(x, y + 1, seed), d = LatticeUniform(x + 1, y + 1, seed);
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

Vector3d Albedo(const SynthMaterial& m, const Vector2d& uv_world) {
  const Vector2d uv = uv_world / m.scale;
  switch (m.pattern) {
    case SynthPattern::kFlat:
      return m.a;
    case SynthPattern::kNoise: {
      const double coarse = Fbm(uv, m.seed, 6);
      const double fine = ValueNoise(uv * 9.0, m.seed + 7u) - 0.5;
      return Mix(m.a, m.b, std::clamp(1.6 * coarse - 0.3, 0.0, 1.0)) * (1.0 + 0.25 * fine);
    }
    case SynthPattern::kBricks: {
      const double row = std::floor(uv.y() * 2.5);
      const double u = uv.x() + (static_cast<int64_t>(row) % 2 ? 0.5 : 0.0);
      const double col = std::floor(u);
      const double du = u - col, dv = uv.y() * 2.5 - row;
      const bool mortar = du < 0.05 || dv < 0.12;
      if (mortar) return Vector3d(0.78, 0.76, 0.72) * (0.9 + 0.2 * ValueNoise(uv * 20, m.seed));
      const double tone =
          LatticeUniform(static_cast<int32_t>(col), static_cast<int32_t>(row), m.seed);
      return Mix(m.a, m.b, tone) * (0.8 + 0.35 * Fbm(uv * 6.0, m.seed + 3u, 3));
    }
    case SynthPattern::kChecker: {
      const auto parity = static_cast<int64_t>(std::floor(uv.x()) + std::floor(uv.y()));
      return (parity % 2 == 0) ? m.a : m.b;
    }
    case SynthPattern::kStripes:
      return std::sin(2 * M_PI * uv.x()) > 0 ? m.a : m.b;
    case SynthPattern::kMarble: {
      const double t = 0.5 + 0.5 * std::sin(2 * M_PI * (uv.x() + 3.0 * Fbm(uv, m.seed, 5)));
      return Mix(m.b, m.a, std::sqrt(t));
    }
    case SynthPattern::kTiles: {
      const Vector2d cell(std::floor(uv.x()), std::floor(uv.y()));
      const Vector2d f = uv - cell;
      if (f.x() < 0.04 || f.y() < 0.04) return Vector3d(0.2, 0.2, 0.22);
      const double tone =
          LatticeUniform(static_cast<int32_t>(cell.x()), static_cast<int32_t>(cell.y()), m.seed);
      return Mix(m.a, m.b, tone) * (0.85 + 0.3 * Fbm(uv * 4.0, m.seed + 11u, 4));
    }
  }
  return m.a;
}

// ------------------------------------------------------------------ sensor

// A standard normal deviate as a function of (seed, pixel, channel): two
// hashed uniforms through Box-Muller, so that noise does not depend on the
// order threads render pixels in.
double PixelNoise(uint32_t seed, int col, int row, int channel) {
  const uint32_t s = seed * 3u + static_cast<uint32_t>(channel);
  const double u1 = (LatticeUniform(col, row, s) * 4294967295.0 + 1.0) / 4294967297.0;
  const double u2 = LatticeUniform(col, row, s + 0x5bd1e995u);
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

// -------------------------------------------------------------- primitives

void SynthPlane::Intersect(const Ray& ray, SynthHit& hit) const {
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

void SynthBox::Intersect(const Ray& ray, SynthHit& hit) const {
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

void SynthSphere::Intersect(const Ray& ray, SynthHit& hit) const {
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
  hit = {t, n.dot(ray.direction) > 0 ? Vector3d(-n) : n, Vector2d(radius * phi, radius * theta),
         material};
}

// ------------------------------------------------------------------- world

int SynthWorld::AddMaterial(SynthPattern pattern, Vector3d a, Vector3d b, double scale,
                            double specular, double shininess) {
  materials.push_back({pattern, std::move(a), std::move(b), scale,
                       static_cast<uint32_t>(materials.size() * 7919 + 13), specular, shininess});
  return static_cast<int>(materials.size()) - 1;
}

SynthHit SynthWorld::Trace(const Ray& ray) const {
  SynthHit hit;
  for (const SynthPlane& p : planes) p.Intersect(ray, hit);
  for (const SynthBox& b : boxes) b.Intersect(ray, hit);
  for (const SynthSphere& s : spheres) s.Intersect(ray, hit);
  return hit;
}

Vector3d SynthWorld::Radiance(const SynthHit& hit, const Vector3d& ray_direction) const {
  if (hit.material < 0) return background;
  const SynthMaterial& m = materials[hit.material];
  const double lambert = std::max(0.0, hit.normal.dot(to_light));
  Vector3d radiance = Albedo(m, hit.uv) * (ambient + (1 - ambient) * lambert);
  if (m.specular > 0 && lambert > 0) {
    const Vector3d half = (to_light - ray_direction).normalized();
    radiance +=
        Vector3d::Constant(m.specular * std::pow(std::max(0.0, hit.normal.dot(half)), m.shininess));
  }
  return radiance;
}

void RenderSynthView(const SynthWorld& world, const Camera& camera, int supersample, cv::Mat* bgr,
                     cv::Mat* depth, const SynthPhotometry& photometry) {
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
      rgb[static_cast<size_t>(r) * width + c] = Expose(sum * (inv * inv), camera, c, r, photometry);
      if (depth != nullptr) {
        const Ray ray = camera.RayThrough(Vector2d(c + 0.5, r + 0.5));
        const SynthHit hit = world.Trace(ray);
        const double z = hit.material < 0
                             ? 0.0
                             : (camera.cam_from_world() * (ray.origin + hit.t * ray.direction)).z();
        depth->at<float>(r, c) = static_cast<float>(z);
      }
    }
  }
  *bgr = ToBgr8(rgb, width, height);
}

}  // namespace ibr
