#ifndef IBR_SCENE_IO_SYNTH_H_
#define IBR_SCENE_IO_SYNTH_H_

#include <filesystem>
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
// purpose, since that is where depth search fails. Shading is Lambertian with a
// fixed light, so a surface point has the same colour from every view, and the
// output depends only on the preset and the image size.

class SynthWorld;  // the primitives of a preset; see synth.cc

struct NamedCamera {
  std::string name;  // file name of the view, e.g. "ref_003.png"
  Camera camera;
};

struct SynthPreset {
  std::string name;
  std::shared_ptr<const SynthWorld> world;
  std::vector<NamedCamera> references;  // become the scene's reference images
  std::vector<NamedCamera> targets;     // held-out views with ground truth
};

// The preset names: "corridor" (thesis Fig. 4.3: cameras evenly spaced on a
// line, all looking perpendicular to it; targets behind the line), "orbit"
// (a ring of cameras looking at an object cluster) and "rotation" (one centre,
// several orientations: a pure-rotation set).
const std::vector<std::string>& SynthPresetNames();

// The cameras and world of a preset at the given image size (the field of
// view does not depend on the size). INVALID_ARGUMENT for an unknown preset or
// a size out of [16, 8192].
absl::StatusOr<SynthPreset> MakeSynthPreset(const std::string& name, int width, int height);

// Ray-casts one view. `bgr` gets CV_8UC3 colour, each pixel the mean of
// `supersample` x `supersample` rays; `depth` (if not null) gets CV_32FC1 depth
// along the optical axis at the pixel centre. Every ray hits a surface.
void RenderSynthView(const SynthWorld& world, const Camera& camera, int supersample,
                     cv::Mat* bgr, cv::Mat* depth);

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
//   OUT/targets/images/tgt_NNN.png                    ground-truth target views
//   OUT/targets/depth/tgt_NNN.pfm                     their depth (float32, optical axis)
//   OUT/targets/sparse/{cameras,images,points3D}.txt  the targets as a COLMAP model
// Everything is written to a temporary directory, then renamed into place.
// `progress` (may be empty) is called after each view with (done, total).
absl::StatusOr<SynthSummary> WriteSynthScene(
    const SynthOptions& options, const std::function<void(int, int)>& progress = {});

// Reads a depth map written by WriteSynthScene (CV_32FC1).
absl::StatusOr<cv::Mat> ReadDepthMap(const std::filesystem::path& path);

}  // namespace ibr

#endif  // IBR_SCENE_IO_SYNTH_H_
