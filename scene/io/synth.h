#ifndef IBR_SCENE_IO_SYNTH_H_
#define IBR_SCENE_IO_SYNTH_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "scene/camera.h"

namespace ibr {

// Built-in synthetic scenes, ray-cast in-process with exact geometry: textured
// planes, boxes and spheres with procedural textures (value-noise, bricks,
// marble), plus textureless (flat) and repetitive (checker, stripes) patches on
// purpose, since that is where depth search fails. The output depends only on
// the preset and the image size.
//
// corridor, orbit and rotation are clean: Lambertian shading under a fixed
// light, so a surface point has the same colour from every view. object and
// forward behave like real captures: a specular term (the colour of a point
// changes with the view), per-image exposure gain, vignetting and sensor noise,
// and for object a uniform background that is seen at no depth at all.

class SynthWorld;  // the primitives of a preset; see synth.cc

// What a view's sensor does to the light: applied after shading, per image.
struct SynthPhotometry {
  double exposure = 1.0;     // gain on the radiance (auto-exposure of a hand-held shot)
  double vignetting = 0.0;   // 0: none; 1: the full cos^4 falloff of the off-axis angle
  double noise_sigma = 0.0;  // Gaussian sensor noise, standard deviation in [0, 1] units
  uint32_t noise_seed = 0;   // the noise is a function of (seed, pixel): deterministic
};

struct NamedCamera {
  std::string name;  // file name of the view, e.g. "ref_003.png"
  Camera camera;
  SynthPhotometry photometry;
};

struct SynthPreset {
  std::string name;
  std::shared_ptr<const SynthWorld> world;
  std::vector<NamedCamera> references;  // become the scene's reference images
  std::vector<NamedCamera> targets;     // held-out views with ground truth
};

// The preset names: "corridor" (thesis Fig. 4.3: cameras evenly spaced on a
// line, all looking perpendicular to it; targets behind the line), "orbit"
// (a ring of cameras looking at an object cluster), "rotation" (one centre,
// several orientations: a pure-rotation set), "object" (about 100 cameras on a
// hemisphere around an object on a uniform white background, targets between
// them, like the standard 360-degree object benchmarks) and "forward" (20
// hand-held forward-facing photos in a rough grid with pose jitter, exposure
// changes, vignetting, noise and highlights, targets among them, like the
// standard forward-facing real captures).
const std::vector<std::string>& SynthPresetNames();

// The cameras and world of a preset at the given image size (the field of
// view does not depend on the size). INVALID_ARGUMENT for an unknown preset or
// a size out of [16, 8192].
absl::StatusOr<SynthPreset> MakeSynthPreset(const std::string& name, int width, int height);

// Ray-casts one view. `bgr` gets CV_8UC3 colour, each pixel the mean of
// `supersample` x `supersample` rays, then the view's photometry; `depth` (if
// not null) gets CV_32FC1 depth along the optical axis at the pixel centre, 0
// where the ray meets no surface (the background of `object`).
void RenderSynthView(const SynthWorld& world, const Camera& camera, int supersample,
                     cv::Mat* bgr, cv::Mat* depth, const SynthPhotometry& photometry = {});

struct SynthOptions {
  std::string preset = "corridor";
  int width = 640;      // pixels
  int height = 480;     // pixels
  int supersample = 3;  // rays per pixel along each axis (anti-aliasing)
  std::filesystem::path out;
  bool force = false;   // replace an existing `out`
};

struct SynthSummary {
  int references = 0;
  int targets = 0;
};

// Writes a preset as a scene directory:
//   OUT/scene.json, OUT/images/ref_NNN.png            the reference images
//   OUT/truth/depth/ref_NNN.pfm                       their true depth (float32, optical
//                                                     axis, 0 where no surface)
//   OUT/targets/images/tgt_NNN.png                    ground-truth target views
//   OUT/targets/depth/tgt_NNN.pfm                     their depth, the same way
//   OUT/targets/sparse/{cameras,images,points3D}.txt  the targets as a COLMAP model
// Everything is written to a temporary directory, then renamed into place.
// `progress` (may be empty) is called after each view with (done, total).
absl::StatusOr<SynthSummary> WriteSynthScene(
    const SynthOptions& options, const std::function<void(int, int)>& progress = {});

// Reads a depth map written by WriteSynthScene (CV_32FC1).
absl::StatusOr<cv::Mat> ReadDepthMap(const std::filesystem::path& path);

}  // namespace ibr

#endif  // IBR_SCENE_IO_SYNTH_H_
