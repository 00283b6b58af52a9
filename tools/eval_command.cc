#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/fs.h"
#include "common/stats.h"
#include "common/status.h"
#include "render/metrics.h"
#include "render/renderer.h"
#include "scene/io/colmap.h"
#include "scene/io/image_io.h"
#include "scene/io/synth.h"
#include "scene/manifest.h"
#include "scene/scene.h"
#include "tools/commands.h"
#include "common/progress.h"
#include "render/target_renderer.h"

namespace ibr {
namespace fs = std::filesystem;
namespace {

// Per-view PSNR is capped here before it is averaged, so that one view equal
// to its ground truth (PSNR +infinity) does not make the mean infinite.
constexpr double kPsnrCap = 100;

struct EvalOptions {
  fs::path scene;
  fs::path out;
  std::vector<std::string> methods = {"auto", "nearest"};
  int limit = 0;  // views per method; 0: all
  int depth_refs = 6;
  int spare_refs = 3;
  int refs = 3;
  bool save_images = false;
};

struct ViewScore {
  std::string view;
  std::string used;  // the method that rendered it (auto chooses per view)
  double psnr = 0, ssim = 0, ms = 0;
  double psnr_covered = 0, ssim_covered = 0, coverage = 0;
};

double Mean(const std::vector<ViewScore>& scores, double ViewScore::*field) {
  double sum = 0;
  for (const ViewScore& s : scores) sum += std::min(s.*field, kPsnrCap);
  return scores.empty() ? 0 : sum / scores.size();
}

// "depth" when every view of a method used depth, else "depth 12, epipolar 3".
std::string UsedSummary(const std::vector<ViewScore>& scores) {
  std::map<std::string, int> counts;
  for (const ViewScore& s : scores) ++counts[s.used];
  if (counts.size() == 1) return counts.begin()->first;
  std::string out;
  for (const auto& [name, n] : counts) absl::StrAppend(&out, out.empty() ? "" : ", ", name, " ", n);
  return out;
}

std::string EvalMarkdown(const Scene& scene, size_t views,
                         const std::vector<std::pair<std::string, std::vector<ViewScore>>>& rows) {
  std::string md = absl::StrFormat(
      "# ibr eval: %s\n\n"
      "Scene `%s` (%s), %d references, %d held-out views with ground truth.\n\n"
      "| method | used | views | PSNR (dB) | SSIM | median ms | PSNR covered (dB) | "
      "SSIM covered | coverage |\n"
      "|---|---|---|---|---|---|---|---|---|\n",
      scene.manifest.name, scene.manifest.name, scene.dir.string(), scene.present.size(), views);
  for (const auto& [method, scores] : rows) {
    std::vector<double> ms;
    for (const ViewScore& s : scores) ms.push_back(s.ms);
    absl::StrAppendFormat(
        &md, "| %s | %s | %d | %.2f | %.4f | %.1f | %.2f | %.4f | %.3f |\n", method,
        UsedSummary(scores), scores.size(), Mean(scores, &ViewScore::psnr),
        Mean(scores, &ViewScore::ssim), Median(ms), Mean(scores, &ViewScore::psnr_covered),
        Mean(scores, &ViewScore::ssim_covered), Mean(scores, &ViewScore::coverage));
  }
  for (const auto& [method, scores] : rows) {
    int capped = 0;
    for (const ViewScore& s : scores) capped += s.psnr >= kPsnrCap ? 1 : 0;
    if (capped > 0) {
      absl::StrAppendFormat(&md,
                            "\n%s: %d of %d views equal their ground truth (a target that "
                            "coincides with a reference), counted at %.0f dB.\n",
                            method, capped, scores.size(), kPsnrCap);
    }
  }
  absl::StrAppendFormat(
      &md,
      "\nConventions: PSNR over the whole image (every pixel, the three 8-bit channels, peak "
      "255), computed per view and averaged over the views (capped at %.0f dB per view), as "
      "papers report it; SSIM as Wang et al. (2004), 11x11 Gaussian window of sigma 1.5, per "
      "channel and averaged. *Covered*: the same over the pixels some reference sees, and "
      "coverage the share of those. ms: the rendering alone (references decoded), median "
      "over the views. *used*: the method that rendered the views (auto chooses per view: "
      "depth where the references ship depth maps, else the epipolar search).\n",
      kPsnrCap);
  return md;
}

absl::Status RunEval(const EvalOptions& o) {
  if (o.limit < 0) return absl::InvalidArgumentError("--limit: must be >= 0");
  if (o.depth_refs < 1 || o.spare_refs < 0 || o.refs < 1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--refs %d, --depth-refs %d, --spare-refs %d: need >= 1, >= 1, >= 0",
                        o.refs, o.depth_refs, o.spare_refs));
  }
  std::vector<std::pair<std::string, RenderMethod>> methods;
  for (const std::string& name : o.methods) {
    absl::StatusOr<RenderMethod> method = ParseRenderMethod(name);
    if (!method.ok()) return Annotate(method.status(), "--method");
    for (const auto& [seen, unused] : methods) {
      if (seen == name) return absl::InvalidArgumentError("--method " + name + ": given twice");
    }
    methods.emplace_back(name, *method);
  }
  LoadSceneOptions load;
  load.verify_images = false;  // the references used are read (and verified) when first used
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(o.scene, load));
  for (const std::string& warning : scene.warnings) std::cerr << "warning: " << warning << "\n";
  const fs::path targets_dir = o.scene / "targets";
  const fs::path model_dir = targets_dir / "sparse";
  if (!fs::is_directory(model_dir)) {
    return absl::FailedPreconditionError(absl::StrCat(
        model_dir.string(),
        ": no held-out targets (a COLMAP model of their poses, with their images in ",
        (targets_dir / "images").string(),
        "); `ibr scene synth` writes them, and `ibr scene import --split standard` holds out "
        "the format's customary test views"));
  }
  IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(model_dir));
  IBR_ASSIGN_OR_RETURN(auto targets, ColmapPinholeCameras(model));
  // A target's NAME becomes a path (its ground truth, its saved image).
  for (const auto& target : targets) {
    if (absl::Status s = ValidateImageName(target.first); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(model_dir.string(), ": target image NAME '",
                                                     target.first, "': ", s.message()));
    }
  }
  if (o.limit > 0 && targets.size() > static_cast<size_t>(o.limit)) targets.resize(o.limit);
  if (targets.empty()) return absl::FailedPreconditionError(model_dir.string() + ": no targets");
  if (scene.depth_present.size() < scene.present.size()) {
    std::cerr << "note: " << scene.present.size() - scene.depth_present.size() << " of "
              << scene.present.size()
              << " references have no depth map, so auto searches depth per view; `ibr scene "
                 "depth "
              << o.scene.string() << "` computes them\n";
  }

  // Ground truth, read and checked once for every method.
  std::vector<cv::Mat> truth;
  for (const auto& [name, camera] : targets) {
    const fs::path path = targets_dir / "images" / name;
    IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
    IBR_ASSIGN_OR_RETURN(cv::Mat image, DecodeImage(bytes, path.string()));
    if (image.cols != camera.intrinsics().width || image.rows != camera.intrinsics().height) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: %dx%d, but its camera in %s is %dx%d", path.string(), image.cols, image.rows,
          model_dir.string(), camera.intrinsics().width, camera.intrinsics().height));
    }
    truth.push_back(std::move(image));
  }

  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) return absl::PermissionDeniedError(o.out.string() + ": cannot create: " + ec.message());
  TargetRenderer renderer(scene, o.depth_refs, o.spare_refs);
  std::string csv = "scene,method,view,psnr,ssim,ms,psnr_covered,ssim_covered,coverage,used\n";
  std::vector<std::pair<std::string, std::vector<ViewScore>>> rows;
  Progress progress("eval");
  const int total = static_cast<int>(methods.size() * targets.size());
  int done = 0;
  for (const auto& [method_name, method] : methods) {
    std::vector<ViewScore> scores;
    for (size_t t = 0; t < targets.size(); ++t) {
      const auto& [name, camera] = targets[t];
      RenderOptions options;
      options.method = method;
      options.refs = o.refs;
      if (method == RenderMethod::kOracle) {
        const fs::path depth_path =
            targets_dir / "depth" / fs::path(name).replace_extension(".pfm");
        absl::StatusOr<cv::Mat> depth = ReadDepthMap(depth_path);
        if (!depth.ok()) {
          return Annotate(depth.status(),
                          "--method oracle needs the targets' true depth (targets/depth/)");
        }
        options.oracle_depth = *std::move(depth);
      }
      absl::StatusOr<TargetRenderer::View> view = renderer.Render(camera, std::move(options));
      if (!view.ok()) {
        return Annotate(view.status(), absl::StrCat("method ", method_name, ", view '", name, "'"));
      }
      const RenderResult& result = view->result;
      ViewScore score;
      score.view = name;
      score.used = RenderMethodName(result.method);
      score.ms = view->ms;
      score.psnr = Psnr(result.bgr, truth[t]);
      score.ssim = Ssim(result.bgr, truth[t]);
      score.psnr_covered = Psnr(result.bgr, truth[t], result.coverage);
      score.ssim_covered = Ssim(result.bgr, truth[t], result.coverage);
      score.coverage = Coverage(result.coverage);
      absl::StrAppendFormat(&csv, "%s,%s,%s,%.3f,%.4f,%.2f,%.3f,%.4f,%.4f,%s\n",
                            scene.manifest.name, method_name, name, score.psnr, score.ssim,
                            score.ms, score.psnr_covered, score.ssim_covered, score.coverage,
                            score.used);
      if (o.save_images) {
        const fs::path path = o.out / method_name / fs::path(name).replace_extension(".png");
        IBR_ASSIGN_OR_RETURN(std::string png, EncodeImage(result.bgr, ImageEncoding::kPng));
        fs::create_directories(path.parent_path(), ec);
        IBR_RETURN_IF_ERROR(WriteFileAtomic(path, png));
      }
      scores.push_back(std::move(score));
      progress.Update(++done, total);
    }
    rows.emplace_back(method_name, std::move(scores));
  }
  const std::string md = EvalMarkdown(scene, targets.size(), rows);
  IBR_RETURN_IF_ERROR(WriteFileAtomic(o.out / "eval.csv", csv));
  IBR_RETURN_IF_ERROR(WriteFileAtomic(o.out / "eval.md", md));
  std::cout << md << "\nwrote eval.csv and eval.md\n";
  return absl::OkStatus();
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Score the renderer the way papers do: render every held-out target of SCENE (its\n"
      "targets/sparse model, ground truth in targets/images/, as `ibr scene synth` and\n"
      "`ibr scene import --split standard` write them) with each --method, and write\n"
      "OUT/eval.csv (scene,method,view,psnr,ssim,ms,psnr_covered,ssim_covered,coverage,used)\n"
      "and OUT/eval.md (per method: mean PSNR and SSIM over the whole image, median ms, and\n"
      "the same over the covered pixels). Example:\n"
      "  ibr scene import DIR --split standard --out S && ibr scene depth S && ibr eval S");
  cmd->add_option("scene", o->scene, "Scene directory (with targets/)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", o->out, "Output directory (default: eval-<scene directory name>)");
  cmd->add_option("--method", o->methods,
                  "Methods to score, each once: auto|depth|epipolar|planesweep|nearest|"
                  "homography|oracle (oracle needs targets/depth/)")
      ->capture_default_str();
  cmd->add_option("--limit", o->limit, "Score only the first N targets (0: all)")
      ->capture_default_str();
  cmd->add_option("--refs", o->refs, "References per view (searched depth)")->capture_default_str();
  cmd->add_option("--depth-refs", o->depth_refs,
                  "References blended where every reference ships its depth map")
      ->capture_default_str();
  cmd->add_option("--spare-refs", o->spare_refs,
                  "With depth maps: references past --depth-refs that only fill holes")
      ->capture_default_str();
  cmd->add_flag("--save-images", o->save_images, "Also write OUT/<method>/<view>.png");
  auto force = std::make_shared<bool>(false);
  AddForceFlag(cmd, force.get());
  cmd->callback([o, force] {
    EvalOptions options = *o;
    if (options.out.empty()) {
      fs::path dir = fs::absolute(options.scene).lexically_normal();
      if (dir.filename().empty()) dir = dir.parent_path();  // "scene/"
      options.out = "eval-" + dir.filename().string();
    }
    Finish(WriteOutputDir(options.out, "eval", *force, [&](const fs::path& dir) {
      EvalOptions staged = options;
      staged.out = dir;
      return RunEval(staged);
    }));
  });
}

}  // namespace ibr
