#include "render/internal/patch_match_solver.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "render/internal/zncc_cost.h"

namespace ibr::patch_match {
namespace {

// The most neighbours a pixel weighs (PatchMatchOptions::max_neighbours).
constexpr int kMaxViews = 8;
// Candidates a pixel scores per iteration: its own plane and one per region.
constexpr int kRegions = 8;
constexpr int kMaxCandidates = 1 + kRegions;
// A view's weight from a good cost c: exp(-c^2 / (2 beta^2)) (ACMH's beta).
constexpr float kBeta = 0.3f;

// Per-pixel random numbers: splitmix64 from a seed mixed of the pixel, the
// pass and the options' seed, so that the output depends on nothing else.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  float Uniform() { return static_cast<float>(Next() >> 40) / static_cast<float>(1 << 24); }
  float Symmetric() { return 2 * Uniform() - 1; }

 private:
  uint64_t state_;
};

uint64_t SeedOf(unsigned seed, int scale, int pass, int col, int row) {
  Rng mix((static_cast<uint64_t>(seed) << 32) ^ (static_cast<uint64_t>(scale) << 24) ^
          static_cast<uint64_t>(pass));
  return mix.Next() ^ (static_cast<uint64_t>(row) << 32 | static_cast<uint32_t>(col));
}

// A normal facing the camera along `ray` (at most 60 degrees off it).
Eigen::Vector3f RandomNormal(Rng& rng, const Eigen::Vector3f& ray) {
  const Eigen::Vector3f towards = -ray.normalized();
  for (int attempt = 0; attempt < 16; ++attempt) {
    Eigen::Vector3f v(rng.Symmetric(), rng.Symmetric(), rng.Symmetric());
    const float norm = v.norm();
    if (norm > 1 || norm < 1e-3f) continue;
    v /= norm;
    if (v.dot(towards) < 0) v = -v;
    if (v.dot(towards) >= 0.5f) return v;
  }
  return towards;
}

// The 8 regions of multi-hypothesis sampling (ACMH), as offsets of the other
// colour (odd dx + dy): 4 V-shaped near ones opening up, right, down and
// left, and 4 strips along the same directions out to `far` pixels.
std::vector<std::vector<std::pair<int, int>>> Regions(int far) {
  std::vector<std::pair<int, int>> near_up{{0, -1}}, far_up;
  for (int i = 1; i <= 3; ++i) {
    near_up.push_back({-i, -1 - i});
    near_up.push_back({i, -1 - i});
  }
  for (int d = 3; d <= far; d += 2) far_up.push_back({0, -d});
  std::vector<std::vector<std::pair<int, int>>> regions;
  for (const auto* shape : {&near_up, &far_up}) {
    auto rotated = *shape;
    for (int turn = 0; turn < 4; ++turn) {
      regions.push_back(rotated);
      for (auto& [x, y] : rotated) std::tie(x, y) = std::pair{-y, x};
    }
  }
  return regions;
}

// What stays the same across a scale's pixels: the window's spatial weights
// and the regions.
struct Context {
  int radius = 0, step = 0;
  std::vector<float> spatial;
  std::vector<std::vector<std::pair<int, int>>> regions;
  explicit Context(const PatchMatchOptions& o)
      : radius(o.window / 2), step(o.window_step), regions(Regions(o.far_reach)) {
    const float inverse = 1.0f / static_cast<float>(2 * o.sigma_spatial * o.sigma_spatial);
    for (int dy = -radius; dy <= radius; dy += step) {
      for (int dx = -radius; dx <= radius; dx += step) {
        spatial.push_back(std::exp(-static_cast<float>(dx * dx + dy * dy) * inverse));
      }
    }
  }
};

// One pixel as its update sees it: its window and ray, and its views.
struct Pixel {
  Window window;
  Eigen::Vector3f ray;
  int views = 0;
};

// The cost of `plane` in each view, into `out`: the photometric cost plus,
// where the neighbour has a map, the weighted, clipped reprojection error.
void ViewCosts(const Problem& p, const Pixel& px, const Plane& plane, float* out,
               const float* weights = nullptr) {
  for (int v = 0; v < px.views; ++v) {
    const Neighbour& n = p.neighbours[v];
    if (weights != nullptr && !(weights[v] > 0)) {
      out[v] = kWorstCost;
      continue;
    }
    float cost = PhotometricCost(px.window, HomographyOf(n, p.k_inv, plane, px.ray), n.grey);
    if (p.geometric_weight > 0 && !n.depth.empty()) {
      cost += p.geometric_weight * ReprojectionError(n, p.k, px.window.x, px.window.y, px.ray,
                                                     plane.depth, p.geometric_clip);
    }
    out[v] = cost;
  }
}

// A plane's cost under `weights`; where no view has weight, the mean of the
// best two views' costs.
float Aggregate(const float* costs, const float* weights, float weight_sum, int views) {
  if (weight_sum > 0) {
    float total = 0;
    for (int v = 0; v < views; ++v) total += weights[v] * costs[v];
    return total / weight_sum;
  }
  std::array<float, kMaxViews> sorted;
  std::copy(costs, costs + views, sorted.begin());
  const int k = std::min(2, views);
  std::partial_sort(sorted.begin(), sorted.begin() + k, sorted.begin() + views);
  float total = 0;
  for (int i = 0; i < k; ++i) total += sorted[i];
  return total / static_cast<float>(k);
}

// ACMH's view selection over the candidates' costs: a view counts where at
// least 2 candidates match well in it and at most 3 badly, weighted by how
// well the good ones match.
float ViewWeights(const float (*costs)[kMaxViews], int candidates, int views,
                  const PatchMatchOptions& o, float* weights) {
  float sum = 0;
  for (int v = 0; v < views; ++v) {
    int good = 0, bad = 0;
    float goodness = 0;
    for (int c = 0; c < candidates; ++c) {
      const float cost = costs[c][v];
      if (cost < o.good_cost) {
        ++good;
        goodness += std::exp(-cost * cost / (2 * kBeta * kBeta));
      } else if (cost > o.bad_cost) {
        ++bad;
      }
    }
    weights[v] = good >= 2 && bad <= 3 ? goodness / static_cast<float>(good) : 0.0f;
    sum += weights[v];
  }
  return sum;
}

bool SamePlane(const Plane& a, const Plane& b) {
  return a.normal == b.normal && std::abs(a.depth - b.depth) <= 1e-5f * a.depth;
}

// One pixel's update: its own plane and the best of each region (each
// carried to this pixel's ray), scored in every view; the views weighed;
// the best candidate, then its refinement by perturbed and random planes.
void UpdatePixel(const Problem& p, const PatchMatchOptions& o, const Context& ctx, int col, int row,
                 float perturbation, Rng& rng, Field& f) {
  Pixel px;
  px.views = static_cast<int>(p.neighbours.size());
  MakeWindow(p.grey, col, row, ctx.radius, ctx.step, ctx.spatial.data(),
             static_cast<float>(o.sigma_grey), px.window);
  px.ray = RayAt(p.k_inv, px.window.x, px.window.y);
  const size_t index = static_cast<size_t>(row) * f.width + col;
  std::array<Plane, kMaxCandidates> candidates;
  float costs[kMaxCandidates][kMaxViews];
  int count = 0;
  candidates[count++] = f.planes[index];
  for (const auto& region : ctx.regions) {
    float best = kWorstCost * 4;
    int chosen = -1;
    for (const auto& [dx, dy] : region) {
      const int c = col + dx, r = row + dy;
      if (c < 0 || r < 0 || c >= f.width || r >= f.height) continue;
      const int q = r * f.width + c;
      if (f.cost[q] < best) best = f.cost[q], chosen = q;
    }
    if (chosen < 0) continue;
    const Plane& from = f.planes[chosen];
    const Eigen::Vector3f from_ray =
        RayAt(p.k_inv, chosen % f.width + 0.5f, static_cast<float>(chosen / f.width) + 0.5f);
    const float depth = DepthOn(from, from_ray, px.ray);
    if (!(depth >= p.near && depth <= p.far)) continue;
    candidates[count++] = {from.normal, depth};
  }
  for (int c = 0; c < count; ++c) {
    int same = -1;
    for (int e = 0; e < c && same < 0; ++e) {
      if (SamePlane(candidates[e], candidates[c])) same = e;
    }
    if (same >= 0) {
      std::copy(costs[same], costs[same] + px.views, costs[c]);
    } else {
      ViewCosts(p, px, candidates[c], costs[c]);
    }
  }
  float weights[kMaxViews];
  const float weight_sum = ViewWeights(costs, count, px.views, o, weights);
  int best = 0;
  float best_cost = Aggregate(costs[0], weights, weight_sum, px.views);
  for (int c = 1; c < count; ++c) {
    const float cost = Aggregate(costs[c], weights, weight_sum, px.views);
    if (cost < best_cost) best_cost = cost, best = c;
  }
  Plane plane = candidates[best];
  // Refinement: the depth and the normal perturbed, each and both, and at
  // the coarsest scale random ones too (which find what propagation misses).
  const float s = 1.0f / plane.depth, s_lo = 1.0f / p.far, s_hi = 1.0f / p.near;
  const float s_random = s_lo + rng.Uniform() * (s_hi - s_lo);
  const float s_perturbed = std::clamp(s * (1 + 0.1f * perturbation * rng.Symmetric()), s_lo, s_hi);
  Eigen::Vector3f n_perturbed =
      plane.normal +
      perturbation * Eigen::Vector3f(rng.Symmetric(), rng.Symmetric(), rng.Symmetric());
  n_perturbed.normalize();
  if (n_perturbed.dot(px.ray) >= -0.1f * px.ray.norm()) n_perturbed = plane.normal;
  const Eigen::Vector3f n_random = RandomNormal(rng, px.ray);
  std::array<Plane, 6> trials{{{n_perturbed, 1 / s_perturbed},
                               {plane.normal, 1 / s_perturbed},
                               {n_perturbed, plane.depth},
                               {n_random, 1 / s_random},
                               {plane.normal, 1 / s_random},
                               {n_random, plane.depth}}};
  const int tried = p.scale > 0 && o.scales > 1 && perturbation < 0.3f ? 3 : 6;
  for (int t = 0; t < tried; ++t) {
    float trial[kMaxViews];
    ViewCosts(p, px, trials[t], trial, weight_sum > 0 ? weights : nullptr);
    const float cost = Aggregate(trial, weights, weight_sum, px.views);
    if (cost < best_cost) best_cost = cost, plane = trials[t];
  }
  f.planes[index] = plane;
  f.cost[index] = best_cost;
}

}  // namespace

Neighbour NeighbourOf(const Camera& reference, const Camera& other) {
  const PlaneHomographies h(reference, other);
  Neighbour n;
  n.rotation = h.rotation.cast<float>();
  n.translation = h.translation.cast<float>();
  n.k = other.intrinsics().K().cast<float>();
  n.k_inv = other.intrinsics().K().inverse().cast<float>();
  n.a = (h.k_n * h.rotation * h.k_r_inv).cast<float>();
  n.b = (h.k_n * h.translation).cast<float>();
  return n;
}

Problem MakeProblem(const std::vector<DepthView>& views, int index,
                    const std::vector<int>& neighbours, int width, int height, int scale,
                    const std::vector<cv::Mat>& depths) {
  auto grey_at = [&](int i) {
    const cv::Size size(width * views[i].camera.width() / views[index].camera.width(),
                        height * views[i].camera.height() / views[index].camera.height());
    if (views[i].grey.size() == size) return views[i].grey;
    cv::Mat out;
    cv::resize(views[i].grey, out, size, 0, 0, cv::INTER_AREA);
    return out;
  };
  Problem p;
  p.scale = scale;
  p.grey = grey_at(index);
  const Camera ref = views[index].camera.Resized(p.grey.cols, p.grey.rows);
  p.k = ref.intrinsics().K().cast<float>();
  p.k_inv = ref.intrinsics().K().inverse().cast<float>();
  p.near = static_cast<float>(views[index].depth_range.near);
  p.far = static_cast<float>(views[index].depth_range.far);
  for (size_t j = 0; j < neighbours.size(); ++j) {
    const cv::Mat grey = grey_at(neighbours[j]);
    Neighbour n = NeighbourOf(ref, views[neighbours[j]].camera.Resized(grey.cols, grey.rows));
    n.grey = grey;
    if (j < depths.size()) n.depth = depths[j];
    p.neighbours.push_back(std::move(n));
  }
  return p;
}

Field RandomField(const Problem& p, unsigned seed) {
  Field f{p.grey.cols, p.grey.rows, {}, {}};
  f.planes.resize(static_cast<size_t>(f.width) * f.height);
  f.cost.assign(f.planes.size(), kWorstCost);
  const float s_lo = 1.0f / p.far, s_hi = 1.0f / p.near;
#pragma omp parallel for schedule(static)
  for (int r = 0; r < f.height; ++r) {
    for (int c = 0; c < f.width; ++c) {
      Rng rng(SeedOf(seed, p.scale, -1, c, r));
      const Eigen::Vector3f ray = RayAt(p.k_inv, c + 0.5f, r + 0.5f);
      Plane& plane = f.planes[static_cast<size_t>(r) * f.width + c];
      plane.depth = 1.0f / (s_lo + rng.Uniform() * (s_hi - s_lo));
      plane.normal = RandomNormal(rng, ray);
    }
  }
  return f;
}

Field Upsample(const Problem& p, const Problem& coarse_problem, const Field& coarse) {
  Field f{p.grey.cols, p.grey.rows, {}, {}};
  f.planes.resize(static_cast<size_t>(f.width) * f.height);
  f.cost.assign(f.planes.size(), kWorstCost);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < f.height; ++r) {
    const int pr = std::min(r * coarse.height / f.height, coarse.height - 1);
    for (int c = 0; c < f.width; ++c) {
      const int pc = std::min(c * coarse.width / f.width, coarse.width - 1);
      const Plane& parent = coarse.planes[static_cast<size_t>(pr) * coarse.width + pc];
      const float depth = DepthOn(parent, RayAt(coarse_problem.k_inv, pc + 0.5f, pr + 0.5f),
                                  RayAt(p.k_inv, c + 0.5f, r + 0.5f));
      f.planes[static_cast<size_t>(r) * f.width + c] = {
          parent.normal, depth >= p.near && depth <= p.far ? depth : parent.depth};
    }
  }
  return f;
}

Field FieldOfDepth(const Problem& p, const cv::Mat& depth) {
  Field f{depth.cols, depth.rows, {}, {}};
  f.planes.resize(static_cast<size_t>(f.width) * f.height);
  f.cost.assign(f.planes.size(), kWorstCost);
  auto point = [&](int c, int r) {
    return depth.at<float>(r, c) * RayAt(p.k_inv, c + 0.5f, r + 0.5f);
  };
#pragma omp parallel for schedule(static)
  for (int r = 0; r < f.height; ++r) {
    for (int c = 0; c < f.width; ++c) {
      const float z = depth.at<float>(r, c);
      Plane& plane = f.planes[static_cast<size_t>(r) * f.width + c];
      const Eigen::Vector3f ray = RayAt(p.k_inv, c + 0.5f, r + 0.5f);
      plane = {-ray.normalized(), std::clamp(z > 0 ? z : p.far, p.near, p.far)};
      if (!(z > 0) || c == 0 || r == 0 || c + 1 == f.width || r + 1 == f.height) continue;
      // Of each axis's two sides, the one whose depth differs less.
      auto side = [&](int dc, int dr) {
        const float a = depth.at<float>(r - dr, c - dc), b = depth.at<float>(r + dr, c + dc);
        return std::abs(b - z) <= std::abs(a - z)
                   ? Eigen::Vector3f(point(c + dc, r + dr) - z * ray)
                   : Eigen::Vector3f(z * ray - point(c - dc, r - dr));
      };
      Eigen::Vector3f n = side(1, 0).cross(side(0, 1));
      if (!(n.norm() > 0)) continue;
      n.normalize();
      if (n.dot(ray) > 0) n = -n;
      if (n.dot(-ray.normalized()) >= 0.1f) plane.normal = n;
    }
  }
  return f;
}

void Evaluate(const Problem& p, const PatchMatchOptions& o, Field& f) {
  const Context ctx(o);
#pragma omp parallel for schedule(dynamic, 4)
  for (int r = 0; r < f.height; ++r) {
    Pixel px;
    px.views = static_cast<int>(p.neighbours.size());
    float costs[kMaxViews];
    for (int c = 0; c < f.width; ++c) {
      MakeWindow(p.grey, c, r, ctx.radius, ctx.step, ctx.spatial.data(),
                 static_cast<float>(o.sigma_grey), px.window);
      px.ray = RayAt(p.k_inv, px.window.x, px.window.y);
      const size_t i = static_cast<size_t>(r) * f.width + c;
      ViewCosts(p, px, f.planes[i], costs);
      f.cost[i] = Aggregate(costs, nullptr, 0, px.views);
    }
  }
}

void Iterate(const Problem& p, const PatchMatchOptions& o, int iterations, int first, Field& f) {
  const Context ctx(o);
  for (int it = first; it < first + iterations; ++it) {
    const float perturbation = std::max(0.5f * std::pow(0.5f, static_cast<float>(it)), 0.02f);
    for (int colour = 0; colour < 2; ++colour) {
#pragma omp parallel for schedule(dynamic, 2)
      for (int r = 0; r < f.height; ++r) {
        for (int c = (r + colour) & 1; c < f.width; c += 2) {
          Rng rng(SeedOf(o.seed, p.scale, 2 * it + colour, c, r));
          UpdatePixel(p, o, ctx, c, r, perturbation, rng, f);
        }
      }
    }
  }
}

ReferenceDepth MapOf(const Problem& p, const PatchMatchOptions& o, const Field& f,
                     const std::vector<int>& neighbours) {
  ReferenceDepth out;
  out.neighbours = neighbours;
  out.depth.create(f.height, f.width, CV_32FC1);
  out.confidence.create(f.height, f.width, CV_32FC1);
  const WindowStats stats = StatsOf(p.grey, o.window);
  const float max_cost = static_cast<float>(o.max_cost);
  const float min_variance = static_cast<float>(o.min_texture * o.min_texture);
  for (int r = 0; r < f.height; ++r) {
    for (int c = 0; c < f.width; ++c) {
      const size_t i = static_cast<size_t>(r) * f.width + c;
      out.depth.at<float>(r, c) = f.planes[i].depth;
      const bool textured = stats.variance.at<float>(r, c) >= min_variance;
      out.confidence.at<float>(r, c) =
          textured ? std::clamp(1.0f - f.cost[i] / max_cost, 0.0f, 1.0f) : 0.0f;
    }
  }
  return out;
}

}  // namespace ibr::patch_match
