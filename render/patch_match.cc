#include "render/patch_match.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

#include "absl/strings/str_format.h"
#include "common/status.h"
#include "render/internal/depth_views.h"
#include "render/internal/patch_match_cost.h"
#include "render/internal/patch_match_solver.h"

namespace ibr {
namespace {

using patch_match::Field;
using patch_match::Neighbour;
using patch_match::Problem;

absl::Status Rule(bool ok, const char* field, const std::string& rule) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat("PatchMatchOptions.%s: %s", field, rule));
}

// The sizes of the scales, the full one first: each half the last, as many
// as `scales` asks for and the window allows (4 windows across, at least).
std::vector<cv::Size> ScaleSizes(int width, int height, const PatchMatchOptions& o) {
  std::vector<cv::Size> sizes{{width, height}};
  while (static_cast<int>(sizes.size()) < o.scales) {
    const cv::Size half(sizes.back().width / 2, sizes.back().height / 2);
    if (std::min(half.width, half.height) < 4 * o.window) break;
    sizes.push_back(half);
  }
  return sizes;
}

// Per pixel of `maps[from]`, the number of `maps[from].neighbours` whose maps
// agree with its depth, as RefineWithGeometricConsistency's filter counts,
// each neighbour's reprojection tolerance `px[j]`.
cv::Mat Agreeing(const std::vector<DepthView>& views, const std::vector<ReferenceDepth>& maps,
                 int from, const std::vector<double>& px, const PatchMatchOptions& o) {
  const ReferenceDepth& map = maps[from];
  const Camera& ref = views[from].camera;
  const Eigen::Matrix3f k = ref.intrinsics().K().cast<float>();
  const Eigen::Matrix3f k_inv = ref.intrinsics().K().inverse().cast<float>();
  std::vector<Neighbour> neighbours;
  for (int n : map.neighbours) {
    neighbours.push_back(patch_match::NeighbourOf(ref, views[n].camera));
    neighbours.back().depth = maps[n].depth;
  }
  cv::Mat count = cv::Mat::zeros(map.depth.size(), CV_8UC1);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < map.depth.rows; ++r) {
    for (int c = 0; c < map.depth.cols; ++c) {
      const float z = map.depth.at<float>(r, c);
      if (!(z > 0) || !(map.confidence.at<float>(r, c) > 0)) continue;
      const Eigen::Vector3f ray = patch_match::RayAt(k_inv, c + 0.5f, r + 0.5f);
      int agree = 0;
      for (size_t j = 0; j < neighbours.size(); ++j) {
        const Neighbour& n = neighbours[j];
        const ReferenceDepth& other = maps[map.neighbours[j]];
        if (n.depth.empty()) continue;
        const Eigen::Vector3f in_n = n.rotation * (z * ray) + n.translation;
        if (!(in_n.z() > 0)) continue;
        const Eigen::Vector3f q = n.k * in_n;
        const float u = q.x() / q.z(), v = q.y() / q.z();
        if (!(u >= 0 && v >= 0 && u < n.depth.cols && v < n.depth.rows)) continue;
        const int qc = static_cast<int>(u), qr = static_cast<int>(v);
        const float depth_tolerance =
            static_cast<float>(o.consistency_depth * px[j] / o.consistency_px);
        if (!(other.confidence.at<float>(qr, qc) > 0) ||
            !(std::abs(n.depth.at<float>(qr, qc) - in_n.z()) <= depth_tolerance * in_n.z())) {
          continue;
        }
        const float error = patch_match::ReprojectionError(n, k, c + 0.5f, r + 0.5f, ray, z, 1e9f);
        agree += error <= px[j];
      }
      count.at<uint8_t>(r, c) = static_cast<uint8_t>(agree);
    }
  }
  return count;
}

// One map refined with the geometric term through its neighbours' `maps`:
// its planes (FieldOfDepth) iterated at the largest size of at most
// `max_iterated_pixels` (halving the full one), carried to the
// full size and scored there.
ReferenceDepth RefineOne(const std::vector<DepthView>& views,
                         const std::vector<ReferenceDepth>& maps, int index,
                         const PatchMatchOptions& o, int first) {
  const ReferenceDepth& map = maps[index];
  const int width = map.depth.cols, height = map.depth.rows;
  int w = width, h = height, scale = 0;
  while (static_cast<int64_t>(w) * h > o.max_iterated_pixels &&
         std::min(w, h) / 2 >= 4 * o.window) {
    w /= 2, h /= 2, ++scale;
  }
  auto resized = [&](const cv::Mat& depth, int dw, int dh) {
    if (depth.empty() || (depth.cols == dw && depth.rows == dh)) return depth;
    cv::Mat out;
    cv::resize(depth, out, cv::Size(dw, dh), 0, 0, cv::INTER_NEAREST);
    return out;
  };
  std::vector<cv::Mat> full, scaled;
  for (int n : map.neighbours) {
    full.push_back(maps[n].depth);
    scaled.push_back(
        resized(maps[n].depth, maps[n].depth.cols * w / width, maps[n].depth.rows * h / height));
  }
  auto problem = [&](int pw, int ph, int scale, const std::vector<cv::Mat>& depths) {
    Problem p = patch_match::MakeProblem(views, index, map.neighbours, pw, ph, scale, depths);
    p.geometric_weight = static_cast<float>(o.geometric_weight);
    p.geometric_clip = static_cast<float>(o.max_geometric_px);
    return p;
  };
  const Problem coarse = problem(w, h, scale, scaled);
  Field field = patch_match::FieldOfDepth(coarse, resized(map.depth, w, h));
  patch_match::Evaluate(coarse, o, field);
  patch_match::Iterate(coarse, o, 1, first, field);
  if (scale == 0) return patch_match::MapOf(coarse, o, field, map.neighbours);
  const Problem fine = problem(width, height, 0, full);
  field = patch_match::Upsample(fine, coarse, field);
  patch_match::Evaluate(fine, o, field);
  return patch_match::MapOf(fine, o, field, map.neighbours);
}

}  // namespace

absl::Status PatchMatchOptions::Validate() const {
  for (const absl::Status& s : {
           Rule(max_neighbours >= 1 && max_neighbours <= 8, "max_neighbours",
                absl::StrFormat("must be in [1, 8] (got %d)", max_neighbours)),
           Rule(window >= 3 && window <= 31 && window % 2 == 1, "window",
                absl::StrFormat("must be odd and in [3, 31] (got %d)", window)),
           Rule(window_step >= 1 && window_step < window && (window - 1) % window_step == 0 &&
                    (window - 1) / window_step + 1 <= patch_match::kMaxSide,
                "window_step",
                absl::StrFormat("must divide window - 1 = %d into at most %d samples a side "
                                "(got %d)",
                                window - 1, patch_match::kMaxSide, window_step)),
           Rule(sigma_spatial > 0 && std::isfinite(sigma_spatial), "sigma_spatial",
                absl::StrFormat("must be positive (got %g)", sigma_spatial)),
           Rule(sigma_grey > 0 && std::isfinite(sigma_grey), "sigma_grey",
                absl::StrFormat("must be positive (got %g)", sigma_grey)),
           Rule(scales >= 1 && scales <= 6, "scales",
                absl::StrFormat("must be in [1, 6] (got %d)", scales)),
           Rule(coarse_iterations >= 1 && coarse_iterations <= 16, "coarse_iterations",
                absl::StrFormat("must be in [1, 16] (got %d)", coarse_iterations)),
           Rule(fine_iterations >= 0 && fine_iterations <= 16, "fine_iterations",
                absl::StrFormat("must be in [0, 16] (got %d)", fine_iterations)),
           Rule(max_iterated_pixels >= 1, "max_iterated_pixels",
                absl::StrFormat("must be positive (got %d)", max_iterated_pixels)),
           Rule(far_reach >= 3 && far_reach <= 63 && far_reach % 2 == 1, "far_reach",
                absl::StrFormat("must be odd and in [3, 63] (got %d)", far_reach)),
           Rule(good_cost > 0 && good_cost < 2, "good_cost",
                absl::StrFormat("must be in (0, 2) (got %g)", good_cost)),
           Rule(bad_cost >= good_cost && bad_cost <= 2, "bad_cost",
                absl::StrFormat("must be in [good_cost = %g, 2] (got %g)", good_cost, bad_cost)),
           Rule(min_texture >= 0, "min_texture",
                absl::StrFormat("must not be negative (got %g)", min_texture)),
           Rule(max_cost > 0 && max_cost < 2, "max_cost",
                absl::StrFormat("must be in (0, 2) (got %g)", max_cost)),
           Rule(geometric_iterations >= 0 && geometric_iterations <= 8, "geometric_iterations",
                absl::StrFormat("must be in [0, 8] (got %d)", geometric_iterations)),
           Rule(geometric_weight >= 0 && std::isfinite(geometric_weight), "geometric_weight",
                absl::StrFormat("must not be negative (got %g)", geometric_weight)),
           Rule(max_geometric_px > 0 && std::isfinite(max_geometric_px), "max_geometric_px",
                absl::StrFormat("must be positive (got %g)", max_geometric_px)),
           Rule(consistency_depth > 0, "consistency_depth",
                absl::StrFormat("must be positive (got %g)", consistency_depth)),
           Rule(consistency_px > 0, "consistency_px",
                absl::StrFormat("must be positive (got %g)", consistency_px)),
           Rule(error_factor >= 0 && std::isfinite(error_factor), "error_factor",
                absl::StrFormat("must not be negative (got %g)", error_factor)),
           Rule(min_consistent >= 0 && min_consistent <= max_neighbours, "min_consistent",
                absl::StrFormat("must be in [0, max_neighbours = %d] (got %d)", max_neighbours,
                                min_consistent)),
       }) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

absl::StatusOr<ReferenceDepth> EstimatePatchMatchDepth(const std::vector<DepthView>& views,
                                                       int index,
                                                       const std::vector<int>& neighbours,
                                                       const PatchMatchOptions& options) {
  IBR_RETURN_IF_ERROR(options.Validate());
  IBR_RETURN_IF_ERROR(CheckDepthViews(views, index, neighbours));
  std::vector<int> used = neighbours;
  if (static_cast<int>(used.size()) > options.max_neighbours) used.resize(options.max_neighbours);
  const std::vector<cv::Size> sizes =
      ScaleSizes(views[index].camera.width(), views[index].camera.height(), options);
  const int coarsest = static_cast<int>(sizes.size()) - 1;
  Problem coarse = patch_match::MakeProblem(views, index, used, sizes[coarsest].width,
                                            sizes[coarsest].height, coarsest, {});
  Field field = patch_match::RandomField(coarse, options.seed);
  patch_match::Evaluate(coarse, options, field);
  patch_match::Iterate(coarse, options, options.coarse_iterations, 0, field);
  int done = options.coarse_iterations;
  for (int scale = coarsest - 1; scale >= 0; --scale) {
    Problem fine = patch_match::MakeProblem(views, index, used, sizes[scale].width,
                                            sizes[scale].height, scale, {});
    field = patch_match::Upsample(fine, coarse, field);
    patch_match::Evaluate(fine, options, field);
    const int iterations =
        sizes[scale].area() <= options.max_iterated_pixels ? options.fine_iterations : 0;
    patch_match::Iterate(fine, options, iterations, done, field);
    done += iterations;
    coarse = std::move(fine);
  }
  return patch_match::MapOf(coarse, options, field, used);
}

std::optional<double> MedianReprojectionError(const std::vector<DepthView>& views,
                                              const std::vector<ReferenceDepth>& maps, int from,
                                              int to) {
  CHECK_EQ(views.size(), maps.size());
  const ReferenceDepth& a = maps[from];
  const ReferenceDepth& b = maps[to];
  if (a.depth.empty() || b.depth.empty()) return std::nullopt;
  const Camera& ref = views[from].camera;
  const Eigen::Matrix3f k = ref.intrinsics().K().cast<float>();
  const Eigen::Matrix3f k_inv = ref.intrinsics().K().inverse().cast<float>();
  Neighbour n = patch_match::NeighbourOf(ref, views[to].camera);
  // Only the neighbour's confident depth lifts a point.
  n.depth = b.depth.clone();
  n.depth.setTo(0.0f, b.confidence <= 0);
  std::vector<float> errors;
  constexpr float kUnseen = 1e30f;
  for (int r = 0; r < a.depth.rows; r += 2) {
    for (int c = 0; c < a.depth.cols; c += 2) {
      const float z = a.depth.at<float>(r, c);
      if (!(z > 0) || !(a.confidence.at<float>(r, c) > 0)) continue;
      const float e = patch_match::ReprojectionError(
          n, k, c + 0.5f, r + 0.5f, patch_match::RayAt(k_inv, c + 0.5f, r + 0.5f), z, kUnseen);
      if (e < kUnseen) errors.push_back(e);
    }
  }
  if (errors.empty()) return std::nullopt;
  auto middle = errors.begin() + static_cast<std::ptrdiff_t>(errors.size() / 2);
  std::nth_element(errors.begin(), middle, errors.end());
  return *middle;
}

void RefineWithGeometricConsistency(const std::vector<DepthView>& views,
                                    std::vector<ReferenceDepth>& maps,
                                    const PatchMatchOptions& options) {
  CHECK_EQ(views.size(), maps.size());
  CHECK(options.Validate().ok()) << options.Validate();
  // Past the photometric iterations: the perturbation stays small.
  int first = options.coarse_iterations + options.scales * options.fine_iterations;
  for (int pass = 0; pass < options.geometric_iterations; ++pass, ++first) {
    std::vector<ReferenceDepth> refined(maps.size());
    for (size_t i = 0; i < maps.size(); ++i) {
      if (!maps[i].depth.empty()) {
        refined[i] = RefineOne(views, maps, static_cast<int>(i), options, first);
      }
    }
    maps = std::move(refined);
  }
  // The filter, every map decided from the others' unfiltered confidence.
  std::vector<cv::Mat> agreeing(maps.size());
  std::vector<int> required(maps.size(), 0);
  for (size_t i = 0; i < maps.size(); ++i) {
    if (maps[i].depth.empty()) continue;
    std::vector<double> px;
    int with_maps = 0;
    for (int n : maps[i].neighbours) {
      const std::optional<double> median =
          MedianReprojectionError(views, maps, static_cast<int>(i), n);
      px.push_back(std::max(options.consistency_px, options.error_factor * median.value_or(0)));
      with_maps += !maps[n].depth.empty();
    }
    required[i] = std::min(options.min_consistent, with_maps);
    agreeing[i] = Agreeing(views, maps, static_cast<int>(i), px, options);
  }
  for (size_t i = 0; i < maps.size(); ++i) {
    if (!agreeing[i].empty()) maps[i].confidence.setTo(0.0f, agreeing[i] < required[i]);
  }
}

}  // namespace ibr
