#ifndef IBR_RENDER_TARGET_RENDERER_H_
#define IBR_RENDER_TARGET_RENDERER_H_

#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "absl/status/statusor.h"
#include "render/renderer.h"
#include "scene/scene.h"

namespace ibr {

// Renders novel views offline from a local scene, the way `ibr render` and
// `ibr eval` do: per target, the references nearest it by angular weight
// (decoded once, with their depth maps where the scene ships them), the
// target's depth range widened by its distance from them, then RenderView.
// Where every present reference has its depth map and the method is depth or
// auto, `depth_refs` references are blended and `spare_refs` more only fill
// what those do not see; otherwise `options.refs` are used. A reference that
// fails its checks or its decode is warned about once and never used. The
// references decoded are kept for the next targets, the least recently used
// dropped past `kept` (0: twice depth_refs + spare_refs, or twice
// options.refs if more), so that memory follows the references in use, not
// the scene.
class TargetRenderer {
 public:
  // `scene` must outlive the renderer.
  TargetRenderer(const Scene& scene, int depth_refs, int spare_refs, size_t kept = 0);

  struct View {
    RenderResult result;
    RenderOptions options;  // as rendered: refs and depth range set per view
    double ms = 0;          // RenderView alone, references decoded
  };
  absl::StatusOr<View> Render(const Camera& target, RenderOptions options);

  // How many references are decoded and kept now.
  size_t decoded() const { return decoded_.size(); }

 private:
  const Scene& scene_;
  int depth_refs_, spare_refs_;
  size_t kept_;
  double focus_;
  bool all_depth_;
  std::vector<const ReferenceImage*> present_;
  std::vector<Camera> cameras_;
  struct Decoded {
    ReferenceView view;
    uint64_t last_used = 0;  // the Render call that last used it
  };
  std::map<size_t, Decoded> decoded_;  // by index into present_
  uint64_t renders_ = 0;
  std::set<size_t> unusable_;  // references that failed to load
};

// A reference as rendering takes it: decoded, with its depth map where the
// scene ships one (a map that is missing or fails its checks is warned about
// and left out: the reference is then used with searched depth).
absl::StatusOr<ReferenceView> LoadReference(const Scene& scene, const ReferenceImage& image);

}  // namespace ibr

#endif  // IBR_RENDER_TARGET_RENDERER_H_
