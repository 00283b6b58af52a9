#include "render/renderer.h"

#include <glog/logging.h>

#include <algorithm>
#include <cstddef>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/status.h"
#include "render/blend.h"
#include "render/depth_warp.h"
#include "render/epipolar.h"
#include "render/internal/epipolar_mesh.h"
#include "render/internal/plane_sweep.h"
#include "render/internal/reference_choice.h"
#include "render/known_background.h"
#include "scene/ranking.h"

namespace ibr {
namespace {

// The largest image motion, in target pixels, that depth can cause between
// the target and a reference over the depth range: below half a pixel, depth
// does not matter and the homography is exact enough.
double MaxParallax(const Camera& target, const Camera& reference, const DepthRange& range) {
  const double baseline = (target.Center() - reference.Center()).norm();
  const double f = std::max(target.intrinsics().fx, target.intrinsics().fy);
  return f * baseline * (1.0 / range.near - 1.0 / range.far);
}

bool SamePose(const Camera& a, const Camera& b) {
  const double scale = std::max({1.0, a.Center().norm(), b.Center().norm()});
  return (a.Center() - b.Center()).norm() <= 1e-9 * scale &&
         a.cam_from_world().rotation.angularDistance(b.cam_from_world().rotation) <= 1e-9 &&
         a.intrinsics() == b.intrinsics();
}

// A reference in messages, in the user's terms: its image's file name.
std::string NameOf(const ReferenceView& ref) {
  return ref.name.empty() ? absl::StrCat("reference ", ref.id.value())
                          : absl::StrCat("reference ", ref.name);
}

// What RenderView needs of its inputs beyond RenderOptions::Validate: the
// references, and the oracle's depth against the target.
absl::Status CheckInputs(const Camera& target, const std::vector<ReferenceView>& refs,
                         const RenderOptions& options) {
  if (refs.empty()) return absl::InvalidArgumentError("render: no reference images");
  for (const ReferenceView& ref : refs) {
    if (ref.bgr.type() != CV_8UC3 || ref.bgr.cols != ref.camera.width() ||
        ref.bgr.rows != ref.camera.height()) {
      return absl::InvalidArgumentError(
          absl::StrCat("render: ", NameOf(ref), " is not a CV_8UC3 image of its camera's size"));
    }
  }
  if (refs.size() < 2 &&
      (options.method == RenderMethod::kEpipolar || options.method == RenderMethod::kPlaneSweep)) {
    return absl::InvalidArgumentError(
        absl::StrCat("render: ", RenderMethodName(options.method),
                     " compares references and needs at least 2 (got 1)"));
  }
  for (const ReferenceView& ref : refs) {
    auto fits = [&](const cv::Mat& m) {
      return m.empty() || (m.type() == CV_32FC1 && m.size() == ref.bgr.size());
    };
    if (!fits(ref.depth) || !fits(ref.confidence) || !fits(ref.mesh_depth)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "render: ", NameOf(ref),
          "'s depth map, confidence or mesh depth is not a CV_32FC1 image of its size"));
    }
  }
  if (options.method == RenderMethod::kDepth &&
      std::none_of(refs.begin(), refs.end(),
                   [](const ReferenceView& ref) { return !ref.depth.empty(); })) {
    return absl::FailedPreconditionError(
        "render: depth warps the references' depth maps, and none of these references has one "
        "(compute them with `ibr scene depth`, or use another method)");
  }
  const cv::Mat& oracle = options.oracle_depth;
  if (options.method == RenderMethod::kOracle &&
      (oracle.cols != target.width() || oracle.rows != target.height())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("RenderOptions.oracle_depth: must be the target's size, %dx%d (got %dx%d)",
                        target.width(), target.height(), oracle.cols, oracle.rows));
  }
  return absl::OkStatus();
}

// A reference at the target's pose: auto returns it as it is.
const ReferenceView* CoincidentReference(const Camera& target,
                                         const std::vector<ReferenceView>& refs) {
  for (const ReferenceView& ref : refs) {
    if (SamePose(target, ref.camera)) return &ref;
  }
  return nullptr;
}

RenderResult AsItIs(const ReferenceView& ref) {
  RenderResult result;
  result.bgr = ref.bgr.clone();
  result.coverage = cv::Mat(ref.bgr.size(), CV_8UC1, cv::Scalar(255));
  result.method = RenderMethod::kNearest;
  result.reason = absl::StrCat("target coincides with ", NameOf(ref));
  return result;
}

// The method that renders a view and why.
struct MethodChoice {
  RenderMethod method = RenderMethod::kAuto;
  std::string reason;  // why auto chose it, or the method's name
  // The homography's plane: fronto-parallel at PlaneDepth, unless auto found
  // the scene's.
  InverseDepthPlane plane;
};

// The method auto takes for a view without a coincident reference, skipping
// what the view does not need, cheapest test first.
MethodChoice ChooseAutomatically(const Camera& target, const std::vector<ReferenceView>& refs,
                                 const RenderOptions& options, const InverseDepthPlane& fronto) {
  double parallax = 0;
  bool pure_rotation = true;
  for (const ReferenceView& ref : refs) {
    parallax = std::max(parallax, MaxParallax(target, ref.camera, options.depth_range));
    pure_rotation = pure_rotation && EpipolarGeometry(target, ref.camera).centres_coincide();
  }
  if (pure_rotation) {
    return {RenderMethod::kHomography,
            "all centres coincide (pure rotation): the homography is exact", fronto};
  }
  if (std::all_of(refs.begin(), refs.end(),
                  [](const ReferenceView& ref) { return !ref.depth.empty(); })) {
    return {RenderMethod::kDepth, "every reference ships its depth map: warped, no search", fronto};
  }
  if (refs.size() < 2) {
    return {RenderMethod::kHomography,
            "one reference: nothing to compare depths with, the plane proxy", fronto};
  }
  if (parallax < 0.5) {
    return {RenderMethod::kHomography,
            absl::StrFormat("depth moves pixels by at most %.2f px over the depth range: the "
                            "homography is exact to half a pixel",
                            parallax),
            fronto};
  }
  double residual = 0;
  if (auto fit = ProbeScenePlane(target, refs, options, &residual)) {
    return {
        RenderMethod::kHomography,
        absl::StrFormat("the view shows one plane (90%% of the probes within %.2f px of it): its "
                        "homography",
                        residual),
        *fit};
  }
  return {RenderMethod::kEpipolar,
          absl::StrFormat("parallax up to %.0f px: depth search", parallax), fronto};
}

// options.method, or for kAuto what it chooses.
MethodChoice ChooseMethod(const Camera& target, const std::vector<ReferenceView>& refs,
                          const RenderOptions& options) {
  const InverseDepthPlane fronto{0, 0, 1.0 / PlaneDepth(options)};
  if (options.method == RenderMethod::kAuto) {
    return ChooseAutomatically(target, refs, options, fronto);
  }
  return {options.method, RenderMethodName(options.method), fronto};
}

// The movie map: the best-aligned reference, resampled to the target's size.
void NearestReference(const Camera& target, const std::vector<ReferenceView>& refs,
                      const RenderOptions& options, cv::Mat* bgr, cv::Mat* coverage) {
  const cv::Size size(target.width(), target.height());
  const size_t best = BestAligned(target, refs, PlaneDepth(options));
  cv::resize(refs[best].bgr, *bgr, size, 0, 0, cv::INTER_AREA);
  *coverage = cv::Mat(size, CV_8UC1, cv::Scalar(255));
}

// The meshes the depth method draws, in two passes: of the surfaces the
// references saw, then of those they completed too (only for references
// that have completed pixels).
struct DepthMeshes {
  std::vector<DepthMapView> seen, completed;
};

// Adds the meshes of `refs` (those with a depth map, in order), derived here
// once for those loaded without them.
void AddMeshes(const std::vector<ReferenceView>& refs, DepthMeshes& meshes) {
  for (const ReferenceView& ref : refs) {
    if (ref.depth.empty()) continue;
    cv::Mat mesh = ref.mesh_depth, seen = ref.seen_mesh_depth;
    if (mesh.empty()) {
      ReferenceView derived = ref;
      DeriveMeshDepth(derived);
      mesh = derived.mesh_depth;
      seen = derived.seen_mesh_depth;
    }
    if (seen.empty()) {
      meshes.seen.push_back({ref.camera, mesh, {}});
    } else {
      meshes.seen.push_back({ref.camera, seen, {}});
      meshes.completed.push_back({ref.camera, mesh, {}});
    }
  }
}

// kDepth: the references' depth maps rasterised into the target, the best
// aligned one's first (the surface the target sees is in front in it too,
// but where its map is wrong), the next used ones' into what it leaves, the
// spare references' into what those leave: first the surfaces they saw, then
// into what is still open those they completed (counted in `filled`); then
// what is still open and the references show to meet no surface is known
// background (`background`: seen, not filled, and left at depth 0); the rest
// takes the far side of what surrounds a hole, else the far end of the depth
// range (counted as filled), so that no other pixel is left without depth.
// Rasterising each map only into the holes of the ones before skips most of
// their triangles, where z-buffering every used map whole would draw them all;
// the maps after the first fill those holes from a mesh of every other pixel
// (DepthWarpOptions::later_stride; what it costs in quality, docs/rendering.md).
cv::Mat DepthAtViewSize(const Camera& target, const std::vector<ReferenceView>& refs,
                        const DepthMeshes& meshes, const RenderOptions& options, double* filled,
                        std::optional<KnownBackground>* background) {
  cv::Mat depth = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  DepthWarpOptions warp;
  warp.later_stride = 2;
  if (!meshes.seen.empty()) RasteriseInTurn(target, meshes.seen, warp, depth);
  *filled = 1.0 - cv::countNonZero(depth) / static_cast<double>(depth.total());
  if (!meshes.completed.empty()) RasteriseInTurn(target, meshes.completed, warp, depth);
  *background = FindKnownBackground(target, refs, depth, options.depth_range);
  FillDepthHoles(depth, static_cast<float>(options.depth_range.far));
  if (background->has_value()) {
    *filled -= (*background)->pixels / static_cast<double>(depth.total());
    depth.setTo(0.0f, (*background)->mask);
  }
  return depth;
}

// DepthAtViewSize at 1 / RenderOptions::depth_scale of the view's size
// (where that leaves 160 x 120 pixels), each pixel taking its cell's depth.
cv::Mat DepthFromReferenceMaps(const Camera& target, const std::vector<ReferenceView>& refs,
                               const RenderOptions& options, double* filled,
                               std::optional<KnownBackground>* background) {
  const auto [used, spare] = SplitForDepth(refs, options);
  DepthMeshes meshes;
  AddMeshes(used, meshes);
  AddMeshes(spare, meshes);
  const Intrinsics& k = target.intrinsics();
  const int w = k.width / options.depth_scale, h = k.height / options.depth_scale;
  if (options.depth_scale == 1 || w < 160 || h < 120) {
    return DepthAtViewSize(target, refs, meshes, options, filled, background);
  }
  const cv::Mat depth =
      DepthAtViewSize(target.Resized(w, h), refs, meshes, options, filled, background);
  const cv::Size size(k.width, k.height);
  cv::Mat full;
  cv::resize(depth, full, size, 0, 0, cv::INTER_NEAREST);
  if (background->has_value()) {
    cv::Mat mask;
    cv::resize((*background)->mask, mask, size, 0, 0, cv::INTER_NEAREST);
    (*background)->mask = mask;
    (*background)->pixels = cv::countNonZero(mask);
  }
  return full;
}

// The per-pixel depth of the chosen method, which is not kNearest.
cv::Mat TargetDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                    const RenderOptions& options, const MethodChoice& choice,
                    RenderResult::MeshStats* mesh, double* filled,
                    std::optional<KnownBackground>* background) {
  if (choice.method == RenderMethod::kHomography) {
    return PlaneDepthMap(choice.plane, target.width(), target.height());
  }
  if (choice.method == RenderMethod::kOracle) return options.oracle_depth;
  if (choice.method == RenderMethod::kDepth) {
    return DepthFromReferenceMaps(target, refs, options, filled, background);
  }
  if (choice.method == RenderMethod::kEpipolar) {
    return EpipolarMeshDepth(target, refs, options, mesh);
  }
  CHECK(choice.method == RenderMethod::kPlaneSweep)
      << "no depth for " << RenderMethodName(choice.method);
  return PlaneSweepDepth(target, refs, options);
}

}  // namespace

std::vector<size_t> SelectReferences(const Camera& target, const std::vector<Camera>& cameras,
                                     int k, double focus_depth) {
  const Viewpoint view = ViewOf(target, focus_depth);
  std::vector<size_t> order(cameras.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> angular, facing, distance;
  for (const Camera& camera : cameras) {
    const Viewpoint reference = ViewOf(camera, focus_depth);
    angular.push_back(AngularWeight(view, {reference.position, reference.forward}));
    // Ties (references sharing the target's centre see the focus point along
    // the same ray) go to the one facing the same way, then the nearest.
    facing.push_back(reference.forward.dot(view.forward));
    distance.push_back((camera.Center() - view.position).norm());
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (angular[a] != angular[b]) return angular[a] > angular[b];
    if (facing[a] != facing[b]) return facing[a] > facing[b];
    return distance[a] < distance[b];
  });
  order.resize(std::min<size_t>(order.size(), static_cast<size_t>(std::max(k, 1))));
  return order;
}

DepthRange TargetDepthRange(const DepthRange& scene, const Camera& target,
                            const std::vector<ReferenceView>& refs) {
  double offset = 0;
  for (const ReferenceView& ref : refs) {
    offset = std::max(offset, (ref.camera.Center() - target.Center()).norm());
  }
  return {std::max(0.5 * scene.near, scene.near - offset), scene.far + offset};
}

absl::StatusOr<RenderResult> RenderView(const Camera& target,
                                        const std::vector<ReferenceView>& refs,
                                        const RenderOptions& options) {
  IBR_RETURN_IF_ERROR(options.Validate());
  IBR_RETURN_IF_ERROR(CheckInputs(target, refs, options));
  if (options.method == RenderMethod::kAuto) {
    if (const ReferenceView* same = CoincidentReference(target, refs)) return AsItIs(*same);
  }
  MethodChoice choice = ChooseMethod(target, refs, options);
  RenderResult result;
  result.method = choice.method;
  result.reason = std::move(choice.reason);
  if (choice.method == RenderMethod::kNearest) {
    NearestReference(target, refs, options, &result.bgr, &result.coverage);
  } else {
    std::optional<KnownBackground> background;
    result.depth =
        TargetDepth(target, refs, options, choice, &result.mesh, &result.filled, &background);
    if (background.has_value()) result.background = background->mask;
    // The oracle given more references than it blends does as kDepth does
    // with them: the floor of that same blend, with the true depth.
    if (choice.method == RenderMethod::kDepth ||
        (choice.method == RenderMethod::kOracle &&
         refs.size() > static_cast<size_t>(options.refs))) {
      BlendReferenceDepth(target, refs, result.depth, options, &result.bgr, &result.coverage,
                          background.has_value() ? &*background : nullptr);
    } else {
      BlendWithDepth(target, refs, result.depth, options, &result.bgr, &result.coverage);
    }
  }
  if (cv::countNonZero(result.coverage) == 0) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "render: no reference sees any part of the target view (%d references tried)",
        refs.size()));
  }
  return result;
}

}  // namespace ibr
