#include "render/scene_depth.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include <glog/logging.h>
#include <omp.h>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/sha256.h"
#include "common/status.h"
#include "render/foreground_mask.h"
#include "render/patch_match.h"
#include "scene/io/image_io.h"
#include "scene/scene.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

// Bumped whenever the estimate changes in a way that its options do not show,
// so that every map computed before goes stale.
constexpr int kMethodVersion = 2;

void AppendView(const SceneManifest& manifest, const ReferenceImage& image, std::string& out) {
  const Intrinsics& k = manifest.FindCamera(image.camera_id)->intrinsics;
  const Eigen::Quaterniond& q = image.cam_from_world.rotation;
  const Eigen::Vector3d& t = image.cam_from_world.translation;
  absl::StrAppendFormat(&out, "image %d %s %.17g %.17g %.17g %.17g %d %d ", image.id.value(),
                        image.sha256, k.fx, k.fy, k.cx, k.cy, k.width, k.height);
  absl::StrAppendFormat(&out, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", q.w(),
                        q.x(), q.y(), q.z(), t.x(), t.y(), t.z(), image.depth_range.near,
                        image.depth_range.far);
  if (image.mask.has_value()) absl::StrAppendFormat(&out, "mask %s\n", image.mask->sha256);
}

absl::StatusOr<DepthView> DepthViewOf(const Scene& scene, const ReferenceImage& image) {
  IBR_ASSIGN_OR_RETURN(cv::Mat bgr, LoadImage(scene, image));
  cv::Mat grey, grey_f;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey_f, CV_32F);
  return DepthView{scene.manifest.CameraOf(image), grey_f, image.depth_range};
}

// The size a view's map is computed at: its own, or scaled so that its
// longer side is `max_size` (never enlarged).
cv::Size WorkingSize(const Camera& camera, int max_size) {
  const int longer = std::max(camera.width(), camera.height());
  if (max_size <= 0 || longer <= max_size) return {camera.width(), camera.height()};
  const double s = static_cast<double>(max_size) / longer;
  return {std::max(1, static_cast<int>(std::lround(camera.width() * s))),
          std::max(1, static_cast<int>(std::lround(camera.height() * s)))};
}

DepthView ScaledView(const DepthView& view, cv::Size size) {
  if (size == view.grey.size()) return view;
  DepthView scaled{view.camera.Resized(size.width, size.height), {}, view.depth_range};
  cv::resize(view.grey, scaled.grey, size, 0, 0, cv::INTER_AREA);
  return scaled;
}

// `map` brought to `size`, each pixel from the nearest one.
void ResizeMap(ReferenceDepth& map, cv::Size size) {
  if (map.depth.empty() || map.depth.size() == size) return;
  for (cv::Mat* m : {&map.depth, &map.confidence, &map.provenance}) {
    if (!m->empty()) cv::resize(*m, *m, size, 0, 0, cv::INTER_NEAREST);
  }
}

// Share of `grey`'s pixels whose `window` x `window` grey std is at least
// `min_texture`, as the estimators require for a match.
double TexturedShare(const cv::Mat& grey, int window, double min_texture) {
  cv::Mat mean, mean_sq;
  cv::boxFilter(grey, mean, CV_32F, {window, window});
  cv::boxFilter(grey.mul(grey), mean_sq, CV_32F, {window, window});
  const cv::Mat variance = mean_sq - mean.mul(mean);
  return cv::countNonZero(variance >= min_texture * min_texture) /
         static_cast<double>(grey.total());
}

// What was shipped of `map` (ShippedDepthMap's), counted.
void CountShipped(const DepthMap& map, ReferenceDepthSummary& s) {
  const cv::Mat has = map.depth > 0;
  if (map.provenance.empty()) {
    s.dense = s.estimated = cv::countNonZero(has) / static_cast<double>(map.depth.total());
    return;
  }
  // Known background (a mask's) is not a surface to give depth to.
  const double total = std::max<double>(
      1, static_cast<double>(map.depth.total()) -
             cv::countNonZero(map.provenance == static_cast<uchar>(DepthProvenance::kNoSurface)));
  s.dense = cv::countNonZero(has) / total;
  auto share = [&](DepthProvenance p) {
    return cv::countNonZero(has & (map.provenance == static_cast<uchar>(p))) / total;
  };
  s.estimated = share(DepthProvenance::kEstimated);
  s.fused = share(DepthProvenance::kFused);
  s.completed = share(DepthProvenance::kCompleted);
}

}  // namespace

DepthMap ShippedDepthMap(const ReferenceDepth& map, const DepthRange& range) {
  if (map.depth.empty()) return {};
  // Only confident depth: nothing downstream trusts the rest, and the file is
  // then mostly what the surfaces need (a plain background compresses to
  // nothing).
  DepthMap confident{map.depth.clone(), map.confidence, map.provenance};
  confident.depth.setTo(0.0f, map.confidence <= 0);
  return QuantiseDepthMap(confident, range);
}

std::string SparseDepthCause(const ReferenceDepthSummary& s) {
  if (s.neighbours < 2) {
    return absl::StrFormat(
        "only %d neighbour%s that see%s it with parallax: add views around it, or raise "
        "--neighbours",
        s.neighbours, s.neighbours == 1 ? "" : "s", s.neighbours == 1 ? "s" : "");
  }
  if (s.reprojection_px > 1.5) {
    return absl::StrFormat(
        "calibration: its depth and its neighbours' disagree by %.1f px (median "
        "forward-backward reprojection error); check the poses and intrinsics",
        s.reprojection_px);
  }
  if (s.textured < 0.6) {
    return absl::StrFormat(
        "little texture: %.0f%% of its pixels have none to match (plain walls, sky, a uniform "
        "background)",
        100 * (1 - s.textured));
  }
  if (s.reprojection_px < 0) return "its neighbours see little of what it sees";
  return "its neighbours disagree with it (occlusions, reflections, moving objects or "
         "changes of exposure)";
}

std::string SceneDepthInputs(const SceneManifest& manifest, int index,
                             const std::vector<int>& neighbours, const SceneDepthOptions& options) {
  const ReferenceDepthOptions& o = options.depth;
  const DepthFusionOptions& f = options.fusion;
  std::string text = absl::StrFormat(
      "ibr reference depth v%d\nneighbours %d best_of %d planes %d-%d step %.17g window %d "
      "texture %.17g zncc %.17g p1 %.17g p2 %.17g consistency %.17g %.17g %d coarse %d "
      "refine %d max_size %d\n",
      kMethodVersion, o.neighbours, o.best_of, o.min_planes, o.max_planes, o.plane_step_px,
      o.window, o.min_texture, o.min_zncc, o.p1, o.p2, o.consistency_depth, o.consistency_px,
      o.min_consistent, o.coarse_levels, o.refine_steps, options.max_size);
  if (o.estimator == DepthEstimator::kPatchMatch) {
    const PatchMatchOptions& p = o.patch_match;
    absl::StrAppendFormat(
        &text,
        "patchmatch neighbours %d window %d step %d sigma %.17g %.17g scales %d iterations %d "
        "%d pixels %d reach %d cost %.17g %.17g texture %.17g max %.17g geometric %d %.17g "
        "%.17g consistency %.17g %.17g %.17g %d seed %u\n",
        p.max_neighbours, p.window, p.window_step, p.sigma_spatial, p.sigma_grey, p.scales,
        p.coarse_iterations, p.fine_iterations, p.max_iterated_pixels, p.far_reach, p.good_cost,
        p.bad_cost, p.min_texture, p.max_cost, p.geometric_iterations, p.geometric_weight,
        p.max_geometric_px, p.consistency_depth, p.consistency_px, p.error_factor, p.min_consistent,
        p.seed);
  }
  absl::StrAppendFormat(
      &text,
      "fusion %d maps %d support %d depth %.17g confidence %.17g edge %.17g plane %d %.17g "
      "%.17g complete %d\n",
      f.fuse, f.fusion_maps, f.min_fused_support, f.fusion_depth, f.fused_confidence,
      f.edge_gradient, f.min_plane_support, f.plane_tolerance, f.completed_confidence, f.complete);
  AppendView(manifest, manifest.images[index], text);
  for (int n : neighbours) AppendView(manifest, manifest.images[n], text);
  return Sha256Hex(text);
}

absl::StatusOr<SceneDepthReport> ComputeSceneDepth(const fs::path& dir,
                                                   const SceneDepthOptions& options) {
  IBR_RETURN_IF_ERROR(Annotate(options.depth.Validate(), "SceneDepthOptions.depth"));
  IBR_RETURN_IF_ERROR(Annotate(options.fusion.Validate(), "SceneDepthOptions.fusion"));
  if (options.jobs < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("SceneDepthOptions.jobs: ", options.jobs, ": must be >= 0 (0: every core)"));
  }
  if (options.max_size < 0 || (options.max_size > 0 && options.max_size < 32)) {
    return absl::InvalidArgumentError(absl::StrCat("SceneDepthOptions.max_size: ", options.max_size,
                                                   ": must be 0 (full size) or >= 32"));
  }
  IBR_ASSIGN_OR_RETURN(Scene scene, LoadScene(dir));
  for (const std::string& warning : scene.warnings) LOG(WARNING) << warning;
  SceneManifest& manifest = scene.manifest;
  const int n = static_cast<int>(manifest.images.size());

  std::vector<DepthView> views;
  for (const ReferenceImage& image : manifest.images) {
    IBR_ASSIGN_OR_RETURN(DepthView view, DepthViewOf(scene, image));
    views.push_back(ScaledView(view, WorkingSize(view.camera, options.max_size)));
  }
  // A mask counts where it is used: one listed but unusable leaves the map
  // stale, to be recomputed once the mask is back.
  std::vector<cv::Mat> masks = LoadForegroundMasks(scene);
  SceneManifest digested = manifest;
  for (int i = 0; i < n; ++i) {
    if (masks[i].empty()) {
      digested.images[i].mask.reset();
    } else if (masks[i].size() != views[i].grey.size()) {  // --max-size
      cv::resize(masks[i], masks[i], views[i].grey.size(), 0, 0, cv::INTER_NEAREST);
    }
  }
  std::vector<std::vector<int>> neighbours(n);
  std::vector<std::string> inputs(n);
  std::vector<int> stale;
  for (int i = 0; i < n; ++i) {
    neighbours[i] = SelectDepthNeighbours(views, i, options.depth.neighbours);
    inputs[i] = SceneDepthInputs(digested, i, neighbours[i], options);
    const ReferenceImage& image = manifest.images[i];
    const bool current = image.depth.has_value() && image.depth->inputs_sha256 == inputs[i] &&
                         scene.HasDepth(image.id);
    if (options.force || !current) stale.push_back(i);
  }

  SceneDepthReport report;
  report.kept = n - static_cast<int>(stale.size());
  const int saved_threads = omp_get_max_threads();
  if (options.jobs > 0) omp_set_num_threads(options.jobs);
  const auto start = std::chrono::steady_clock::now();
  std::vector<ReferenceDepth> maps(n);
  std::set<int> computed;
  absl::Status failure;
  for (size_t s = 0; s < stale.size(); ++s) {
    const int i = stale[s];
    absl::StatusOr<ReferenceDepth> map =
        EstimateReferenceDepth(views, i, neighbours[i], options.depth);
    if (map.ok()) {
      maps[i] = *std::move(map);
      ApplyForegroundMask(masks[i], maps[i]);  // before anything reads it
      computed.insert(i);
    } else if (neighbours[i].empty()) {
      report.no_depth.push_back(manifest.images[i].id);  // e.g. a pure rotation
    } else {
      failure = Annotate(map.status(), ManifestImageLabel(i, manifest.images[i]));
      break;
    }
    if (options.progress) options.progress(static_cast<int>(s) + 1, static_cast<int>(stale.size()));
  }
  if (!failure.ok()) omp_set_num_threads(saved_threads);
  IBR_RETURN_IF_ERROR(failure);
  // The consistency check and the fusion of a new map look at its
  // neighbours' maps: new ones as estimated, kept ones as they were
  // estimated (their shipped estimated depth, not what they fused or
  // completed, as in a run that computes them all), and neither step
  // changes a kept map.
  std::map<int, ReferenceDepth> kept_maps;
  for (int i : computed) {
    for (int j : neighbours[i]) {
      if (!maps[j].depth.empty() || !scene.HasDepth(manifest.images[j].id)) continue;
      absl::StatusOr<DepthMap> kept = LoadDepthMap(scene, manifest.images[j]);
      if (!kept.ok()) continue;  // checked at load, so only a file changed since
      ReferenceDepth& map = maps[j];
      map.depth = kept->depth;
      map.confidence = kept->confidence;
      if (!kept->provenance.empty()) {
        const cv::Mat filled = kept->provenance != static_cast<uchar>(DepthProvenance::kEstimated);
        map.depth.setTo(0.0f, filled);
        map.confidence.setTo(0.0f, filled);
      }
      map.neighbours = neighbours[j];
      ResizeMap(map, views[j].grey.size());
      kept_maps[j] = {map.depth.clone(), map.confidence.clone(), {}, map.neighbours, 0};
    }
  }
  ApplyGeometricConsistency(views, maps, options.depth);
  for (auto& [j, map] : kept_maps) maps[j] = std::move(map);
  // PatchMatch's refinement makes its maps anew: the background is the
  // mask's again.
  for (int i : computed) ApplyForegroundMask(masks[i], maps[i]);
  std::vector<double> reprojection(n, -1);
  for (int i : computed) {
    std::vector<double> errors;
    for (int j : neighbours[i]) {
      if (auto e = MedianReprojectionError(views, maps, i, j)) errors.push_back(*e);
    }
    if (errors.empty()) continue;
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    reprojection[i] = errors[errors.size() / 2];
  }
  FuseAndCompleteDepthMaps(views, maps, options.fusion);
  omp_set_num_threads(saved_threads);

  const fs::path depth_dir = dir / kDepthDirName;
  double confident = 0, pixels = 0;
  for (int i : stale) {
    ReferenceImage& image = manifest.images[i];
    if (!computed.contains(i)) {
      image.depth.reset();
      continue;
    }
    ResizeMap(maps[i], {manifest.CameraOf(image).width(), manifest.CameraOf(image).height()});
    const DepthMap map = ShippedDepthMap(maps[i], image.depth_range);
    IBR_RETURN_IF_ERROR(WriteDepthMap(depth_dir, map, inputs[i], image));
    ReferenceDepthSummary& summary = report.maps.emplace_back();
    summary.id = image.id;
    summary.name = image.name;
    summary.neighbours = static_cast<int>(maps[i].neighbours.size());
    summary.reprojection_px = reprojection[i];
    summary.textured =
        TexturedShare(views[i].grey, options.depth.window, options.depth.min_texture);
    CountShipped(map, summary);
    if (summary.dense < kMinDenseShare) summary.warning = SparseDepthCause(summary);
    confident += cv::countNonZero(map.confidence > 0);
    pixels += static_cast<double>(map.confidence.total());
    ++report.computed;
  }
  for (const ReferenceImage& image : manifest.images) {
    if (image.depth.has_value()) report.bytes += image.depth->byte_size;
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (report.computed > 0) report.seconds_per_map = seconds / report.computed;
  report.confident = pixels > 0 ? confident / pixels : 0;
  if (!stale.empty()) IBR_RETURN_IF_ERROR(WriteManifest(dir, manifest));
  return report;
}

}  // namespace ibr
