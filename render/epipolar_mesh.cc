#include "render/internal/epipolar_mesh.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "render/epipolar.h"
#include "render/internal/sampling.h"

namespace ibr {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// The grid positions along one axis: every `step` pixels from the first pixel
// centre, and the last pixel centre.
std::vector<double> GridAxis(int size, int step) {
  std::vector<double> axis;
  for (double x = 0.5; x < size - 0.5; x += step) axis.push_back(x);
  axis.push_back(size - 0.5);
  return axis;
}

// Inverse depth inside a grid cell from its corners (u, v in [0, 1] across it),
// linear on the cell's two triangles, split along the (1,0)-(0,1) diagonal.
// The rasterizer and the refinement use this one rule, so an unrefined cell's
// new vertices lie exactly on its triangles.
double InterpolateCell(double s00, double s10, double s01, double s11, double u, double v) {
  return u + v <= 1 ? s00 + u * (s10 - s00) + v * (s01 - s00)
                    : s11 + (1 - u) * (s01 - s11) + (1 - v) * (s10 - s11);
}

// The offset of the parabola's vertex through the costs around `best`, in
// samples (0 at the ends or when the three costs do not make a minimum).
double ParabolaOffset(const float* cost, int count, int best) {
  if (best <= 0 || best + 1 >= count) return 0;
  if (!std::isfinite(cost[best - 1]) || !std::isfinite(cost[best + 1])) return 0;
  const double denom = cost[best - 1] - 2.0 * cost[best] + cost[best + 1];
  return denom > 0 ? 0.5 * (cost[best - 1] - cost[best + 1]) / denom : 0;
}

int ArgMin(const float* cost, int count) {
  int best = -1;
  for (int i = 0; i < count; ++i) {
    if (cost[i] < kInf && (best < 0 || cost[i] < cost[best])) best = i;
  }
  return best;
}

// What every vertex search shares: the references' grey images and their
// geometry, the search parameter (inverse depth, or depth) and its range.
class Searcher {
 public:
  Searcher(const Camera& target, const std::vector<ReferenceView>& refs,
           const RenderOptions& options)
      : options_(options),
        k_(static_cast<int>(refs.size())),
        side_(2 * options.patch_radius + 1),
        patch_(side_ * side_),
        near_(options.depth_range.near),
        far_(options.depth_range.far) {
    double baseline = 0;
    for (const ReferenceView& ref : refs) {
      grey_.push_back(ToGrey(ref.bgr));
      geometry_.emplace_back(target, ref.camera);
      baseline = std::max(baseline, geometry_.back().baseline());
    }
    parallax_ = std::max(target.intrinsics().fx, target.intrinsics().fy) * baseline;
    std::vector<Camera> cameras;
    for (const ReferenceView& ref : refs) cameras.push_back(ref.camera);
    anchor_ =
        static_cast<int>(SelectReferences(target, cameras, 1, std::sqrt(near_ * far_)).front());
    // The anchor's local grey std, over at least 3x3 (a single tap has none).
    const int window = 2 * std::max(options.patch_radius, 1) + 1;
    const cv::Mat& grey = grey_[anchor_];
    cv::Mat mean, mean2;
    cv::boxFilter(grey, mean, CV_32F, cv::Size(window, window));
    cv::boxFilter(grey.mul(grey), mean2, CV_32F, cv::Size(window, window));
    cv::sqrt(cv::max(mean2 - mean.mul(mean), 0.0), texture_);
  }

  // Per-thread scratch.
  struct Scratch {
    explicit Scratch(const Searcher& s)
        : segments(s.k_),
          valid(s.k_),
          seen(s.k_),
          h(s.k_),
          step(s.k_),
          values(static_cast<size_t>(s.k_) * s.patch_),
          norm(s.k_),
          census(s.k_) {}
    std::vector<EpipolarGeometry::Segment> segments;
    std::vector<char> valid, seen;
    std::vector<Eigen::Vector3d> h, step;
    std::vector<float> values;  // the patches, reference after reference
    std::vector<float> norm;
    std::vector<uint64_t> census;
  };

  // Target pixels moved by a unit of inverse depth, at the largest baseline.
  double parallax() const { return parallax_; }
  double s_min() const { return 1.0 / far_; }
  double s_max() const { return 1.0 / near_; }
  // The search parameter of an inverse depth, and back.
  double Parameter(double s) const { return options_.inverse_depth ? s : 1.0 / s; }
  double InverseDepth(double p) const { return options_.inverse_depth ? p : 1.0 / p; }

  // The pixel's epipolar segments; false when fewer than 2 references have one.
  bool Segments(const Eigen::Vector2d& pixel, Scratch& s) const {
    int n = 0;
    for (int j = 0; j < k_; ++j) {
      const auto segment = geometry_[j].SegmentOf(pixel, near_, far_);
      s.valid[j] = segment.has_value();
      if (segment) s.segments[j] = *segment, ++n;
    }
    return n >= 2;
  }

  // Whether the anchor's patch is textureless along its whole segment: no
  // search could decide there. (Without a segment in the anchor, every pair
  // costs 1 and the search cannot decide either; it is left to find that.)
  bool Textureless(Scratch& s) const {
    if (!(options_.textureless_std > 0) || !s.valid[anchor_]) return false;
    const int count = options_.depth_samples;
    const double first = s_min(), delta = (s_max() - s_min()) / (count - 1);
    bool inside = false;
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector3d at = s.segments[anchor_].At(first + i * delta);
      if (!(at.z() > 0)) continue;
      const int x = static_cast<int>(std::floor(at.x() / at.z()));
      const int y = static_cast<int>(std::floor(at.y() / at.z()));
      if (x < 0 || y < 0 || x >= texture_.cols || y >= texture_.rows) continue;
      if (texture_.at<float>(y, x) >= options_.textureless_std) return false;
      inside = true;
    }
    return inside;
  }

  // The costs of `count` hypotheses of the search parameter from `first` by
  // `delta` (thesis §5.2.3: each reference's point is stepped by adding a fixed
  // vector, h = a + s b in inverse depth s, or d a + b up to scale in depth d).
  // Infinity where under 2 references see the hypothesis.
  void Sweep(Scratch& s, double first, double delta, int count, float* cost) const {
    for (int j = 0; j < k_; ++j) {
      if (!s.valid[j]) continue;
      const EpipolarGeometry::Segment& segment = s.segments[j];
      if (options_.inverse_depth) {
        s.h[j] = segment.At(first);
        s.step[j] = delta * segment.b;
      } else {
        s.h[j] = first * segment.a + segment.b;
        s.step[j] = delta * segment.a;
      }
    }
    const int r = options_.patch_radius;
    for (int i = 0; i < count; ++i) {
      int n = 0;
      for (int j = 0; j < k_; ++j) {
        s.seen[j] = 0;
        if (!s.valid[j]) continue;
        const Eigen::Vector3d at = s.h[j];
        s.h[j] += s.step[j];
        if (!(at.z() > 0)) continue;  // behind the reference
        s.seen[j] = SamplePatch(grey_[j], at.x() / at.z(), at.y() / at.z(), r,
                                &s.values[static_cast<size_t>(j) * patch_]);
        n += s.seen[j];
      }
      cost[i] = n < 2 ? kInf : Cost(s);
    }
  }

 private:
  // The mean pair cost in [0, 1] of the sampled patches, the anchor against
  // each other reference.
  float Cost(Scratch& s) const {
    const float* v = s.values.data();
    switch (options_.match_cost) {
      case RenderOptions::MatchCost::kSad:
        break;
      case RenderOptions::MatchCost::kZncc:
        // Centre each patch and keep its norm.
        for (int j = 0; j < k_; ++j) {
          if (!s.seen[j]) continue;
          float* p = &s.values[static_cast<size_t>(j) * patch_];
          float mean = 0;
          for (int t = 0; t < patch_; ++t) mean += p[t];
          mean /= patch_;
          float norm = 0;
          for (int t = 0; t < patch_; ++t) {
            p[t] -= mean;
            norm += p[t] * p[t];
          }
          s.norm[j] = std::sqrt(norm);
        }
        break;
      case RenderOptions::MatchCost::kCensus:
        // One bit per tap (up to 64): darker than the centre.
        for (int j = 0; j < k_; ++j) {
          if (!s.seen[j]) continue;
          const float* p = &v[static_cast<size_t>(j) * patch_];
          const float centre = p[patch_ / 2];
          uint64_t bits = 0;
          for (int t = 0; t < std::min(patch_, 64); ++t) bits |= uint64_t{p[t] < centre} << t;
          s.census[j] = bits;
        }
        break;
    }
    const float truncation = static_cast<float>(options_.truncation);
    const int a = anchor_;
    float total = 0;
    for (int b = 0; b < k_; ++b) {
      if (b == a) continue;
      if (!s.seen[a] || !s.seen[b]) {
        total += 1;
        continue;
      }
      const float* va = &v[static_cast<size_t>(a) * patch_];
      const float* vb = &v[static_cast<size_t>(b) * patch_];
      switch (options_.match_cost) {
        case RenderOptions::MatchCost::kSad: {
          float sum = 0;
          for (int t = 0; t < patch_; ++t) sum += std::min(std::abs(va[t] - vb[t]), truncation);
          total += sum / (truncation * patch_);
          break;
        }
        case RenderOptions::MatchCost::kZncc: {
          const float denom = s.norm[a] * s.norm[b];
          if (!(denom > 1e-3f)) {  // a flat patch: no correlation to measure
            total += 0.5f;
            break;
          }
          float dot = 0;
          for (int t = 0; t < patch_; ++t) dot += va[t] * vb[t];
          total += 0.5f * (1 - dot / denom);
          break;
        }
        case RenderOptions::MatchCost::kCensus:
          total += static_cast<float>(std::popcount(s.census[a] ^ s.census[b])) /
                   static_cast<float>(std::max(std::min(patch_, 64) - 1, 1));
          break;
      }
    }
    return total / (k_ - 1);
  }

  const RenderOptions& options_;
  const int k_, side_, patch_;
  const double near_, far_;
  double parallax_ = 0;
  // The reference best aligned with the target (SelectReferences' first), the
  // one most likely to see what the target sees: every pair includes it.
  int anchor_ = 0;
  std::vector<cv::Mat> grey_;
  cv::Mat texture_;  // the anchor's local grey std
  std::vector<EpipolarGeometry> geometry_;
};

}  // namespace

std::vector<float> AggregateSemiGlobal(const std::vector<float>& cost, int rows, int cols, int n,
                                       float p1, float p2) {
  std::vector<float> total(cost.size(), 0.0f);
  // One path: `len` vertices from `start`, `stride` vertices apart.
  auto path = [&](int start, int stride, int len, std::vector<float>& prev,
                  std::vector<float>& cur) {
    for (int t = 0; t < len; ++t) {
      const size_t at = static_cast<size_t>(start + t * stride) * n;
      const float* c = &cost[at];
      if (t == 0) {
        std::copy(c, c + n, cur.begin());
      } else {
        // min_j prev[j] + p1 |i - j| by two passes (an L1 distance transform),
        // then capped by the cheapest jump.
        const float lowest = *std::min_element(prev.begin(), prev.end());
        for (int i = 1; i < n; ++i) prev[i] = std::min(prev[i], prev[i - 1] + p1);
        for (int i = n - 2; i >= 0; --i) prev[i] = std::min(prev[i], prev[i + 1] + p1);
        for (int i = 0; i < n; ++i) cur[i] = c[i] + std::min(prev[i], lowest + p2) - lowest;
      }
      for (int i = 0; i < n; ++i) total[at + i] += cur[i];
      std::swap(prev, cur);
    }
  };
#pragma omp parallel
  {
    std::vector<float> prev(n), cur(n);
#pragma omp for
    for (int r = 0; r < rows; ++r) {
      path(r * cols, 1, cols, prev, cur);
      path(r * cols + cols - 1, -1, cols, prev, cur);
    }
#pragma omp for
    for (int c = 0; c < cols; ++c) {
      path(c, cols, rows, prev, cur);
      path((rows - 1) * cols + c, -cols, rows, prev, cur);
    }
  }
  return total;
}

std::optional<double> BestHypothesis(const float* cost, int count) {
  const int best = ArgMin(cost, count);
  if (best < 0) return std::nullopt;
  return best + ParabolaOffset(cost, count, best);
}

namespace {

// Textureless or unmatched vertices take the mean inverse depth of their
// known neighbours, growing inwards from the known ones. False if none is known.
bool FillFromNeighbours(cv::Mat& inverse_depth, cv::Mat& known) {
  if (cv::countNonZero(known) == 0) return false;
  for (bool changed = true; changed;) {
    changed = false;
    cv::Mat next = known.clone();
    for (int row = 0; row < known.rows; ++row) {
      for (int col = 0; col < known.cols; ++col) {
        if (known.at<uchar>(row, col)) continue;
        double sum = 0;
        int n = 0;
        for (const auto& [dr, dc] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
          const int rr = row + dr, cc = col + dc;
          if (rr < 0 || cc < 0 || rr >= known.rows || cc >= known.cols) continue;
          if (!known.at<uchar>(rr, cc)) continue;
          sum += inverse_depth.at<double>(rr, cc);
          ++n;
        }
        if (n == 0) continue;
        inverse_depth.at<double>(row, col) = sum / n;
        next.at<uchar>(row, col) = 1;
        changed = true;
      }
    }
    known = next;
  }
  return true;
}

// Per-pixel depth from the vertex grid's inverse depth, by InterpolateCell.
cv::Mat RasterizeMesh(const cv::Mat& inverse_depth, const std::vector<double>& xs,
                      const std::vector<double>& ys, int width, int height) {
  cv::Mat depth(height, width, CV_32FC1);
#pragma omp parallel for
  for (int r = 0; r < height; ++r) {
    const double y = r + 0.5;
    const int gy =
        std::clamp(static_cast<int>(std::upper_bound(ys.begin(), ys.end(), y) - ys.begin()) - 1, 0,
                   static_cast<int>(ys.size()) - 2);
    const double v = std::clamp((y - ys[gy]) / (ys[gy + 1] - ys[gy]), 0.0, 1.0);
    const double* top = inverse_depth.ptr<double>(gy);
    const double* bottom = inverse_depth.ptr<double>(gy + 1);
    int gx = 0;
    for (int c = 0; c < width; ++c) {
      const double x = c + 0.5;
      while (gx + 2 < static_cast<int>(xs.size()) && x > xs[gx + 1]) ++gx;
      const double u = std::clamp((x - xs[gx]) / (xs[gx + 1] - xs[gx]), 0.0, 1.0);
      const double s = InterpolateCell(top[gx], top[gx + 1], bottom[gx], bottom[gx + 1], u, v);
      depth.at<float>(r, c) = s > 0 ? static_cast<float>(1.0 / s) : 0.0f;
    }
  }
  return depth;
}

// The indices 0, stride, 2 stride, ... and the last of an axis of n entries.
std::vector<int> CoarseIndices(int n, int stride) {
  std::vector<int> out;
  for (int i = 0; i < n - 1; i += stride) out.push_back(i);
  out.push_back(n - 1);
  return out;
}

// The fine vertex grid's pixel positions (every min_step pixels).
struct Grid {
  std::vector<double> xs, ys;
  int cols() const { return static_cast<int>(xs.size()); }
  int rows() const { return static_cast<int>(ys.size()); }
};

// One level of the refinement: the fine indices of its vertices along each
// axis, and which of its cells may split (by their top-left fine vertex).
struct Level {
  std::vector<int> x, y;
  cv::Mat splits;  // CV_8U over the fine grid
};

bool HasGap(const std::vector<int>& axis) {
  for (size_t i = 1; i < axis.size(); ++i) {
    if (axis[i] - axis[i - 1] >= 2) return true;
  }
  return false;
}

// The axis with the midpoints of its gaps.
std::vector<int> Split(const std::vector<int>& axis) {
  std::vector<int> out;
  for (size_t i = 0; i + 1 < axis.size(); ++i) {
    out.push_back(axis[i]);
    if (axis[i + 1] - axis[i] >= 2) out.push_back((axis[i] + axis[i + 1]) / 2);
  }
  out.push_back(axis.back());
  return out;
}

// The coarse grid's inverse depth (level.y x level.x vertices): every vertex
// searched over the whole range (the textureless ones not, and counted), the
// cost volume aggregated semi-globally, or without aggregation each vertex's
// winner with the undecided ones filled from their neighbours.
cv::Mat SearchCoarseGrid(const Searcher& searcher, const RenderOptions& options, const Grid& grid,
                         const Level& level, int* textureless_count) {
  const int rows = static_cast<int>(level.y.size()), cols = static_cast<int>(level.x.size());
  const int samples = options.depth_samples;
  const double first = searcher.Parameter(searcher.s_min());
  const double delta = (searcher.Parameter(searcher.s_max()) - first) / (samples - 1);
  std::vector<float> cost(static_cast<size_t>(rows) * cols * samples);
  cv::Mat known(rows, cols, CV_8U, cv::Scalar(0));  // searched and matched
  int textureless = 0;
#pragma omp parallel reduction(+ : textureless)
  {
    Searcher::Scratch scratch(searcher);
#pragma omp for schedule(dynamic, 1)
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        float* row_cost = &cost[(static_cast<size_t>(r) * cols + c) * samples];
        const Eigen::Vector2d pixel(grid.xs[level.x[c]], grid.ys[level.y[r]]);
        float flat = 1;  // no reference pair sees it: every hypothesis as bad
        if (searcher.Segments(pixel, scratch)) {
          if (searcher.Textureless(scratch)) {
            flat = 0;  // nothing to decide by: the neighbours will
            ++textureless;
          } else {
            searcher.Sweep(scratch, first, delta, samples, row_cost);
            if (ArgMin(row_cost, samples) >= 0) {
              known.at<uchar>(r, c) = 1;
              for (int i = 0; i < samples; ++i) row_cost[i] = std::min(row_cost[i], 1.0f);
              continue;
            }
          }
        }
        std::fill(row_cost, row_cost + samples, flat);
      }
    }
  }
  *textureless_count = textureless;
  std::vector<float> total;
  if (options.smoothness > 0) {
    const double px_per_sample =
        searcher.parallax() * (searcher.s_max() - searcher.s_min()) / (samples - 1);
    const float p2 = static_cast<float>(options.smoothness);
    const float p1 = static_cast<float>(p2 / 8 * px_per_sample);
    total = AggregateSemiGlobal(cost, rows, cols, samples, p1, p2);
    known.setTo(1);
  }
  const std::vector<float>& decide = options.smoothness > 0 ? total : cost;
  cv::Mat coarse(rows, cols, CV_64F);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const float* v = &decide[(static_cast<size_t>(r) * cols + c) * samples];
      const std::optional<double> best = BestHypothesis(v, samples);
      coarse.at<double>(r, c) =
          best ? searcher.InverseDepth(first + *best * delta) : searcher.s_min();
    }
  }
  if (!FillFromNeighbours(coarse, known)) {
    coarse.setTo(std::sqrt(searcher.s_min() * searcher.s_max()));  // a blank view: one plane
  }
  return coarse;
}

// One refinement level: the cells that split get their new vertices (edge
// midpoints and centre) searched over the depths of the cell's corners, one
// coarse sample wider each way, winner-take-all; the new vertices of the other
// cells are interpolated on the cell's triangles. Then `level` becomes the
// next one. Whether a cell splits is decided once, on the coarse grid (`first`,
// whose depth is aggregated, so smooth where the scene is): where the second
// difference of inverse depth through a corner, along a row or a column, or
// across the cell moves pixels by more than jump_px; its children split down to
// min_step. Deciding again on the refined vertices, searched alone and
// noisier, would split nearly everything.
void RefineLevel(const Searcher& searcher, const RenderOptions& options, const Grid& grid,
                 bool first, Level& level, cv::Mat& s, RenderResult::MeshStats& work) {
  const std::vector<int>& lx = level.x;
  const std::vector<int>& ly = level.y;
  const int lr = static_cast<int>(ly.size()), lc = static_cast<int>(lx.size());
  const int nx = grid.cols(), ny = grid.rows();
  auto at = [&](int r, int c) { return s.at<double>(ly[r], lx[c]); };
  auto moves = [&](double d) { return std::abs(d) * searcher.parallax() > options.jump_px; };
  cv::Mat jump(lr, lc, CV_8U, cv::Scalar(0));
  for (int r = 0; first && r < lr; ++r) {
    for (int c = 0; c < lc; ++c) {
      jump.at<uchar>(r, c) =
          (c > 0 && c + 1 < lc && moves(at(r, c - 1) - 2 * at(r, c) + at(r, c + 1))) ||
          (r > 0 && r + 1 < lr && moves(at(r - 1, c) - 2 * at(r, c) + at(r + 1, c)));
    }
  }
  cv::Mat want(ny, nx, CV_8U, cv::Scalar(0)), assigned(ny, nx, CV_8U, cv::Scalar(0));
  cv::Mat lo(ny, nx, CV_64F, cv::Scalar(1e300)), hi(ny, nx, CV_64F, cv::Scalar(-1e300));
  cv::Mat next_splits(ny, nx, CV_8U, cv::Scalar(0));
  for (int r = 0; r + 1 < lr; ++r) {
    for (int c = 0; c + 1 < lc; ++c) {
      const int x0 = lx[c], x1 = lx[c + 1], y0 = ly[r], y1 = ly[r + 1];
      const int mx = x1 - x0 >= 2 ? (x0 + x1) / 2 : -1, my = y1 - y0 >= 2 ? (y0 + y1) / 2 : -1;
      if (mx < 0 && my < 0) continue;
      const double s00 = at(r, c), s10 = at(r, c + 1), s01 = at(r + 1, c), s11 = at(r + 1, c + 1);
      const bool refine = first ? jump.at<uchar>(r, c) || jump.at<uchar>(r, c + 1) ||
                                      jump.at<uchar>(r + 1, c) || jump.at<uchar>(r + 1, c + 1) ||
                                      moves(s00 + s11 - s10 - s01)
                                : level.splits.at<uchar>(y0, x0) != 0;
      const double cell_lo = std::min({s00, s10, s01, s11});
      const double cell_hi = std::max({s00, s10, s01, s11});
      auto visit = [&](int x, int y) {
        if (x < 0 || y < 0) return;
        if (!assigned.at<uchar>(y, x)) {
          const double u = (grid.xs[x] - grid.xs[x0]) / (grid.xs[x1] - grid.xs[x0]);
          const double v = (grid.ys[y] - grid.ys[y0]) / (grid.ys[y1] - grid.ys[y0]);
          s.at<double>(y, x) = InterpolateCell(s00, s10, s01, s11, u, v);
          assigned.at<uchar>(y, x) = 1;
        }
        if (!refine) return;
        want.at<uchar>(y, x) = 1;
        lo.at<double>(y, x) = std::min(lo.at<double>(y, x), cell_lo);
        hi.at<double>(y, x) = std::max(hi.at<double>(y, x), cell_hi);
      };
      visit(mx, y0);
      visit(mx, y1);
      visit(x0, my);
      visit(x1, my);
      if (mx >= 0 && my >= 0) visit(mx, my);
      if (!refine) continue;
      for (int x : {x0, mx}) {
        for (int y : {y0, my}) {
          if (x >= 0 && y >= 0) next_splits.at<uchar>(y, x) = 1;
        }
      }
    }
  }
  std::vector<std::pair<int, int>> to_search;
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      if (want.at<uchar>(y, x)) to_search.emplace_back(x, y);
    }
  }
  const int samples = options.refine_samples;
  const double margin = (searcher.s_max() - searcher.s_min()) / (options.depth_samples - 1);
  int skipped = 0, searched = 0;
#pragma omp parallel reduction(+ : skipped, searched)
  {
    Searcher::Scratch scratch(searcher);
    std::vector<float> cost(samples);
#pragma omp for schedule(dynamic, 16)
    for (size_t i = 0; i < to_search.size(); ++i) {
      const auto [x, y] = to_search[i];
      if (!searcher.Segments(Eigen::Vector2d(grid.xs[x], grid.ys[y]), scratch)) continue;
      if (searcher.Textureless(scratch)) {  // keeps its interpolation
        ++skipped;
        continue;
      }
      const double from =
          searcher.Parameter(std::max(searcher.s_min(), lo.at<double>(y, x) - margin));
      const double to =
          searcher.Parameter(std::min(searcher.s_max(), hi.at<double>(y, x) + margin));
      const double step = (to - from) / (samples - 1);
      searcher.Sweep(scratch, from, step, samples, cost.data());
      const std::optional<double> best = BestHypothesis(cost.data(), samples);
      if (!best) continue;  // no pair sees it: the interpolation stays
      ++searched;
      s.at<double>(y, x) = searcher.InverseDepth(from + *best * step);
    }
  }
  work.refined += searched;
  work.textureless += skipped;
  work.interpolated += cv::countNonZero(assigned) - static_cast<int>(to_search.size());
  level = {Split(lx), Split(ly), next_splits};
}

}  // namespace

cv::Mat EpipolarMeshDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                          const RenderOptions& options, RenderResult::MeshStats* stats) {
  const int width = target.width(), height = target.height();
  const DepthRange& range = options.depth_range;
  if (std::all_of(refs.begin(), refs.end(), [&](const ReferenceView& ref) {
        return EpipolarGeometry(target, ref.camera).centres_coincide();
      })) {
    // A pure rotation: every depth maps alike, nothing to search. The plane.
    if (stats != nullptr) *stats = {};
    return cv::Mat(height, width, CV_32FC1, cv::Scalar(std::sqrt(range.near * range.far)));
  }
  const Searcher searcher(target, refs, options);
  const int min_step = options.min_step;
  const Grid grid{GridAxis(width, min_step), GridAxis(height, min_step)};
  cv::Mat s(grid.rows(), grid.cols(), CV_64F, cv::Scalar(0.0));  // inverse depth per fine vertex

  // The coarse grid: every vertex searched over the whole range.
  const int stride = options.mesh_step / min_step;
  Level level{CoarseIndices(grid.cols(), stride), CoarseIndices(grid.rows(), stride),
              cv::Mat(grid.rows(), grid.cols(), CV_8U, cv::Scalar(1))};
  int textureless = 0;
  const cv::Mat coarse = SearchCoarseGrid(searcher, options, grid, level, &textureless);
  for (size_t r = 0; r < level.y.size(); ++r) {
    for (size_t c = 0; c < level.x.size(); ++c) {
      s.at<double>(level.y[r], level.x[c]) =
          coarse.at<double>(static_cast<int>(r), static_cast<int>(c));
    }
  }
  RenderResult::MeshStats work{coarse.rows * coarse.cols, textureless, 0, 0};

  // Refinement: split the coarse cells where depth jumps, down to min_step.
  for (bool first = true; HasGap(level.x) || HasGap(level.y); first = false) {
    RefineLevel(searcher, options, grid, first, level, s, work);
  }
  if (stats != nullptr) *stats = work;
  return RasterizeMesh(s, grid.xs, grid.ys, width, height);
}

std::optional<InverseDepthPlane> ProbeScenePlane(const Camera& target,
                                                 const std::vector<ReferenceView>& refs,
                                                 const RenderOptions& options,
                                                 double* residual_px) {
  const Searcher searcher(target, refs, options);
  if (!(searcher.parallax() > 0)) return std::nullopt;
  const int step = std::max(8, std::max(target.width(), target.height()) / 8);
  const std::vector<double> xs = GridAxis(target.width(), step),
                            ys = GridAxis(target.height(), step);
  const int samples = options.depth_samples;
  const double first = searcher.Parameter(searcher.s_min());
  const double delta = (searcher.Parameter(searcher.s_max()) - first) / (samples - 1);
  std::vector<Eigen::Vector3d> probes;  // x, y, inverse depth
  Searcher::Scratch scratch(searcher);
  std::vector<float> cost(samples);
  for (double y : ys) {
    for (double x : xs) {
      if (!searcher.Segments(Eigen::Vector2d(x, y), scratch) || searcher.Textureless(scratch)) {
        continue;
      }
      searcher.Sweep(scratch, first, delta, samples, cost.data());
      const std::optional<double> best = BestHypothesis(cost.data(), samples);
      if (!best) continue;
      const double p = first + *best * delta;
      probes.emplace_back(x, y, searcher.InverseDepth(p));
    }
  }
  constexpr size_t kMinProbes = 12;
  if (probes.size() < kMinProbes) return std::nullopt;
  // Least squares, then again over the probes within a tolerance of the first
  // fit: one hypothesis step (what a probe can resolve), or jump_px if larger.
  const double px_per_sample =
      searcher.parallax() * (searcher.s_max() - searcher.s_min()) / (samples - 1);
  const double tolerance = std::max(options.jump_px, px_per_sample);
  InverseDepthPlane plane;
  std::vector<double> residuals;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::MatrixXd a(probes.size(), 3);
    Eigen::VectorXd b(probes.size());
    int n = 0;
    for (const Eigen::Vector3d& p : probes) {
      if (pass == 1 && std::abs(plane.At(p.x(), p.y()) - p.z()) * searcher.parallax() > tolerance) {
        continue;
      }
      a.row(n) << p.x(), p.y(), 1.0;
      b(n++) = p.z();
    }
    if (n < static_cast<int>(kMinProbes)) return std::nullopt;
    const Eigen::Vector3d fit = a.topRows(n).colPivHouseholderQr().solve(b.head(n));
    plane = {fit.x(), fit.y(), fit.z()};
  }
  for (const Eigen::Vector3d& p : probes) {
    residuals.push_back(std::abs(plane.At(p.x(), p.y()) - p.z()) * searcher.parallax());
  }
  std::sort(residuals.begin(), residuals.end());
  const double p90 = residuals[residuals.size() * 9 / 10];
  if (residual_px != nullptr) *residual_px = p90;
  if (!(p90 <= tolerance)) return std::nullopt;
  return plane;
}

cv::Mat PlaneDepthMap(const InverseDepthPlane& plane, int width, int height) {
  cv::Mat depth(height, width, CV_32FC1);
  for (int r = 0; r < height; ++r) {
    float* row = depth.ptr<float>(r);
    for (int c = 0; c < width; ++c) {
      const double s = plane.At(c + 0.5, r + 0.5);
      row[c] = s > 0 && std::isfinite(1.0 / s) ? static_cast<float>(1.0 / s) : 0.0f;
    }
  }
  return depth;
}

}  // namespace ibr
