#include "render/render_options.h"

#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace ibr {
namespace {

// INVALID_ARGUMENT for RenderOptions.<field>: "must be <rule> (got <value>)".
absl::Status Breaks(absl::string_view field, absl::string_view rule, const absl::AlphaNum& got) {
  return absl::InvalidArgumentError(
      absl::StrCat("RenderOptions.", field, ": must be ", rule, " (got ", got, ")"));
}

}  // namespace

const char* RenderMethodName(RenderMethod method) {
  switch (method) {
    case RenderMethod::kAuto:
      return "auto";
    case RenderMethod::kEpipolar:
      return "epipolar";
    case RenderMethod::kPlaneSweep:
      return "planesweep";
    case RenderMethod::kNearest:
      return "nearest";
    case RenderMethod::kHomography:
      return "homography";
    case RenderMethod::kOracle:
      return "oracle";
    case RenderMethod::kDepth:
      return "depth";
  }
  return "?";
}

absl::StatusOr<RenderMethod> ParseRenderMethod(const std::string& name) {
  for (RenderMethod m : {RenderMethod::kAuto, RenderMethod::kEpipolar, RenderMethod::kPlaneSweep,
                         RenderMethod::kNearest, RenderMethod::kHomography, RenderMethod::kOracle,
                         RenderMethod::kDepth}) {
    if (name == RenderMethodName(m)) return m;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown method '", name,
                   "' (known: auto, epipolar, planesweep, nearest, homography, oracle, depth)"));
}

const char* MatchCostName(RenderOptions::MatchCost cost) {
  switch (cost) {
    case RenderOptions::MatchCost::kSad:
      return "sad";
    case RenderOptions::MatchCost::kZncc:
      return "zncc";
    case RenderOptions::MatchCost::kCensus:
      return "census";
  }
  return "?";
}

absl::StatusOr<RenderOptions::MatchCost> ParseMatchCost(const std::string& name) {
  for (auto cost : {RenderOptions::MatchCost::kSad, RenderOptions::MatchCost::kZncc,
                    RenderOptions::MatchCost::kCensus}) {
    if (name == MatchCostName(cost)) return cost;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown matching cost '", name, "' (known: sad, zncc, census)"));
}

absl::Status RenderOptions::Validate() const {
  if (refs < 1) return Breaks("refs", ">= 1", refs);
  const DepthRange& range = depth_range;
  if (!(range.near > 0 && range.near < range.far && std::isfinite(range.far))) {
    return Breaks("depth_range", "0 < near < far < infinity",
                  absl::StrFormat("near %g, far %g", range.near, range.far));
  }
  if (min_step < 1) return Breaks("min_step", ">= 1", min_step);
  if (mesh_step < min_step) {
    return Breaks("mesh_step", ">= RenderOptions.min_step",
                  absl::StrFormat("%d < %d", mesh_step, min_step));
  }
  if (depth_samples < 2) return Breaks("depth_samples", ">= 2", depth_samples);
  if (refine_samples < 2) return Breaks("refine_samples", ">= 2", refine_samples);
  if (!(jump_px >= 0)) return Breaks("jump_px", ">= 0", jump_px);
  if (patch_radius < 0) return Breaks("patch_radius", ">= 0", patch_radius);
  if (match_cost != MatchCost::kSad && (patch_radius < 1 || patch_radius > 3)) {
    return Breaks("patch_radius",
                  "1 to 3 with RenderOptions.match_cost zncc or census (a census holds 64 taps)",
                  patch_radius);
  }
  if (!(truncation > 0 && std::isfinite(truncation))) {
    return Breaks("truncation", "> 0 and finite", truncation);
  }
  if (!(textureless_std >= 0)) return Breaks("textureless_std", ">= 0", textureless_std);
  if (!(smoothness >= 0 && std::isfinite(smoothness))) {
    return Breaks("smoothness", ">= 0 and finite", smoothness);
  }
  if (planes < 2) return Breaks("planes", ">= 2", planes);
  if (window < 1 || window % 2 == 0) return Breaks("window", "odd and >= 1", window);
  if (!(consistency >= 0)) return Breaks("consistency", ">= 0", consistency);
  if (blend_nearest < 0) return Breaks("blend_nearest", ">= 0", blend_nearest);
  if (depth_scale < 1 || depth_scale > 4) return Breaks("depth_scale", "in [1, 4]", depth_scale);
  if (!(plane_depth >= 0 && std::isfinite(plane_depth))) {
    return Breaks("plane_depth", ">= 0 and finite", plane_depth);
  }
  if (method == RenderMethod::kOracle && oracle_depth.type() != CV_32FC1) {
    return Breaks("oracle_depth", "a CV_32FC1 depth map for the oracle method",
                  oracle_depth.empty() ? "none" : "another type");
  }
  return absl::OkStatus();
}

}  // namespace ibr
