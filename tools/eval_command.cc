#include <algorithm>
#include <cmath>
#include <filesystem>
#include <future>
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
#include "bench/report.h"
#include "common/fs.h"
#include "common/progress.h"
#include "common/stats.h"
#include "common/status.h"
#include "render/metrics.h"
#include "render/renderer.h"
#include "render/target_renderer.h"
#include "scene/image_header.h"
#include "scene/io/colmap.h"
#include "scene/io/ground_truth.h"
#include "scene/io/image_io.h"
#include "scene/manifest.h"
#include "scene/scene.h"
#include "tools/commands.h"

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
      "Scene `%s` (%s), %d references, %d held-out views with ground truth.\n\n",
      scene.manifest.name, scene.manifest.name, scene.dir.string(), scene.present.size(), views);
  Table table({"method", "used", "views", "PSNR (dB)", "SSIM", "median ms", "PSNR covered (dB)",
               "SSIM covered", "coverage"});
  for (const auto& [method, scores] : rows) {
    std::vector<double> ms;
    for (const ViewScore& s : scores) ms.push_back(s.ms);
    table.AddRow({method, UsedSummary(scores), absl::StrCat(scores.size()),
                  absl::StrFormat("%.2f", Mean(scores, &ViewScore::psnr)),
                  absl::StrFormat("%.4f", Mean(scores, &ViewScore::ssim)),
                  absl::StrFormat("%.1f", Median(ms)),
                  absl::StrFormat("%.2f", Mean(scores, &ViewScore::psnr_covered)),
                  absl::StrFormat("%.4f", Mean(scores, &ViewScore::ssim_covered)),
                  absl::StrFormat("%.3f", Mean(scores, &ViewScore::coverage))});
  }
  md += table.Markdown();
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

// The --method names, each once, with their methods.
absl::StatusOr<std::vector<std::pair<std::string, RenderMethod>>> ParseMethods(
    const std::vector<std::string>& names) {
  std::vector<std::pair<std::string, RenderMethod>> methods;
  for (const std::string& name : names) {
    absl::StatusOr<RenderMethod> method = ParseRenderMethod(name);
    if (!method.ok()) return Annotate(method.status(), "--method");
    for (const auto& [seen, unused] : methods) {
      if (seen == name) return absl::InvalidArgumentError("--method " + name + ": given twice");
    }
    methods.emplace_back(name, *method);
  }
  return methods;
}

// The held-out targets of a scene: their cameras (the first `limit`; 0: all);
// their ground truth in dir/images/, by name.
struct Targets {
  fs::path dir;  // SCENE/targets
  std::vector<std::pair<std::string, Camera>> cameras;
};

absl::StatusOr<Targets> LoadTargets(const fs::path& scene, int limit) {
  Targets targets;
  targets.dir = scene / "targets";
  const fs::path model_dir = targets.dir / "sparse";
  if (!fs::is_directory(model_dir)) {
    return absl::FailedPreconditionError(absl::StrCat(
        model_dir.string(),
        ": no held-out targets (a COLMAP model of their poses, with their images in ",
        (targets.dir / "images").string(),
        "); `ibr scene synth` writes them, and `ibr scene import --split standard` holds out "
        "the format's customary test views"));
  }
  IBR_ASSIGN_OR_RETURN(ColmapModel model, ReadColmapModel(model_dir));
  IBR_ASSIGN_OR_RETURN(targets.cameras, ColmapPinholeCameras(model));
  // A target's NAME becomes a path (its ground truth, its saved image).
  for (const auto& target : targets.cameras) {
    if (absl::Status s = ValidateImageName(target.first); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(model_dir.string(), ": target image NAME '",
                                                     target.first, "': ", s.message()));
    }
  }
  if (limit > 0 && targets.cameras.size() > static_cast<size_t>(limit)) {
    targets.cameras.resize(limit);
  }
  if (targets.cameras.empty()) {
    return absl::FailedPreconditionError(model_dir.string() + ": no targets");
  }
  return targets;
}

// Target `t`'s ground truth: read, its header checked against its camera
// (decoded only with `decode`, so that every target is checked before the
// first render without holding the images).
absl::StatusOr<cv::Mat> ReadTruth(const Targets& targets, size_t t, bool decode) {
  const auto& [name, camera] = targets.cameras[t];
  const fs::path path = targets.dir / "images" / name;
  IBR_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return Annotate(header.status(), path.string());
  if (header->width != camera.intrinsics().width || header->height != camera.intrinsics().height) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: %dx%d, but its camera in %s is %dx%d", path.string(), header->width, header->height,
        (targets.dir / "sparse").string(), camera.intrinsics().width, camera.intrinsics().height));
  }
  if (!decode) return cv::Mat();
  return DecodeImage(bytes, path.string());
}

// Target `t` rendered with `method` and scored against its ground truth;
// its image written to OUT/<method>/ with --save-images.
absl::StatusOr<ViewScore> ScoreView(const EvalOptions& o, TargetRenderer& renderer,
                                    const Targets& targets, size_t t, const cv::Mat& truth,
                                    const std::string& method_name, RenderMethod method) {
  const auto& [name, camera] = targets.cameras[t];
  RenderOptions options;
  options.method = method;
  options.refs = o.refs;
  if (method == RenderMethod::kOracle) {
    const fs::path depth_path = targets.dir / "depth" / fs::path(name).replace_extension(".pfm");
    absl::StatusOr<cv::Mat> depth = ReadGroundTruthDepth(depth_path);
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
  const ImageQuality quality = Score(result.bgr, truth, result.coverage);
  ViewScore score;
  score.view = name;
  score.used = RenderMethodName(result.method);
  score.ms = view->ms;
  score.psnr = quality.psnr;
  score.ssim = quality.ssim;
  score.psnr_covered = quality.psnr_covered;
  score.ssim_covered = quality.ssim_covered;
  score.coverage = quality.coverage;
  if (o.save_images) {
    const fs::path path = o.out / method_name / fs::path(name).replace_extension(".png");
    IBR_ASSIGN_OR_RETURN(std::string png,
                         EncodeImage(result.bgr, ImageEncoding::kPng, PngEffort::kFast));
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
    IBR_RETURN_IF_ERROR(WriteFileAtomic(path, png));
  }
  return score;
}

absl::Status RunEval(const EvalOptions& o) {
  if (o.limit < 0) return absl::InvalidArgumentError("--limit: must be >= 0");
  if (o.depth_refs < 1 || o.spare_refs < 0 || o.refs < 1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--refs %d, --depth-refs %d, --spare-refs %d: need >= 1, >= 1, >= 0",
                        o.refs, o.depth_refs, o.spare_refs));
  }
  IBR_ASSIGN_OR_RETURN(const auto methods, ParseMethods(o.methods));
  LoadSceneOptions load;
  load.verify_images = false;  // the references used are read (and verified) when first used
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(o.scene, load));
  for (const std::string& warning : scene.warnings) std::cerr << "warning: " << warning << "\n";
  IBR_ASSIGN_OR_RETURN(Targets targets, LoadTargets(o.scene, o.limit));
  if (scene.depth_present.size() < scene.present.size()) {
    std::cerr << "note: " << scene.present.size() - scene.depth_present.size() << " of "
              << scene.present.size()
              << " references have no depth map, so auto searches depth per view; `ibr scene "
                 "depth "
              << o.scene.string() << "` computes them\n";
  }
  for (size_t t = 0; t < targets.cameras.size(); ++t) {
    IBR_RETURN_IF_ERROR(ReadTruth(targets, t, /*decode=*/false).status());
  }
  for (const auto& [name, method] : methods) {
    if (method == RenderMethod::kOracle && !fs::is_directory(targets.dir / "depth")) {
      return absl::FailedPreconditionError(absl::StrCat(
          "--method oracle needs the targets' true depth in ", (targets.dir / "depth").string(),
          ", which only synthetic scenes have (`ibr scene synth`)"));
    }
  }
  IBR_RETURN_IF_ERROR(CreateDirectories(o.out));
  // Target by target, every method: each reference is decoded once for all
  // methods while the targets near it are rendered, each truth read once.
  TargetRenderer renderer(scene, o.depth_refs, o.spare_refs);
  std::vector<std::pair<std::string, std::vector<ViewScore>>> rows;
  for (const auto& [method_name, unused] : methods) rows.push_back({method_name, {}});
  Progress progress("eval");
  const int total = static_cast<int>(methods.size() * targets.cameras.size());
  int done = 0;
  // Each ground truth is read and decoded on a thread of its own while the
  // target before it renders.
  const auto read_truth = [&targets](size_t t) {
    return std::async(std::launch::async, [&targets, t] { return ReadTruth(targets, t, true); });
  };
  std::future<absl::StatusOr<cv::Mat>> next_truth = read_truth(0);
  for (size_t t = 0; t < targets.cameras.size(); ++t) {
    IBR_ASSIGN_OR_RETURN(const cv::Mat truth, next_truth.get());
    if (t + 1 < targets.cameras.size()) next_truth = read_truth(t + 1);
    for (size_t m = 0; m < methods.size(); ++m) {
      const auto& [method_name, method] = methods[m];
      IBR_ASSIGN_OR_RETURN(ViewScore score,
                           ScoreView(o, renderer, targets, t, truth, method_name, method));
      rows[m].second.push_back(std::move(score));
      progress.Update(++done, total);
    }
  }
  Table csv({"scene", "method", "view", "psnr", "ssim", "ms", "psnr_covered", "ssim_covered",
             "coverage", "used"});
  for (const auto& [method_name, scores] : rows) {
    for (const ViewScore& score : scores) {
      csv.AddRow({scene.manifest.name, method_name, score.view, absl::StrFormat("%.3f", score.psnr),
                  absl::StrFormat("%.4f", score.ssim), absl::StrFormat("%.2f", score.ms),
                  absl::StrFormat("%.3f", score.psnr_covered),
                  absl::StrFormat("%.4f", score.ssim_covered),
                  absl::StrFormat("%.4f", score.coverage), score.used});
    }
  }
  const std::string md = EvalMarkdown(scene, targets.cameras.size(), rows);
  IBR_RETURN_IF_ERROR(WriteReportFiles(o.out, {{"eval.csv", csv.Csv()}, {"eval.md", md}}));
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
