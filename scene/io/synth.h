#ifndef IBR_SCENE_IO_SYNTH_H_
#define IBR_SCENE_IO_SYNTH_H_

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "scene/camera.h"
#include "scene/io/ray_tracer.h"

namespace ibr {

// Built-in synthetic scenes, ray-cast (ray_tracer.h) with exact geometry:
// textured planes, boxes and spheres, with textureless and repetitive patches
// on purpose. The output depends only on the preset and the image size.
//
// corridor, orbit and rotation are clean: Lambertian shading under a fixed
// light, so a surface point has the same colour from every view. object and
// forward behave like real captures: a specular term (the colour of a point
// changes with the view), per-image exposure gain, vignetting and sensor noise,
// and for object a uniform background that is seen at no depth at all.

// One view of a preset.
struct NamedCamera {
  std::string name;  // file name of the view, e.g. "ref_003.png"
  Camera camera;
  SynthPhotometry photometry;
};

// A preset: its world and its views.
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

struct SynthOptions {
  std::string preset = "corridor";
  int width = 640;      // pixels
  int height = 480;     // pixels
  int supersample = 3;  // rays per pixel along each axis (anti-aliasing)
  std::filesystem::path out;
  bool force = false;  // replace an existing `out`
};

struct SynthSummary {
  int references = 0;
  int targets = 0;
};

// Writes a preset as a scene directory:
//   OUT/scene.json, OUT/images/ref_NNN.png            the reference images
//   OUT/masks/<id>.png                                 the foreground masks of the
//                                                     references that see background
//                                                     (object): where a ray meets no
//                                                     surface (mask_io.h)
//   OUT/truth/depth/ref_NNN.pfm                       their true depth (ground_truth.h)
//   OUT/targets/images/tgt_NNN.png                    ground-truth target views
//   OUT/targets/depth/tgt_NNN.pfm                     their true depth
//   OUT/targets/sparse/{cameras,images,points3D}.txt  the targets as a COLMAP model
// Everything is written to a temporary directory, then renamed into place.
// `progress` (may be empty) is called after each view with (done, total).
absl::StatusOr<SynthSummary> WriteSynthScene(const SynthOptions& options,
                                             const std::function<void(int, int)>& progress = {});

}  // namespace ibr

#endif  // IBR_SCENE_IO_SYNTH_H_
