#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/progress.h"
#include "common/status.h"
#include "render/scene_depth.h"
#include "scene/io/colmap.h"
#include "scene/io/dataset.h"
#include "scene/io/export.h"
#include "scene/io/llff.h"
#include "scene/io/nerf.h"
#include "scene/io/shard.h"
#include "scene/io/synth.h"
#include "scene/scene.h"
#include "tools/commands.h"

namespace ibr {
namespace {

// "NEAR,FAR" as a depth range.
absl::StatusOr<DepthRange> ParseDepthRange(const std::string& text) {
  std::vector<std::string> parts = absl::StrSplit(text, ',');
  DepthRange range;
  if (parts.size() != 2 || !absl::SimpleAtod(parts[0], &range.near) ||
      !absl::SimpleAtod(parts[1], &range.far)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--depth-range '", text, "': expected NEAR,FAR, e.g. 0.5,20"));
  }
  return range;
}

// The scene summary of `ibr scene info`.
void PrintSceneInfo(const Scene& scene) {
  const SceneManifest& m = scene.manifest;
  std::cout << "scene: " << scene.dir.string() << "\n";
  std::cout << "name: " << m.name << "\n";
  std::cout << "scene_id: " << SceneIdOf(m) << "\n";
  std::cout << "images: " << m.images.size() << " (" << scene.present.size()
            << " present in this directory)\n";
  uint64_t bytes = 0;
  for (const ReferenceImage& image : m.images) bytes += image.byte_size;
  std::cout << absl::StrFormat("bytes: %d (%.1f MiB)\n", bytes, bytes / 1048576.0);
  uint64_t depth_bytes = 0;
  int listed = 0;
  for (const ReferenceImage& image : m.images) {
    if (!image.depth.has_value()) continue;
    ++listed;
    depth_bytes += image.depth->byte_size;
  }
  std::cout << absl::StrFormat("depth maps: %d listed, %d present (%.1f MiB)%s\n", listed,
                               scene.depth_present.size(), depth_bytes / 1048576.0,
                               listed == 0 ? "; `ibr scene depth` computes them" : "");
  for (const std::string& warning : scene.warnings) std::cout << "warning: " << warning << "\n";
  std::cout << "cameras: " << m.cameras.size() << "\n";
  for (const SceneCamera& camera : m.cameras) {
    const Intrinsics& k = camera.intrinsics;
    std::cout << absl::StrFormat("  camera %d: %dx%d fx=%.2f fy=%.2f cx=%.2f cy=%.2f\n",
                                 camera.id.value(), k.width, k.height, k.fx, k.fy, k.cx, k.cy);
  }
  // Baselines: distance from each camera centre to its nearest neighbour.
  std::vector<Eigen::Vector3d> centres;
  for (const ReferenceImage& image : m.images) centres.push_back(m.CameraOf(image).Center());
  std::vector<double> nearest;
  double extent = 0;
  for (size_t i = 0; i < centres.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < centres.size(); ++j) {
      if (i == j) continue;
      const double d = (centres[i] - centres[j]).norm();
      best = std::min(best, d);
      extent = std::max(extent, d);
    }
    if (std::isfinite(best)) nearest.push_back(best);
  }
  if (!nearest.empty()) {
    std::sort(nearest.begin(), nearest.end());
    std::cout << absl::StrFormat(
        "baseline: nearest-neighbour centre distance min %.4g median %.4g max %.4g; "
        "largest %.4g\n",
        nearest.front(), nearest[nearest.size() / 2], nearest.back(), extent);
    if (extent <= 1e-9 * std::max(1.0, m.depth_range.far)) {
      std::cout << "baseline: all centres coincide (a pure-rotation set)\n";
    }
  }
  std::cout << absl::StrFormat("depth_range: %.4g .. %.4g\n", m.depth_range.near,
                               m.depth_range.far);
}

void AddSynth(CLI::App& scene) {
  auto options = std::make_shared<SynthOptions>();
  CLI::App* cmd = scene.add_subcommand(
      "synth",
      "Generate a built-in synthetic scene with ground truth.\n"
      "Writes OUT/scene.json and OUT/images/ (the references), and held-out targets:\n"
      "OUT/targets/images/ (ground-truth views), OUT/targets/depth/*.pfm (their depth along\n"
      "the optical axis) and OUT/targets/sparse/ (their poses as a COLMAP text model).\n"
      "Deterministic for a given preset and size.");
  cmd->add_option("--preset", options->preset, "Scene to build")
      ->check(CLI::IsMember(SynthPresetNames()))
      ->capture_default_str();
  cmd->add_option("--out", options->out, "Scene directory to write")->required();
  cmd->add_option("--width", options->width, "Image width, pixels")->capture_default_str();
  cmd->add_option("--height", options->height, "Image height, pixels")->capture_default_str();
  cmd->add_option("--supersample", options->supersample,
                  "Rays per pixel along each axis (anti-aliasing)")
      ->capture_default_str();
  cmd->add_flag("--force", options->force, "Replace OUT if it exists");
  cmd->callback([options] {
    Progress progress("synth " + options->preset);
    auto summary =
        WriteSynthScene(*options, [&](int done, int total) { progress.Update(done, total); });
    if (summary.ok()) {
      std::cout << absl::StrFormat("wrote %s: %d references, %d targets (%dx%d)\n",
                                   options->out.string(), summary->references, summary->targets,
                                   options->width, options->height);
    }
    Finish(summary.status());
  });
}

// The line an import adds when it read back an ibr export whole.
void PrintRestored(bool restored) {
  if (restored) {
    std::cout << "  restored from the export's ibr/ sidecar: the same scene (ids, poses, depth "
                 "ranges, depth maps, masks, targets), the same scene id\n";
  }
}

// Runs a COLMAP import and reports it; `import` and `import-colmap` share it.
void RunImportColmap(ImportColmapOptions& options, const std::string& depth_range) {
  if (!depth_range.empty()) {
    auto range = ParseDepthRange(depth_range);
    if (!range.ok()) return Finish(range.status());
    options.fallback_depth_range = *range;
  }
  auto summary = ImportColmap(options);
  if (summary.ok()) {
    std::cout << absl::StrFormat(
        "wrote %s: %d references, %d targets from the COLMAP %s model %s (images from %s; %d "
        "undistorted); depth range from 3D points for %d, from --depth-range for %d\n",
        options.out.string(), summary->images, summary->targets,
        summary->format == ColmapFormat::kBinary ? "binary" : "text", summary->model_dir.string(),
        summary->images_dir.string(), summary->undistorted, summary->depth_from_points,
        summary->depth_from_fallback);
    PrintRestored(summary->restored);
  }
  Finish(InTermsOfFlags(summary.status(),
                        {{"ImportColmapOptions.fallback_depth_range", "--depth-range"},
                         {"ImportColmapOptions.images_dir", "--images"}}));
}

constexpr char kColmapImportHelp[] =
    "COLMAP: a text (cameras.txt, images.txt, points3D.txt) or binary (cameras.bin, images.bin,\n"
    "points3D.bin; taken when both are there) model, in the folder given or in its sparse/0,\n"
    "sparse or 0; the images in --images or else the first of images/ in the folder, beside\n"
    "the model folder or beside its parent. SIMPLE_PINHOLE and PINHOLE cameras are taken as\n"
    "they are and their images copied byte for byte; SIMPLE_RADIAL, RADIAL and OPENCV cameras\n"
    "are undistorted with OpenCV onto a pinhole camera with the same focal length and\n"
    "principal point. Each image's depth range comes from the 3D points it observes (robust\n"
    "quantiles with a margin).";

constexpr char kDepthRangeHelp[] =
    "NEAR,FAR (scene units, along the optical axis) for images that observe no 3D point, or "
    "all images when there is no points3D file";

// The flags of `ibr scene import`, before they are mapped onto the options of
// the format's importer.
struct ImportFlags {
  std::filesystem::path source;
  std::filesystem::path out;
  std::string format = "auto";
  std::filesystem::path images;
  std::string name;
  std::string depth_range;
  std::string split = "none";
  std::string background = "white";
  bool force = false;
};

// "white", "black" or "R,G,B" (0..255 each).
absl::StatusOr<std::array<uint8_t, 3>> ParseBackground(const std::string& text) {
  if (text == "white") return std::array<uint8_t, 3>{255, 255, 255};
  if (text == "black") return std::array<uint8_t, 3>{0, 0, 0};
  std::vector<std::string> parts = absl::StrSplit(text, ',');
  std::array<uint8_t, 3> rgb;
  for (size_t k = 0; parts.size() == 3 && k < 3; ++k) {
    int value;
    if (!absl::SimpleAtoi(parts[k], &value) || value < 0 || value > 255) break;
    rgb[k] = static_cast<uint8_t>(value);
    if (k == 2) return rgb;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "--background '", text, "': expected white, black or R,G,B (0..255 each), e.g. 128,128,128"));
}

void RunImportNerf(const ImportFlags& flags) {
  ImportNerfOptions options;
  options.source = flags.source;
  options.out = flags.out;
  options.scene_name = flags.name;
  options.split = flags.split == "standard" ? DatasetSplit::kStandard : DatasetSplit::kNone;
  options.force = flags.force;
  if (!flags.images.empty()) {
    return Finish(absl::InvalidArgumentError(
        "--images: a NeRF scene's images are where each frame's file_path says"));
  }
  if (!flags.depth_range.empty()) {
    auto range = ParseDepthRange(flags.depth_range);
    if (!range.ok()) return Finish(range.status());
    options.depth_range = *range;
  }
  auto background = ParseBackground(flags.background);
  if (!background.ok()) return Finish(background.status());
  options.background = *background;
  auto summary = ImportNerf(options);
  if (summary.ok()) {
    std::cout << absl::StrFormat(
        "wrote %s: %d references, %d targets from the NeRF scene %s (%d files; %d RGBA images "
        "composited onto %s; depth range %.4g,%.4g from %s)\n",
        flags.out.string(), summary->references, summary->targets, flags.source.string(),
        summary->files.size(), summary->composited, flags.background, summary->depth_range.near,
        summary->depth_range.far,
        flags.depth_range.empty() ? summary->depth_range_from : "--depth-range");
    PrintRestored(summary->restored);
  }
  Finish(InTermsOfFlags(summary.status(), {{"ImportNerfOptions.depth_range", "--depth-range"},
                                           {"ImportNerfOptions.split", "--split"}}));
}

void RunImportLlff(const ImportFlags& flags) {
  ImportLlffOptions options;
  if (!flags.depth_range.empty()) {
    absl::StatusOr<DepthRange> range = ParseDepthRange(flags.depth_range);
    if (!range.ok()) return Finish(range.status());
    options.depth_range = *range;
  }
  options.source = flags.source;
  options.images_dir = flags.images;
  options.out = flags.out;
  options.scene_name = flags.name;
  options.split = flags.split == "standard" ? DatasetSplit::kStandard : DatasetSplit::kNone;
  options.force = flags.force;
  auto summary = ImportLlff(options);
  if (summary.ok()) {
    std::cout << absl::StrFormat(
        "wrote %s: %d references, %d targets from the LLFF scene %s (images from %s, %.4g "
        "times the poses' size)\n",
        flags.out.string(), summary->references, summary->targets, flags.source.string(),
        summary->images_dir.string(), summary->scale);
    PrintRestored(summary->restored);
  }
  Finish(InTermsOfFlags(summary.status(), {{"ImportLlffOptions.images_dir", "--images"}}));
}

void AddImport(CLI::App& scene) {
  auto flags = std::make_shared<ImportFlags>();
  CLI::App* cmd = scene.add_subcommand(
      "import",
      absl::StrCat(
          "Import a dataset folder as a scene, written to a temporary folder and renamed into\n"
          "place (a failed import writes nothing). The format is detected from what SOURCE\n"
          "holds (--format auto): LLFF when it has poses_bounds.npy, NeRF when it has\n"
          "transforms.json or transforms_train.json, else COLMAP.\n",
          kColmapImportHelp,
          "\nLLFF: poses_bounds.npy (N x 17 float64: a camera-to-world [down right backwards |\n"
          "centre | H W f] and near, far bounds per image, in image name order) with the\n"
          "images of --images or else the first of images/, images_4/, images_8/ (with\n"
          "--split standard images_8/ first: the protocol scores at an eighth of the size; the\n"
          "intrinsics scaled to the images' size); depth ranges from the bounds.\n"
          "NeRF: transforms.json, or transforms_train.json (+ _val) and transforms_test.json;\n"
          "camera_angle_x or fl_x/fl_y/cx/cy/w/h (global or per frame), OpenGL camera axes\n"
          "converted to ours, file_path with or without extension, RGBA composited onto\n"
          "--background; the depth range is --depth-range, else the file's near and far keys,\n"
          "else to the far corner of its aabb_scale box, else, where the cameras converge on\n"
          "one point (an object capture), 0.5 to 1.5 times its depth in the views.\n"
          "k1 k2 p1 p2 distortion is undistorted as for COLMAP's OPENCV model."));
  cmd->add_option("SOURCE", flags->source, "Dataset folder (for COLMAP: a model or workspace)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", flags->out, "Scene directory to write")->required();
  cmd->add_option("--format", flags->format, "Dataset format; auto detects it from SOURCE")
      ->check(CLI::IsMember({"auto", "colmap", "llff", "nerf"}))
      ->capture_default_str();
  cmd->add_option("--images", flags->images,
                  "Directory of the images (default: found in SOURCE by the format's layout)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--scene-name", flags->name, "Scene name (default: the name of OUT)");
  AddRenamedFlag(cmd, "--name", "--scene-name");
  cmd->add_option("--depth-range", flags->depth_range,
                  absl::StrCat("COLMAP: ", kDepthRangeHelp,
                               ". NeRF: every view's range instead of the one the file gives or "
                               "the cameras imply (e.g. 2,6 for the Blender scenes). LLFF: every "
                               "view's range instead of its bounds"));
  cmd->add_option("--split", flags->split,
                  "standard: hold out the format's customary test views as targets with ground "
                  "truth (OUT/targets/images, OUT/targets/sparse; LLFF and COLMAP: every 8th image "
                  "in name order from the first; NeRF: the test split); none: every view is a "
                  "reference")
      ->check(CLI::IsMember({"none", "standard"}))
      ->capture_default_str();
  cmd->add_option("--background", flags->background,
                  "NeRF: the colour RGBA images are composited onto: white, black or R,G,B")
      ->capture_default_str();
  cmd->add_flag("--force", flags->force, "Replace OUT if it exists");
  cmd->callback([flags] {
    DetectedDataset dataset{DatasetFormat::kColmap, flags->source};
    if (flags->format == "auto") {
      auto detected = DetectDataset(flags->source);
      if (!detected.ok()) return Finish(detected.status());
      dataset = *detected;
    } else if (flags->format != "colmap") {
      dataset.format = flags->format == "llff" ? DatasetFormat::kLlff : DatasetFormat::kNerf;
    }
    if (dataset.format != DatasetFormat::kNerf && flags->background != "white") {
      // Only NeRF scenes ship RGBA images; said, rather than ignored.
      return Finish(absl::InvalidArgumentError(
          "--background: only a NeRF scene's RGBA images are composited; this is a " +
          std::string(dataset.format == DatasetFormat::kLlff ? "LLFF" : "COLMAP") + " dataset"));
    }
    switch (dataset.format) {
      case DatasetFormat::kLlff:
        return RunImportLlff(*flags);
      case DatasetFormat::kNerf:
        return RunImportNerf(*flags);
      case DatasetFormat::kColmap:
        break;
    }
    ImportColmapOptions options;
    options.model_dir = flags->source;
    options.images_dir = flags->images;
    options.out = flags->out;
    options.scene_name = flags->name;
    options.split = flags->split == "standard" ? DatasetSplit::kStandard : DatasetSplit::kNone;
    options.force = flags->force;
    RunImportColmap(options, flags->depth_range);
  });
}

// `import-colmap --model DIR`: the COLMAP import under its first name.
void AddImportColmap(CLI::App& scene) {
  auto options = std::make_shared<ImportColmapOptions>();
  auto depth_range = std::make_shared<std::string>();
  CLI::App* cmd = scene.add_subcommand(
      "import-colmap", absl::StrCat("Import a COLMAP model as a scene (as `import --format "
                                    "colmap`).\n",
                                    kColmapImportHelp));
  cmd->add_option("--model", options->model_dir, "Directory of the COLMAP model, or a workspace")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--images", options->images_dir,
                  "Directory of the images, by name (default: found beside the model)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", options->out, "Scene directory to write")->required();
  cmd->add_option("--scene-name", options->scene_name, "Scene name (default: the name of OUT)");
  AddRenamedFlag(cmd, "--name", "--scene-name");
  cmd->add_option("--depth-range", *depth_range, kDepthRangeHelp);
  cmd->add_flag("--force", options->force, "Replace OUT if it exists");
  cmd->callback([options, depth_range] { RunImportColmap(*options, *depth_range); });
}

void AddExport(CLI::App& scene) {
  auto options = std::make_shared<ExportOptions>();
  auto format = std::make_shared<std::string>("colmap-bin");
  CLI::App* cmd = scene.add_subcommand(
      "export",
      "Write a scene in another tool's format, so that COLMAP, NeRF or 3DGS trainers work on\n"
      "the same scene. colmap-text, colmap-bin: OUT/sparse/0 (no 3D points), OUT/images and\n"
      "the depth maps in OUT/stereo/depth_maps (COLMAP's .geometric.bin).\n"
      "llff: OUT/poses_bounds.npy (bounds = the depth ranges) and OUT/images (needs fx = fy\n"
      "and the principal point at the centre). nerf: OUT/transforms_train.json (the\n"
      "references) and transforms_test.json (the scene's targets/, if any), images in\n"
      "OUT/train and OUT/test, the scene's depth range as near and far, the depth maps as\n"
      "nerfstudio's depth_file_path (OUT/depth, 16-bit millimetres). Every format also\n"
      "gets OUT/ibr/: what it cannot hold (per-image depth ranges, depth maps, masks, ids,\n"
      "the targets of colmap and llff), so that `ibr scene import OUT` gives back the same\n"
      "scene, scene id and all, while the dataset is unchanged; other tools ignore it.");
  cmd->add_option("SCENE", options->scene, "Scene directory")->required();
  cmd->add_option("--format", *format, "Format to write")
      ->check(CLI::IsMember({"colmap-text", "colmap-bin", "llff", "nerf"}))
      ->capture_default_str();
  cmd->add_option("--out", options->out, "Dataset folder to write")->required();
  cmd->add_flag("--force", options->force, "Replace OUT if it exists");
  cmd->callback([options, format] {
    options->format = *format == "colmap-text"  ? ExportFormat::kColmapText
                      : *format == "colmap-bin" ? ExportFormat::kColmapBinary
                      : *format == "llff"       ? ExportFormat::kLlff
                                                : ExportFormat::kNerf;
    auto summary = ExportScene(*options);
    if (summary.ok()) {
      std::cout << absl::StrFormat("wrote %s (%s): %d references, %d targets\n",
                                   options->out.string(), *format, summary->references,
                                   summary->targets);
    }
    Finish(summary.status());
  });
}

void AddInfo(CLI::App& scene) {
  auto dir = std::make_shared<std::string>();
  auto quick = std::make_shared<bool>(false);
  CLI::App* cmd = scene.add_subcommand(
      "info",
      "Print a summary of a scene: its id (`scene_id: <id>`), images, cameras, baselines and\n"
      "depth range. Verifies every image present (size, SHA-256, pixel size) unless --quick.");
  cmd->add_option("SCENE", *dir, "Scene directory (or a shard of one)")->required();
  cmd->add_flag("--quick", *quick, "Do not read the images, only check that they exist");
  cmd->callback([dir, quick] {
    LoadSceneOptions load;
    load.require_all_images = false;
    load.verify_images = !*quick;
    load.skip_unusable_images = true;  // listed as warnings: info never fails on one image
    auto scene = LoadScene(*dir, load);
    if (scene.ok()) PrintSceneInfo(*scene);
    Finish(scene.status());
  });
}

// One line per computed map on stdout; a warning on stderr for each sparse
// one, with its likely cause.
void PrintDepthSummaries(const std::vector<ReferenceDepthSummary>& maps) {
  if (maps.empty()) return;
  std::cout << "  id  dense  estimated  fused  completed  textured  reprojection  name\n";
  for (const ReferenceDepthSummary& m : maps) {
    std::cout << absl::StrFormat(
        "%4d  %4.0f%%  %8.0f%%  %4.0f%%  %8.0f%%  %7.0f%%  %s  %s\n", m.id.value(), 100 * m.dense,
        100 * m.estimated, 100 * m.fused, 100 * m.completed, 100 * m.textured,
        m.reprojection_px < 0 ? std::string("         -  ")
                              : absl::StrFormat("%9.2f px", m.reprojection_px),
        m.name);
  }
  int sparse = 0;
  for (const ReferenceDepthSummary& m : maps) {
    if (m.warning.empty()) continue;
    ++sparse;
    std::cerr << absl::StrFormat("ibr: warning: depth of image %d ('%s') is %.0f%% dense: %s\n",
                                 m.id.value(), m.name, 100 * m.dense, m.warning);
  }
  if (sparse > 0) {
    std::cerr << absl::StrFormat(
        "ibr: warning: %d of %d maps under %.0f%% dense; viewers guess the rest of those views\n",
        sparse, maps.size(), 100 * kMinDenseShare);
  }
}

void AddDepth(CLI::App& scene) {
  auto dir = std::make_shared<std::string>();
  auto options = std::make_shared<SceneDepthOptions>();
  auto estimator = std::make_shared<std::string>(
      options->depth.estimator == DepthEstimator::kPatchMatch ? "patchmatch" : "sweep");
  CLI::App* cmd = scene.add_subcommand(
      "depth",
      "Compute a depth map and a confidence map for every reference, from its own pixels\n"
      "against its best neighbours (--estimator: a reference-centric plane sweep with ZNCC and\n"
      "semi-global aggregation, or PatchMatch multi-view stereo; then multi-view consistency),\n"
      "then fill each map's holes from the depth other references agree on (fusion) and\n"
      "complete what is left along the image's edges (render/depth_fusion.h). Writes\n"
      "SCENE/depth/<image id>.png and lists each map in SCENE/scene.json (which changes the\n"
      "scene id). Only maps that are missing, corrupt or stale (their image, a neighbour's\n"
      "image or pose, or the options changed) are computed, unless --force. Deterministic.\n"
      "Viewers then warp these maps (render method `depth`) instead of searching depth.");
  cmd->add_option("SCENE", *dir, "Scene directory (the whole scene, not a shard)")->required();
  cmd->add_flag("--force", options->force, "Recompute every map");
  cmd->add_option("--jobs", options->jobs, "Threads (0: one per core)")->capture_default_str();
  cmd->add_option("--neighbours", options->depth.neighbours,
                  "Views each reference is matched against")
      ->capture_default_str();
  cmd->add_option("--estimator", *estimator,
                  "sweep: plane sweep and semi-global aggregation; patchmatch: slanted planes, "
                  "propagation, per-pixel view selection (docs/rendering.md compares them)")
      ->check(CLI::IsMember({"sweep", "patchmatch"}))
      ->capture_default_str();
  cmd->add_option("--max-size", options->max_size,
                  "Estimate on the images scaled to at most this many pixels along their longer "
                  "side, then bring the maps to full size: faster, coarser (0: full size)")
      ->capture_default_str();
  cmd->callback([dir, options, estimator] {
    options->depth.estimator =
        *estimator == "patchmatch" ? DepthEstimator::kPatchMatch : DepthEstimator::kSweep;
    Progress progress("depth");
    options->progress = [&](int done, int total) { progress.Update(done, total); };
    absl::StatusOr<SceneDepthReport> report = ComputeSceneDepth(*dir, *options);
    if (report.ok() && report->computed == 0 && report->no_depth.empty()) {
      std::cout << absl::StrFormat("%s: all %d depth maps up to date (--force recomputes them)\n",
                                   *dir, report->kept);
    } else if (report.ok()) {
      PrintDepthSummaries(report->maps);
      const int total = report->computed + report->kept;
      std::cout << absl::StrFormat(
          "%s: %d depth maps computed (%.2f s each, %.0f%% of pixels confident), %d up to "
          "date; %d bytes of maps in all (%.0f per reference)\n",
          *dir, report->computed, report->seconds_per_map, 100 * report->confident, report->kept,
          report->bytes, total > 0 ? static_cast<double>(report->bytes) / total : 0);
      if (!report->no_depth.empty()) {
        std::cout << absl::StrFormat(
            "%d references have no map: no neighbour with parallax (a pure rotation?); "
            "viewers search their depth\n",
            report->no_depth.size());
      }
    }
    Finish(InTermsOfFlags(report.status(), {{"SceneDepthOptions.depth: ", ""},
                                            {"SceneDepthOptions.jobs", "--jobs"},
                                            {"SceneDepthOptions.max_size", "--max-size"},
                                            {"ReferenceDepthOptions.neighbours", "--neighbours"}}));
  });
}

void AddShard(CLI::App& scene) {
  auto options = std::make_shared<ShardOptions>();
  CLI::App* cmd = scene.add_subcommand(
      "shard",
      "Split a scene over N peers: writes OUT/shard-0 ... OUT/shard-<N-1>, each a scene\n"
      "directory with the full manifest and its share of the images (with their depth maps),\n"
      "every image on R shards.");
  cmd->add_option("SCENE", options->scene, "Scene directory to split")->required();
  cmd->add_option("--peers", options->peers, "Number of shards")->capture_default_str();
  cmd->add_option("--replication", options->replication, "Shards holding each image")
      ->capture_default_str();
  cmd->add_option("--out", options->out, "Directory to write the shards into")->required();
  cmd->add_flag("--force", options->force, "Replace OUT if it exists");
  cmd->callback([options] {
    auto shards = WriteShards(*options);
    if (shards.ok()) {
      for (size_t k = 0; k < shards->size(); ++k) {
        std::cout << absl::StrFormat("shard-%d: %d images\n", k, (*shards)[k].size());
      }
    }
    Finish(InTermsOfFlags(shards.status(), {{"ShardOptions.peers", "--peers"},
                                            {"ShardOptions.replication", "--replication"}}));
  });
}

}  // namespace

void AddSceneCommands(CLI::App& app) {
  CLI::App* scene = app.add_subcommand(
      "scene",
      "Build, import, inspect, add depth to and split scenes (synth, import, import-colmap,\n"
      "export, info, depth, shard)");
  scene->require_subcommand(1);
  AddSynth(*scene);
  AddImport(*scene);
  AddImportColmap(*scene);
  AddExport(*scene);
  AddInfo(*scene);
  AddDepth(*scene);
  AddShard(*scene);
}

}  // namespace ibr
