#include <glog/logging.h>

#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/progress.h"
#include "common/status.h"
#include "render/metrics.h"
#include "render/renderer.h"
#include "render/target_renderer.h"
#include "scene/io/camera_path.h"
#include "scene/io/colmap.h"
#include "scene/io/depth_io.h"
#include "scene/io/ground_truth.h"
#include "scene/io/image_io.h"
#include "scene/scene.h"
#include "tools/commands.h"
#include "viewer/video_file.h"
#include "viewer/viewer.h"

namespace ibr {
namespace fs = std::filesystem;
namespace {

struct RenderCommandOptions {
  fs::path scene;
  fs::path targets;  // a COLMAP model of the target poses, or a camera path file
  fs::path path;     // a camera path file (the same as --targets with one)
  fs::path out;
  fs::path video;               // also an MP4 of the views in order; empty: none
  double fps = 30;              // the video's frame rate
  int width = 0;                // the views' width, intrinsics scaled; 0: the targets' own
  fs::path ground_truth;        // optional: images by target name
  fs::path ground_truth_depth;  // optional: <stem>.pfm per target (method oracle)
  std::string method = "auto";
  std::string cost = "sad";
  bool write_depth = false;  // OUT/depth/<name>.png: the depth used, as inverse depth
  // Where every reference has its depth map and the method is depth or auto:
  // references blended, and more only filling what those do not see
  // (docs/rendering.md).
  int depth_refs = 6;
  int spare_refs = 3;
  RenderOptions render;
};

// `status` with each RenderOptions field that a flag sets named by the flag.
absl::Status WithRenderFlags(const absl::Status& status) {
  return InTermsOfFlags(status, {{"RenderOptions.refs", "--refs"},
                                 {"RenderOptions.mesh_step", "--mesh-step"},
                                 {"RenderOptions.min_step", "--min-step"},
                                 {"RenderOptions.depth_samples", "--depth-samples"},
                                 {"RenderOptions.refine_samples", "--refine-samples"},
                                 {"RenderOptions.jump_px", "--jump-px"},
                                 {"RenderOptions.patch_radius", "--patch-radius"},
                                 {"RenderOptions.match_cost", "--cost"},
                                 {"RenderOptions.smoothness", "--smoothness"},
                                 {"RenderOptions.consistency", "--consistency"},
                                 {"RenderOptions.depth_scale", "--depth-scale"},
                                 {"RenderOptions.planes", "--planes"},
                                 {"RenderOptions.window", "--sweep-window"}});
}

// The targets, named: a COLMAP model (a directory, or its images.txt) with
// its cameras and image names, or a camera path file (`ibr path`,
// `ibr view --record`; scene/io/camera_path.h) whose poses take the scene's
// first camera and the names of the frames `ibr view` writes, frame-00000.png
// on. Each scaled to `width` where it is not 0.
absl::StatusOr<std::vector<std::pair<std::string, Camera>>> ReadTargets(
    const fs::path& path, const SceneManifest& manifest, int width) {
  std::vector<std::pair<std::string, Camera>> targets;
  if (fs::is_directory(path) || path.filename() == "images.txt") {
    IBR_ASSIGN_OR_RETURN(ColmapModel model,
                         ReadColmapModel(fs::is_directory(path) ? path : path.parent_path()));
    IBR_ASSIGN_OR_RETURN(targets, ColmapPinholeCameras(model));
  } else {
    IBR_ASSIGN_OR_RETURN(std::vector<Rigid3d> poses, ReadCameraPath(path));
    if (manifest.cameras.empty()) {
      return absl::FailedPreconditionError("the scene has no camera to render its path with");
    }
    for (size_t i = 0; i < poses.size(); ++i) {
      targets.emplace_back(absl::StrFormat("frame-%05d.png", i),
                           Camera(manifest.cameras.front().intrinsics, poses[i]));
    }
  }
  for (auto& [name, camera] : targets) {
    camera = Camera(ScaledIntrinsics(camera.intrinsics(), width), camera.cam_from_world());
  }
  return targets;
}

absl::Status RunRender(RenderCommandOptions o) {
  IBR_ASSIGN_OR_RETURN(o.render.method, ParseRenderMethod(o.method));
  IBR_ASSIGN_OR_RETURN(o.render.match_cost, ParseMatchCost(o.cost));
  LoadSceneOptions load;
  load.verify_images = false;  // only the references used are read (and verified)
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(o.scene, load));
  if (o.targets.empty() == o.path.empty()) {
    return absl::InvalidArgumentError("give the targets as --targets MODEL or --path FILE");
  }
  if (o.width < 0) return absl::InvalidArgumentError("--width: need >= 0 (0: the targets' own)");
  if (!o.video.empty() && (o.video.extension() != ".mp4" || !(o.fps > 0))) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--video %s --fps %g: need a .mp4 file and a rate > 0", o.video.string(), o.fps));
  }
  const fs::path& targets_file = o.path.empty() ? o.targets : o.path;
  IBR_ASSIGN_OR_RETURN(auto targets, ReadTargets(targets_file, scene.manifest, o.width));
  // A target's NAME becomes a path under --out: all checked before any write.
  for (const auto& target : targets) {
    if (absl::Status s = ValidateImageName(target.first); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(targets_file.string(), ": target image NAME '",
                                                     target.first, "': ", s.message()));
    }
  }
  if (o.render.method == RenderMethod::kOracle && o.ground_truth_depth.empty()) {
    return absl::InvalidArgumentError("--method oracle needs --ground-truth-depth DIR");
  }
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) return absl::PermissionDeniedError(o.out.string() + ": cannot create: " + ec.message());

  if (scene.present.empty())
    return absl::FailedPreconditionError(o.scene.string() + ": no images present");
  if (o.depth_refs < 1 || o.spare_refs < 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--depth-refs %d, --spare-refs %d: need >= 1 and >= 0", o.depth_refs, o.spare_refs));
  }
  std::optional<VideoFile> video;
  if (!o.video.empty()) {
    IBR_RETURN_IF_ERROR(CreateDirectories(fs::absolute(o.video).parent_path()));
    video.emplace(o.video, o.fps);
  }
  TargetRenderer renderer(scene, o.depth_refs, o.spare_refs);
  std::string csv = "name,method,ms,psnr,psnr_covered,ssim,coverage\n";
  Progress progress("render");
  for (size_t t = 0; t < targets.size(); ++t) {
    const auto& [name, camera] = targets[t];
    RenderOptions options = o.render;
    if (options.method == RenderMethod::kOracle) {
      IBR_ASSIGN_OR_RETURN(
          options.oracle_depth,
          ReadGroundTruthDepth(o.ground_truth_depth / fs::path(name).replace_extension(".pfm")));
    }
    absl::StatusOr<TargetRenderer::View> view = renderer.Render(camera, std::move(options));
    if (!view.ok()) return Annotate(WithRenderFlags(view.status()), "target '" + name + "'");
    const RenderResult& result = view->result;
    const double ms = view->ms;
    const DepthRange& range = view->options.depth_range;
    const fs::path out_name = fs::path(name).replace_extension(".png");
    IBR_ASSIGN_OR_RETURN(std::string png,
                         EncodeImage(result.bgr, ImageEncoding::kPng, PngEffort::kFast));
    fs::create_directories((o.out / out_name).parent_path(), ec);
    IBR_RETURN_IF_ERROR(WriteFileAtomic(o.out / out_name, png));
    if (o.write_depth && !result.depth.empty()) {
      // 8-bit inverse depth over the searched range: white near, black far or unknown.
      const double s_far = 1.0 / range.far, s_near = 1.0 / range.near;
      cv::Mat inverse = 1.0 / result.depth;
      cv::Mat grey;
      inverse.convertTo(grey, CV_8U, 255.0 / (s_near - s_far), -255.0 * s_far / (s_near - s_far));
      grey.setTo(0, result.depth <= 0);
      cv::Mat bgr;
      cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
      IBR_ASSIGN_OR_RETURN(std::string depth_png,
                           EncodeImage(bgr, ImageEncoding::kPng, PngEffort::kFast));
      const fs::path depth_name = fs::path("depth") / out_name;
      fs::create_directories((o.out / depth_name).parent_path(), ec);
      IBR_RETURN_IF_ERROR(WriteFileAtomic(o.out / depth_name, depth_png));
    }
    if (video) IBR_RETURN_IF_ERROR(video->Add(result.bgr));
    std::string quality = ",,,";
    if (!o.ground_truth.empty()) {
      const fs::path truth_path = o.ground_truth / name;
      IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(truth_path));
      IBR_ASSIGN_OR_RETURN(cv::Mat truth, DecodeImage(bytes, truth_path.string()));
      if (truth.size() != result.bgr.size()) {
        return absl::InvalidArgumentError(truth_path.string() + ": not the target's size");
      }
      // PSNR over the whole image, and over the pixels some reference sees;
      // SSIM over the whole image; how many pixels are seen is coverage.
      quality = absl::StrFormat("%.3f,%.3f,%.4f,%.4f", Psnr(result.bgr, truth),
                                Psnr(result.bgr, truth, result.coverage), Ssim(result.bgr, truth),
                                Coverage(result.coverage));
    }
    absl::StrAppendFormat(&csv, "%s,%s,%.2f,%s\n", name, RenderMethodName(result.method), ms,
                          quality);
    LOG(INFO) << name << ": " << result.reason;
    if (result.method == RenderMethod::kEpipolar) {
      const RenderResult::MeshStats& mesh = result.mesh;
      LOG(INFO) << absl::StrFormat(
          "%s: mesh of %d coarse vertices (%d textureless), %d refined, %d interpolated", name,
          mesh.coarse, mesh.textureless, mesh.refined, mesh.interpolated);
    }
    progress.Update(static_cast<int>(t + 1), static_cast<int>(targets.size()));
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(o.out / "render.csv", csv));
  std::cout << absl::StrFormat("wrote %d views and %s\n", targets.size(),
                               (o.out / "render.csv").string());
  if (video) {
    IBR_RETURN_IF_ERROR(video->Finish());
    std::cout << absl::StrFormat("wrote %s (%s, %g frames/s)\n", o.video.string(),
                                 CodecName(video->codec()), o.fps);
  }
  return absl::OkStatus();
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto o = std::make_shared<RenderCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render target poses offline from a local scene.\n"
      "The targets are a camera path (--path: `ibr path` writes one, `ibr view --record` too;\n"
      "one `qw qx qy qz tx ty tz`, cam_from_world, per line), rendered with the scene's first\n"
      "camera and named frame-00000.png on, or a COLMAP model (--targets; text or binary,\n"
      "pinhole cameras) with its own cameras and names. Writes OUT/<target name>.png and\n"
      "OUT/render.csv (name,method,ms,psnr,psnr_covered,ssim,coverage; the last four only with\n"
      "--ground-truth: PSNR and SSIM over the whole image, psnr_covered over the pixels some\n"
      "reference sees, coverage the share of those), and with --video an MP4 of the views in\n"
      "order. ms is the rendering alone, references decoded.\n"
      "A fly-through of a scene: ibr path --scene S --kind spiral --out p.txt &&\n"
      "  ibr render --scene S --path p.txt --out frames --video fly.mp4");
  cmd->add_option("--scene", o->scene, "Scene directory")
      ->required()
      ->check(CLI::ExistingDirectory);
  CLI::Option* path = cmd->add_option("--path", o->path, "Target poses: a camera path file")
                          ->check(CLI::ExistingFile);
  cmd->add_option("--targets", o->targets,
                  "Target poses: a COLMAP model directory (or its images.txt), or a camera "
                  "path file")
      ->check(CLI::ExistingPath)
      ->excludes(path);
  cmd->add_option("--video", o->video,
                  "Also write the views, in order, as this MP4 (H.264 where FFmpeg has an "
                  "encoder, else MPEG-4 Part 2)");
  cmd->add_option("--fps", o->fps, "Frame rate of --video")->capture_default_str();
  cmd->add_option("--width", o->width,
                  "Render at this width, the height and the intrinsics scaled alike (0: the "
                  "targets' size)")
      ->capture_default_str();
  cmd->add_option("--out", o->out, "Directory for the rendered views")->required();
  cmd->add_option("--method", o->method,
                  "auto|depth|epipolar|planesweep|nearest|homography|oracle (auto: depth where "
                  "every reference used ships its depth map, else epipolar)")
      ->capture_default_str();
  cmd->add_option("--refs", o->render.refs, "References per view (searched depth)")
      ->capture_default_str();
  cmd->add_option("--depth-refs", o->depth_refs,
                  "References blended where the scene ships every reference's depth map "
                  "(method depth, or auto)")
      ->capture_default_str();
  cmd->add_option("--spare-refs", o->spare_refs,
                  "With depth maps: references past --depth-refs that only fill what those "
                  "do not see")
      ->capture_default_str();
  cmd->add_option("--depth-scale", o->render.depth_scale,
                  "With depth maps: rasterise them at 1/N of the view's width and height "
                  "(where that leaves 160x120 pixels): 2 is about a third faster, 0.1-0.3 dB "
                  "lower")
      ->capture_default_str();
  cmd->add_option("--mesh-step", o->render.mesh_step,
                  "Epipolar: pixels between coarse mesh vertices")
      ->capture_default_str();
  cmd->add_option("--depth-samples", o->render.depth_samples,
                  "Epipolar: depth hypotheses per coarse vertex")
      ->capture_default_str();
  cmd->add_option("--min-step", o->render.min_step,
                  "Epipolar: finest step of the refinement where depth jumps, px")
      ->capture_default_str();
  cmd->add_option("--refine-samples", o->render.refine_samples,
                  "Epipolar: depth hypotheses per refined vertex")
      ->capture_default_str();
  cmd->add_option("--jump-px", o->render.jump_px,
                  "Epipolar: parallax, px, of a depth jump that makes a cell split")
      ->capture_default_str();
  cmd->add_option("--patch-radius", o->render.patch_radius, "Epipolar: matching patch radius, px")
      ->capture_default_str();
  cmd->add_option("--cost", o->cost, "Epipolar: matching cost")
      ->check(CLI::IsMember({"sad", "zncc", "census"}))
      ->capture_default_str();
  cmd->add_option("--smoothness", o->render.smoothness,
                  "Epipolar: cost of a depth jump between coarse vertices (0: no aggregation)")
      ->capture_default_str();
  cmd->add_option("--consistency", o->render.consistency,
                  "Blending: down-weight samples that differ from the best-aligned one's by "
                  "about this many grey levels (0: off)")
      ->capture_default_str();
  cmd->add_flag("--occlusion", o->render.occlusion,
                "Skip a reference where the depth says a nearer surface hides the point");
  cmd->add_flag("--write-depth", o->write_depth,
                "Also write OUT/depth/<name>.png, the depth used (inverse depth, white = near)");
  cmd->add_option("--planes", o->render.planes, "Plane sweep: number of planes")
      ->capture_default_str();
  AddRenamedFlag(cmd, "--window", "--sweep-window");
  cmd->add_option("--sweep-window", o->render.window, "Plane sweep: aggregation window, px (odd)")
      ->capture_default_str();
  cmd->add_option("--ground-truth", o->ground_truth, "Ground-truth images, by target name");
  cmd->add_option("--ground-truth-depth", o->ground_truth_depth,
                  "Ground-truth depth maps (<name>.pfm), for --method oracle");
  cmd->callback([o] { Finish(RunRender(*o)); });
}

}  // namespace ibr
