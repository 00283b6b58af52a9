#include "scene/io/synth.h"

#include <cmath>
#include <limits>

#include <opencv2/core.hpp>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/fs.h"
#include "common/status.h"
#include "scene/io/colmap.h"
#include "scene/io/ground_truth.h"
#include "scene/io/image_io.h"
#include "scene/io/mask_io.h"
#include "scene/scene.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

using Eigen::Vector3d;
using Pattern = SynthPattern;

constexpr double kInf = std::numeric_limits<double>::infinity();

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
  struct Target {
    double x, y, z, yaw;
  };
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
  w.planes.push_back(
      {Vector3d(0, 0, 0), Vector3d::UnitZ(), Vector3d::UnitX(), room_half, room_half, floor});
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
    const Vector3d at =
        eye + OnRing(22.5 + 45.0 * i, 3.0 + 0.4 * (i % 3), 0) - Vector3d(0, eye.y(), 0);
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

// A uniform deviate in [lo, hi) for (index, slot) of a preset: jitter that is
// the same on every platform (no std:: distribution).
double Jitter(int index, int slot, double lo, double hi) {
  return lo + (hi - lo) * LatticeUniform(index, slot, 0xA5A5u);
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
        {ViewName("tgt", i), Camera(k, LookAt(on_hemisphere(slot, kCameras, 0.5), look, down)), p});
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
  w.planes.push_back({Vector3d(0, 0, 9), x, y, kInf, kInf, wall});         // back wall
  w.planes.push_back({Vector3d(-1.6, 0, 8.95), x, y, 1.2, 0.9, bricks});   // brick panel
  w.planes.push_back({Vector3d(1.9, -0.9, 8.9), x, y, 0.9, 0.6, poster});  // textureless
  w.planes.push_back({Vector3d(0, 1.6, 0), x, z, kInf, kInf, wall});       // floor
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
  const double kTargetCells[][2] = {{0.5, 0.5}, {2.5, 0.5}, {1.5, 1.5},
                                    {3.5, 1.5}, {0.5, 2.5}, {2.5, 2.5}};
  for (size_t i = 0; i < std::size(kTargetCells); ++i) {
    SynthPhotometry p = sensor;
    p.noise_seed = 4000u + static_cast<uint32_t>(i);
    preset.targets.push_back(
        {ViewName("tgt", i),
         shot(kTargetCells[i][0], kTargetCells[i][1], 100 + static_cast<int>(i)), p});
  }
  return preset;
}

}  // namespace

const std::vector<std::string>& SynthPresetNames() {
  static const std::vector<std::string> kNames = {"corridor", "orbit", "rotation", "object",
                                                  "forward"};
  return kNames;
}

absl::StatusOr<SynthPreset> MakeSynthPreset(const std::string& name, int width, int height) {
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    return absl::InvalidArgumentError(
        absl::StrFormat("image size %dx%d: width and height must be in [16, 8192]", width, height));
  }
  const Intrinsics k = MakeIntrinsics(width, height);
  if (name == "corridor") return MakeCorridor(k);
  if (name == "orbit") return MakeOrbit(k);
  if (name == "rotation") return MakeRotation(k);
  if (name == "object") return MakeObject(k);
  if (name == "forward") return MakeForward(k);
  return absl::InvalidArgumentError(absl::StrFormat("unknown preset '%s' (known: %s)", name,
                                                    absl::StrJoin(SynthPresetNames(), ", ")));
}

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
    IBR_ASSIGN_OR_RETURN(ReferenceImage image, write_view(view, i, root / kImagesDirName, &depth));
    double min_depth, max_depth;
    cv::minMaxLoc(depth, &min_depth, &max_depth, nullptr, nullptr, depth > 0);
    if (!(max_depth > 0)) {
      return absl::InternalError(view.name + ": the preset's reference sees no surface");
    }
    image.depth_range = {min_depth / 1.05, max_depth * 1.05};
    IBR_RETURN_IF_ERROR(WriteGroundTruthDepth(truth_dir / GroundTruthDepthName(view.name), depth));
    // Where the view sees background (its pixel centre's ray meets nothing),
    // the scene says so, as an import keeps an RGBA dataset's alpha.
    if (cv::countNonZero(depth > 0) < static_cast<int>(depth.total())) {
      IBR_RETURN_IF_ERROR(WriteMask(root / kMasksDirName, depth > 0, image));
    }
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
    IBR_RETURN_IF_ERROR(
        WriteGroundTruthDepth(target_dir / "depth" / GroundTruthDepthName(view.name), depth));
    targets.images.push_back(std::move(image));
  }
  IBR_RETURN_IF_ERROR(WriteColmapModel(target_dir / "sparse", ColmapModelFromManifest(targets)));
  IBR_RETURN_IF_ERROR(staging.Commit(options.force));
  return SynthSummary{static_cast<int>(preset.references.size()),
                      static_cast<int>(preset.targets.size())};
}

}  // namespace ibr
