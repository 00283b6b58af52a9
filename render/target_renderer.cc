#include "render/target_renderer.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "common/status.h"
#include "scene/io/depth_io.h"
#include "scene/io/image_io.h"

namespace ibr {

absl::StatusOr<ReferenceView> LoadReference(const Scene& scene, const ReferenceImage& image) {
  // The image and its depth map decode at once, one on each of two threads.
  absl::StatusOr<cv::Mat> bgr;
  absl::StatusOr<DepthMap> map = absl::NotFoundError("no depth map");
#pragma omp parallel sections num_threads(2)
  {
#pragma omp section
    bgr = LoadImage(scene, image);
#pragma omp section
    if (image.depth.has_value()) map = LoadDepthMap(scene, image);
  }
  IBR_RETURN_IF_ERROR(bgr.status());
  ReferenceView view(image.id, scene.manifest.CameraOf(image), *bgr);
  view.name = image.name;
  if (!image.depth.has_value()) return view;
  if (map.ok()) {
    view.depth = map->depth;
    view.confidence = map->confidence;
    view.provenance = map->provenance;
    DeriveMeshDepth(view);
  } else {
    LOG(WARNING) << map.status().message() << "; " << image.name
                 << " is used without it (its depth is searched)";
  }
  return view;
}

TargetRenderer::TargetRenderer(const Scene& scene, int depth_refs, int spare_refs, size_t kept)
    : scene_(scene),
      depth_refs_(depth_refs),
      spare_refs_(spare_refs),
      kept_(kept),
      focus_(std::sqrt(scene.manifest.depth_range.near * scene.manifest.depth_range.far)),
      all_depth_(!scene.present.empty() && scene.depth_present.size() == scene.present.size()) {
  for (ImageId id : scene.present) {
    present_.push_back(scene.manifest.FindImage(id));
    cameras_.push_back(scene.manifest.CameraOf(*present_.back()));
  }
}

absl::StatusOr<TargetRenderer::View> TargetRenderer::Render(const Camera& target,
                                                            RenderOptions options) {
  if (present_.empty()) {
    return absl::FailedPreconditionError(scene_.dir.string() + ": no images present");
  }
  const bool warp = all_depth_ && (options.method == RenderMethod::kDepth ||
                                   options.method == RenderMethod::kAuto);
  const int k = warp ? depth_refs_ + spare_refs_ : options.refs;
  std::vector<ReferenceView> refs;
  ++renders_;
  for (size_t index : SelectReferences(target, cameras_, k, focus_)) {
    if (unusable_.contains(index)) continue;
    auto it = decoded_.find(index);
    if (it == decoded_.end()) {
      absl::StatusOr<ReferenceView> view = LoadReference(scene_, *present_[index]);
      if (!view.ok()) {
        LOG(WARNING) << view.status().message() << "; image " << present_[index]->name
                     << " is not used";
        unusable_.insert(index);
        continue;
      }
      it = decoded_.emplace(index, Decoded{*std::move(view)}).first;
    }
    it->second.last_used = renders_;
    refs.push_back(it->second.view);  // shares the pixels
  }
  const size_t kept =
      kept_ > 0 ? kept_
                : 2 * static_cast<size_t>(std::max(depth_refs_ + spare_refs_, options.refs));
  while (decoded_.size() > kept) {
    decoded_.erase(std::min_element(
        decoded_.begin(), decoded_.end(),
        [](const auto& a, const auto& b) { return a.second.last_used < b.second.last_used; }));
  }
  if (refs.empty()) {
    return absl::FailedPreconditionError(
        "none of the references nearest the view could be loaded (see the warnings)");
  }
  if (warp) options.refs = depth_refs_;
  options.depth_range = TargetDepthRange(scene_.manifest.depth_range, target, refs);
  const auto start = std::chrono::steady_clock::now();
  IBR_ASSIGN_OR_RETURN(RenderResult result, RenderView(target, refs, options));
  View view{std::move(result), std::move(options), 0};
  view.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return view;
}

}  // namespace ibr
