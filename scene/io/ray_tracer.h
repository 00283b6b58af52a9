#ifndef IBR_SCENE_IO_RAY_TRACER_H_
#define IBR_SCENE_IO_RAY_TRACER_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "scene/camera.h"

namespace ibr {

// The ray tracer behind the synthetic scenes (synth.h): exact intersections of
// rays with planes, boxes and spheres; procedural albedo (value noise, bricks,
// marble, tiles) and, on purpose, flat and repetitive (checker, stripes)
// surfaces, since that is where depth search fails; Lambertian shading with an
// optional Blinn-Phong highlight under one directional light; and a per-view
// sensor model. An image depends only on the world, the camera, the
// supersampling and the photometry, never on how threads share the pixels.

// The albedo patterns of SynthMaterial.
enum class SynthPattern { kFlat, kNoise, kBricks, kChecker, kStripes, kMarble, kTiles };

// A surface's albedo as a function of its 2D surface coordinates (scene units).
struct SynthMaterial {
  SynthPattern pattern = SynthPattern::kFlat;
  Eigen::Vector3d a{0.5, 0.5, 0.5};  // main colour, RGB in [0, 1]
  Eigen::Vector3d b{0.5, 0.5, 0.5};  // second colour
  double scale = 1.0;                // feature size (period, brick width), scene units
  uint32_t seed = 0;
  double specular = 0.0;    // Blinn-Phong highlight strength (0: Lambertian only)
  double shininess = 30.0;  // Blinn-Phong exponent
};

// The nearest intersection found so far along a ray.
struct SynthHit {
  double t = std::numeric_limits<double>::infinity();  // ray parameter
  Eigen::Vector3d normal;                              // unit, facing the incoming ray
  Eigen::Vector2d uv;                                  // surface coordinates, scene units
  int material = -1;  // index into SynthWorld::materials; -1: no surface
};

// The primitives. Each Intersect replaces `hit` when the ray meets the
// primitive at 1e-9 < t < hit.t.

// A plane through `origin` spanned by unit axes u, v; bounded to
// |s| <= half_u, |r| <= half_v in those axes (infinite extents allowed).
struct SynthPlane {
  Eigen::Vector3d origin, u, v;
  double half_u = std::numeric_limits<double>::infinity();
  double half_v = std::numeric_limits<double>::infinity();
  int material = 0;

  void Intersect(const Ray& ray, SynthHit& hit) const;
};

// An oriented box: centre, world_from_box rotation, half extents. Seen from
// inside (a room) it intersects its far wall.
struct SynthBox {
  Eigen::Vector3d center;
  Eigen::Matrix3d world_from_box = Eigen::Matrix3d::Identity();
  Eigen::Vector3d half;
  int material = 0;

  void Intersect(const Ray& ray, SynthHit& hit) const;
};

struct SynthSphere {
  Eigen::Vector3d center;
  double radius = 1;
  int material = 0;

  void Intersect(const Ray& ray, SynthHit& hit) const;
};

// The primitives of a scene, their materials and the light.
class SynthWorld {
 public:
  std::vector<SynthMaterial> materials;
  std::vector<SynthPlane> planes;
  std::vector<SynthBox> boxes;
  std::vector<SynthSphere> spheres;
  Eigen::Vector3d to_light = Eigen::Vector3d(0, -1, 0);  // unit vector towards the light
  double ambient = 0.35;
  // What a ray that meets no surface sees (the presets without one are closed).
  Eigen::Vector3d background = Eigen::Vector3d::Zero();

  // Appends a material (its seed from its index) and returns its index.
  int AddMaterial(SynthPattern pattern, Eigen::Vector3d a, Eigen::Vector3d b, double scale,
                  double specular = 0, double shininess = 30);

  // The nearest surface along `ray` (material -1 where there is none).
  SynthHit Trace(const Ray& ray) const;

  // The light leaving the hit point towards the ray's origin.
  Eigen::Vector3d Radiance(const SynthHit& hit, const Eigen::Vector3d& ray_direction) const;
};

// What a view's sensor does to the light: applied after shading, per image.
struct SynthPhotometry {
  double exposure = 1.0;     // gain on the radiance (auto-exposure of a hand-held shot)
  double vignetting = 0.0;   // 0: none; 1: the full cos^4 falloff of the off-axis angle
  double noise_sigma = 0.0;  // Gaussian sensor noise, standard deviation in [0, 1] units
  uint32_t noise_seed = 0;   // the noise is a function of (seed, pixel): deterministic
};

// A uniform deviate in [0, 1) at the lattice point (x, y) for `seed`: an
// integer hash, the same on every platform. Textures, sensor noise and the
// presets' jitter are made of it.
double LatticeUniform(int32_t x, int32_t y, uint32_t seed);

// Ray-casts one view. `bgr` gets CV_8UC3 colour, each pixel the mean of
// `supersample` x `supersample` rays, then the view's photometry; `depth` (if
// not null) gets CV_32FC1 depth along the optical axis at the pixel centre, 0
// where the ray meets no surface.
void RenderSynthView(const SynthWorld& world, const Camera& camera, int supersample, cv::Mat* bgr,
                     cv::Mat* depth, const SynthPhotometry& photometry = {});

}  // namespace ibr

#endif  // IBR_SCENE_IO_RAY_TRACER_H_
