#include "render/reference_depth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include <glog/logging.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_format.h"
#include "common/status.h"
#include "render/internal/sampling.h"

namespace ibr {
namespace {

// Costs live in the volume as 16-bit integers: cost in [0, 1] times kScale.
// A path's aggregated cost stays under kScale + p2, so the sum of 8 paths fits.
constexpr int kScale = 1024;
constexpr int kPaths = 8;
// A neighbour that does not see a pixel at a depth counts this (the worst).
constexpr float kUnseen = 1.0f;
// What a pixel without texture costs at every depth: no information, so that
// the aggregation carries its neighbours' depth into it.
constexpr float kNoInformation = 0.5f;

absl::Status Rule(bool ok, const char* field, const std::string& rule) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrFormat("ReferenceDepthOptions.%s: %s", field, rule));
}

// neighbour_from_reference, and the homography of the reference's plane z = d
// (its optical axis) into the neighbour: K_n (R + t e3^T / d) K_r^-1.
struct PlaneHomographies {
  PlaneHomographies(const Camera& reference, const Camera& neighbour) {
    const Rigid3d n_from_r = neighbour.cam_from_world() * reference.cam_from_world().Inverse();
    rotation = n_from_r.rotation.toRotationMatrix();
    translation = n_from_r.translation;
    k_n = neighbour.intrinsics().K();
    k_r_inv = reference.intrinsics().K().inverse();
  }
  Eigen::Matrix3d At(double depth) const {
    Eigen::Matrix3d m = rotation;
    m.col(2) += translation / depth;
    return k_n * m * k_r_inv;
  }
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  Eigen::Matrix3d k_n, k_r_inv;
};

// The inverse depths searched: uniform between 1/far and 1/near, as many as
// make one step move the widest neighbour's pixels by `step_px` at the
// reference's centre.
std::vector<double> InverseDepths(const std::vector<DepthView>& views, int index,
                                  const std::vector<int>& neighbours,
                                  const ReferenceDepthOptions& options) {
  const DepthView& ref = views[index];
  const Eigen::Vector2d centre(ref.camera.width() / 2.0, ref.camera.height() / 2.0);
  double parallax = 0;
  for (int n : neighbours) {
    const Camera& other = views[n].camera;
    const auto near = other.ImgFromWorld(ref.camera.WorldFromImg(centre, ref.depth_range.near));
    const auto far = other.ImgFromWorld(ref.camera.WorldFromImg(centre, ref.depth_range.far));
    if (near && far) parallax = std::max(parallax, (*near - *far).norm());
  }
  const double steps = std::min(std::ceil(parallax / options.plane_step_px) + 1,
                                static_cast<double>(options.max_planes));
  const int planes = std::max(static_cast<int>(steps), options.min_planes);
  const double s_far = 1.0 / ref.depth_range.far, s_near = 1.0 / ref.depth_range.near;
  std::vector<double> s(planes);
  for (int i = 0; i < planes; ++i) s[i] = s_far + (s_near - s_far) * i / (planes - 1);
  return s;
}

// Window means of the reference's grey image and its variance, the parts of
// ZNCC that do not depend on the hypothesis. Grey is centred on 128 first so
// that E[x^2] - E[x]^2 keeps its precision in float.
struct WindowStats {
  cv::Mat centred, mean, variance;
};

WindowStats StatsOf(const cv::Mat& grey, int window) {
  WindowStats s;
  grey.convertTo(s.centred, CV_32F, 1.0, -128.0);
  const cv::Size size(window, window);
  cv::Mat square;
  cv::boxFilter(s.centred, s.mean, CV_32F, size, {-1, -1}, true, cv::BORDER_REFLECT);
  cv::boxFilter(s.centred.mul(s.centred), square, CV_32F, size, {-1, -1}, true,
                cv::BORDER_REFLECT);
  s.variance = square - s.mean.mul(s.mean);
  return s;
}

// The images one neighbour's cost goes through, kept from plane to plane so
// that the sweep allocates nothing.
struct NeighbourBuffers {
  cv::Mat warped, product, mean, square, cross, cost;
};

// The warped neighbour's window mean and mean square, and its mean product
// with the reference's centred grey, over `window` x `window` windows (box
// filters), into buffers.mean, .square and .cross.
void WindowMoments(const WindowStats& ref, int window, NeighbourBuffers& buffers) {
  const cv::Size box(window, window);
  const cv::Mat& warped = buffers.warped;
  cv::boxFilter(warped, buffers.mean, CV_32F, box, {-1, -1}, true, cv::BORDER_REFLECT);
  cv::multiply(warped, warped, buffers.product);
  cv::boxFilter(buffers.product, buffers.square, CV_32F, box, {-1, -1}, true, cv::BORDER_REFLECT);
  cv::multiply(warped, ref.centred, buffers.product);
  cv::boxFilter(buffers.product, buffers.cross, CV_32F, box, {-1, -1}, true, cv::BORDER_REFLECT);
}

// (1 - ZNCC) / 2 of the reference's windows against one warped neighbour,
// kUnseen where the neighbour does not see the pixel's point at this depth
// (behind it, or its window outside the neighbour's image). Leaves it in
// buffers.cost.
void NeighbourCost(const WindowStats& ref, const cv::Mat& grey, const Eigen::Matrix3d& h,
                   int window, NeighbourBuffers& buffers) {
  const cv::Size size = ref.centred.size();
  cv::Mat& warped = buffers.warped;
  cv::warpPerspective(grey, warped, ToOpenCvHomography(h), size,
                      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  WindowMoments(ref, window, buffers);
  const cv::Mat& mean = buffers.mean;
  const cv::Mat& square = buffers.square;
  const cv::Mat& cross = buffers.cross;
  cv::Mat* cost = &buffers.cost;
  cost->create(size, CV_32FC1);
  const double margin = window / 2 + 1;
  const double max_x = grey.cols - margin, max_y = grey.rows - margin;
  // Where each pixel lands, stepped along the row: the homogeneous point is
  // linear in the column.
  const Eigen::Vector3d step_c = h.col(0);
  for (int r = 0; r < size.height; ++r) {
    const float* mr = ref.mean.ptr<float>(r);
    const float* vr = ref.variance.ptr<float>(r);
    const float* mw = mean.ptr<float>(r);
    const float* sw = square.ptr<float>(r);
    const float* cw = cross.ptr<float>(r);
    float* out = cost->ptr<float>(r);
    Eigen::Vector3d p = h * Eigen::Vector3d(0.5, r + 0.5, 1.0);
    for (int c = 0; c < size.width; ++c, p += step_c) {
      if (!(p.z() > 0)) {
        out[c] = kUnseen;
        continue;
      }
      const double x = p.x() / p.z(), y = p.y() / p.z();
      if (!(x >= margin && y >= margin && x <= max_x && y <= max_y)) {
        out[c] = kUnseen;
        continue;
      }
      const float var_w = sw[c] - mw[c] * mw[c];
      const float covariance = cw[c] - mr[c] * mw[c];
      const float denominator = std::sqrt(std::max(vr[c], 0.0f) * std::max(var_w, 0.0f));
      // A flat window in the neighbour against a textured one: no match.
      const float zncc = denominator > 1e-3f ? covariance / denominator : -1.0f;
      out[c] = 0.5f * (1.0f - std::clamp(zncc, -1.0f, 1.0f));
    }
  }
}

// The cost volume, laid out [pixel][plane] so that the aggregation's inner
// loop runs over contiguous planes.
struct CostVolume {
  int width = 0, height = 0, planes = 0;
  std::vector<uint16_t> cost;
  uint16_t* At(int r, int c) { return &cost[(static_cast<size_t>(r) * width + c) * planes]; }
  const uint16_t* At(int r, int c) const {
    return &cost[(static_cast<size_t>(r) * width + c) * planes];
  }
};

// Per pixel, the mean of the `best_of` lowest neighbour costs (kNoInformation
// where the reference has no texture), scaled into `out`.
void CombineNeighbours(const std::vector<NeighbourBuffers>& buffers, int best_of,
                       const cv::Mat& textured, uint16_t* out) {
  const int k = static_cast<int>(buffers.size());
  const int width = textured.cols;
  for (int r = 0; r < textured.rows; ++r) {
    const uint8_t* has_texture = textured.ptr<uint8_t>(r);
    for (int c = 0; c < width; ++c) {
      float value = kNoInformation;
      if (has_texture[c]) {
        // Insertion into a short sorted list (k <= 16).
        std::array<float, 16> lowest;
        int held = 0;
        for (int j = 0; j < k; ++j) {
          const float v = buffers[j].cost.ptr<float>(r)[c];
          int at = std::min(held, best_of - 1);
          if (held == best_of && v >= lowest[at]) continue;
          while (at > 0 && lowest[at - 1] > v) {
            lowest[at] = lowest[at - 1];
            --at;
          }
          lowest[at] = v;
          held = std::min(held + 1, best_of);
        }
        float total = 0;
        for (int j = 0; j < best_of; ++j) total += lowest[j];
        value = total / static_cast<float>(best_of);
      }
      out[static_cast<size_t>(r) * width + c] = static_cast<uint16_t>(value * kScale + 0.5f);
    }
  }
}

// Steps 1 and 2: for each plane, each neighbour's ZNCC cost; per pixel the
// mean of the best `best_of`.
CostVolume BuildCostVolume(const std::vector<DepthView>& views, int index,
                           const std::vector<int>& neighbours, const std::vector<double>& s,
                           const WindowStats& stats, const cv::Mat& textured,
                           const ReferenceDepthOptions& options) {
  const DepthView& ref = views[index];
  CostVolume volume{ref.camera.width(), ref.camera.height(), static_cast<int>(s.size()), {}};
  volume.cost.resize(static_cast<size_t>(volume.width) * volume.height * volume.planes);
  std::vector<PlaneHomographies> homographies;
  std::vector<cv::Mat> centred;
  for (int n : neighbours) {
    homographies.emplace_back(ref.camera, views[n].camera);
    cv::Mat g;
    views[n].grey.convertTo(g, CV_32F, 1.0, -128.0);
    centred.push_back(g);
  }
  const int k = static_cast<int>(neighbours.size());
  const int best_of = std::min(options.best_of, k);
  // Planes go into the volume a chunk at a time, so that each pixel's slot
  // of the [pixel][plane] layout is written kChunk planes at once rather than
  // the whole volume streamed through the cache once per plane. The planes
  // of a chunk are shared out over the threads (one parallel region per
  // chunk: many small regions cost more than they gain on a busy machine).
  constexpr int kChunk = 16;
  const size_t pixels = static_cast<size_t>(volume.width) * volume.height;
  std::vector<uint16_t> chunk(pixels * kChunk);
  for (int first = 0; first < volume.planes; first += kChunk) {
    const int count = std::min(kChunk, volume.planes - first);
#pragma omp parallel
    {
      std::vector<NeighbourBuffers> buffers(k);
#pragma omp for schedule(dynamic, 1)
      for (int i = 0; i < count; ++i) {
        for (int j = 0; j < k; ++j) {
          NeighbourCost(stats, centred[j], homographies[j].At(1.0 / s[first + i]),
                        options.window, buffers[j]);
        }
        CombineNeighbours(buffers, best_of, textured, &chunk[pixels * i]);
      }
    }
#pragma omp parallel for schedule(static)
    for (int r = 0; r < volume.height; ++r) {
      for (int c = 0; c < volume.width; ++c) {
        const size_t p = static_cast<size_t>(r) * volume.width + c;
        uint16_t* slot = volume.At(r, c) + first;
        for (int i = 0; i < count; ++i) slot[i] = chunk[pixels * i + p];
      }
    }
  }
  return volume;
}

// One path of semi-global aggregation, added into `sum`: L(p, d) = C(p, d) +
// min(L(p-r, d), L(p-r, d+-1) + p1, min L(p-r) + p2) - min L(p-r).
void AggregatePath(const CostVolume& volume, int dx, int dy, uint16_t p1, uint16_t p2,
                   std::vector<uint16_t>& sum) {
  const int w = volume.width, h = volume.height, d = volume.planes;
  // Step along one line of the path: `previous` holds L at the predecessor
  // (empty at the line's start), `current` gets L at (r, c).
  // `previous` and `current` hold L at index 1..d, with a large value at 0
  // and d + 1 so that the inner loop needs no bounds test (and vectorises).
  constexpr uint16_t kHigh = 0x3FFF;
  auto step = [&](int r, int c, const uint16_t* previous, uint16_t* current) {
    const uint16_t* cost = volume.At(r, c);
    uint16_t* total = &sum[(static_cast<size_t>(r) * w + c) * d];
    current[0] = current[d + 1] = kHigh;
    if (previous == nullptr) {
      for (int i = 0; i < d; ++i) {
        current[i + 1] = cost[i];
        total[i] = static_cast<uint16_t>(total[i] + cost[i]);
      }
      return;
    }
    uint16_t lowest = kHigh;
    for (int i = 1; i <= d; ++i) lowest = std::min(lowest, previous[i]);
    const uint16_t jump = static_cast<uint16_t>(lowest + p2);
    for (int i = 0; i < d; ++i) {
      const uint16_t side =
          static_cast<uint16_t>(std::min(previous[i], previous[i + 2]) + p1);
      const uint16_t best = std::min(std::min(previous[i + 1], side), jump);
      current[i + 1] = static_cast<uint16_t>(cost[i] + best - lowest);
      total[i] = static_cast<uint16_t>(total[i] + current[i + 1]);
    }
  };
  // The path's lines start where the step back leaves the image; every pixel
  // is on one line, so lines run in parallel without sharing a pixel.
  std::vector<std::pair<int, int>> starts;
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const int pr = r - dy, pc = c - dx;
      if (pr < 0 || pr >= h || pc < 0 || pc >= w) starts.push_back({r, c});
    }
  }
#pragma omp parallel
  {
    std::vector<uint16_t> a(d + 2), b(d + 2);
#pragma omp for schedule(dynamic, 8)
    for (size_t n = 0; n < starts.size(); ++n) {
      uint16_t *previous = nullptr, *current = a.data();
      for (auto [r, c] = starts[n]; r >= 0 && r < h && c >= 0 && c < w; r += dy, c += dx) {
        step(r, c, previous, current);
        previous = current;
        current = current == a.data() ? b.data() : a.data();
      }
    }
  }
}

// The views at half the size (only the reference and its neighbours get a
// grey image; the others keep just their camera): continuous image
// coordinates scale by the size ratio, so the intrinsics do too.
std::vector<DepthView> HalfSize(const std::vector<DepthView>& views, int index,
                                const std::vector<int>& neighbours) {
  std::vector<DepthView> half;
  half.reserve(views.size());
  for (const DepthView& v : views) {
    const Intrinsics& k = v.camera.intrinsics();
    const int w = std::max(1, k.width / 2), h = std::max(1, k.height / 2);
    const double sx = static_cast<double>(w) / k.width, sy = static_cast<double>(h) / k.height;
    half.push_back({Camera(Intrinsics{k.fx * sx, k.fy * sy, k.cx * sx, k.cy * sy, w, h},
                           v.camera.cam_from_world()),
                    cv::Mat(), v.depth_range});
  }
  auto shrink = [&](int i) {
    cv::resize(views[i].grey, half[i].grey,
               cv::Size(half[i].camera.width(), half[i].camera.height()), 0, 0, cv::INTER_AREA);
  };
  shrink(index);
  for (int n : neighbours) shrink(n);
  return half;
}

// (1 - ZNCC) / 2 of the reference's windows against one neighbour warped by
// a per-pixel inverse depth `s` (each pixel's sample taken where its own
// hypothesis puts it, so a window over a slanted surface matches without the
// fronto-parallel assumption); kUnseen where the neighbour does not see it.
// Leaves it in buffers.cost.
void PerPixelNeighbourCost(const WindowStats& ref, const cv::Mat& grey, const Camera& reference,
                           const Camera& neighbour, const cv::Mat& s, int window,
                           NeighbourBuffers& buffers, cv::Mat& map_x, cv::Mat& map_y) {
  // A pixel p at inverse depth s is seen at q ~ A p + s b in the neighbour
  // (the point (1/s) K_r^-1 p, scaled by s).
  const PlaneHomographies h(reference, neighbour);
  const Eigen::Matrix3d a = h.k_n * h.rotation * h.k_r_inv;
  const Eigen::Vector3d b = h.k_n * h.translation;
  const cv::Size size = s.size();
  map_x.create(size, CV_32FC1);
  map_y.create(size, CV_32FC1);
  cv::Mat seen(size, CV_8UC1);
  const double margin = window / 2 + 1;
  const double max_x = grey.cols - margin, max_y = grey.rows - margin;
  for (int r = 0; r < size.height; ++r) {
    const float* sr = s.ptr<float>(r);
    float* mx = map_x.ptr<float>(r);
    float* my = map_y.ptr<float>(r);
    uint8_t* ok = seen.ptr<uint8_t>(r);
    Eigen::Vector3d p = a * Eigen::Vector3d(0.5, r + 0.5, 1.0);
    for (int c = 0; c < size.width; ++c, p += a.col(0)) {
      const Eigen::Vector3d q = p + static_cast<double>(sr[c]) * b;
      const double x = q.x() / q.z(), y = q.y() / q.z();
      ok[c] = q.z() > 0 && x >= margin && y >= margin && x <= max_x && y <= max_y;
      // OpenCV's remap puts pixel centres at integers.
      mx[c] = ok[c] ? static_cast<float>(x - 0.5) : -1.0f;
      my[c] = ok[c] ? static_cast<float>(y - 0.5) : -1.0f;
    }
  }
  cv::Mat& warped = buffers.warped;
  cv::remap(grey, warped, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  WindowMoments(ref, window, buffers);
  buffers.cost.create(size, CV_32FC1);
  for (int r = 0; r < size.height; ++r) {
    const float* mr = ref.mean.ptr<float>(r);
    const float* vr = ref.variance.ptr<float>(r);
    const float* mw = buffers.mean.ptr<float>(r);
    const float* sw = buffers.square.ptr<float>(r);
    const float* cw = buffers.cross.ptr<float>(r);
    const uint8_t* ok = seen.ptr<uint8_t>(r);
    float* out = buffers.cost.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) {
      const float var_w = sw[c] - mw[c] * mw[c];
      const float covariance = cw[c] - mr[c] * mw[c];
      const float denominator = std::sqrt(std::max(vr[c], 0.0f) * std::max(var_w, 0.0f));
      const float zncc = denominator > 1e-3f ? covariance / denominator : -1.0f;
      out[c] = ok[c] ? 0.5f * (1.0f - std::clamp(zncc, -1.0f, 1.0f)) : kUnseen;
    }
  }
}

// Per pixel, the mean of the `best_of` lowest neighbour costs of the
// hypotheses `s` (CV_32FC1 of the reference's size), into `cost`.
void HypothesisCost(const std::vector<DepthView>& views, int index,
                    const std::vector<int>& neighbours, const WindowStats& stats,
                    const std::vector<cv::Mat>& centred, const cv::Mat& s,
                    const ReferenceDepthOptions& options, cv::Mat& cost) {
  const int k = static_cast<int>(neighbours.size());
  std::vector<NeighbourBuffers> buffers(k);
#pragma omp parallel for schedule(dynamic, 1)
  for (int j = 0; j < k; ++j) {
    cv::Mat map_x, map_y;
    PerPixelNeighbourCost(stats, centred[j], views[index].camera, views[neighbours[j]].camera, s,
                          options.window, buffers[j], map_x, map_y);
  }
  const int best_of = std::min(options.best_of, k);
  cost.create(s.size(), CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < s.rows; ++r) {
    float* out = cost.ptr<float>(r);
    for (int c = 0; c < s.cols; ++c) {
      std::array<float, 16> v;
      for (int j = 0; j < k; ++j) v[j] = buffers[j].cost.ptr<float>(r)[c];
      std::partial_sort(v.begin(), v.begin() + best_of, v.begin() + k);
      float total = 0;
      for (int j = 0; j < best_of; ++j) total += v[j];
      out[c] = total / static_cast<float>(best_of);
    }
  }
}

// Full-resolution refinement of an inverse depth `s` upsampled from the half
// size (after the propagation of PatchMatch stereo, Bleyer et al. 2011, and
// the coarse-to-fine search of multi-resolution stereo): first each pixel
// tries the hypotheses of the pixels `window` away left, right, above and
// below (where the coarse map smeared an edge, the right side's depth is
// there), then `refine_steps` plane steps either side of its own, a
// parabola through the best and its two neighbours giving the sub-step, then
// a 3x3 median. Every hypothesis is scored by the same ZNCC as the sweep;
// textureless pixels keep what they had. Returns the best ZNCC per pixel,
// -1 where the median moved the pixel by more than a plane step.
cv::Mat RefineInverseDepth(const std::vector<DepthView>& views, int index,
                           const std::vector<int>& neighbours, const WindowStats& stats,
                           const cv::Mat& textured, double step,
                           const ReferenceDepthOptions& options, cv::Mat& s) {
  std::vector<cv::Mat> centred;
  for (int n : neighbours) {
    cv::Mat g;
    views[n].grey.convertTo(g, CV_32F, 1.0, -128.0);
    centred.push_back(g);
  }
  const DepthView& ref = views[index];
  const float s_lo = static_cast<float>(1.0 / ref.depth_range.far);
  const float s_hi = static_cast<float>(1.0 / ref.depth_range.near);
  cv::Mat best_cost, cost, candidate;
  HypothesisCost(views, index, neighbours, stats, centred, s, options, best_cost);
  // Propagation: the hypotheses `window` pixels away (the border replicated).
  const int d = options.window;
  for (const auto& [dx, dy] : {std::pair{d, 0}, {-d, 0}, {0, d}, {0, -d}}) {
    const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, -dx, 0, 1, -dy);
    cv::warpAffine(s, candidate, shift, s.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
    HypothesisCost(views, index, neighbours, stats, centred, candidate, options, cost);
    const cv::Mat better = (cost < best_cost) & textured;
    candidate.copyTo(s, better);
    cost.copyTo(best_cost, better);
  }
  // Steps either side, then the parabola.
  cv::Mat zncc(s.size(), CV_32FC1);
  auto search = [&](int n, double h) {
    std::vector<cv::Mat> costs(2 * n + 1);
    best_cost.copyTo(costs[n]);
    for (int i = -n; i <= n; ++i) {
      if (i == 0) continue;
      candidate = s + static_cast<double>(i) * h;
      HypothesisCost(views, index, neighbours, stats, centred, candidate, options, costs[i + n]);
    }
#pragma omp parallel for schedule(static)
    for (int r = 0; r < s.rows; ++r) {
      float* sr = s.ptr<float>(r);
      float* zr = zncc.ptr<float>(r);
      const uint8_t* has_texture = textured.ptr<uint8_t>(r);
      for (int c = 0; c < s.cols; ++c) {
        int best = n;
        for (int i = 0; i <= 2 * n; ++i) {
          if (costs[i].at<float>(r, c) < costs[best].at<float>(r, c)) best = i;
        }
        const float b = costs[best].at<float>(r, c);
        zr[c] = 1.0f - 2.0f * b;
        if (!has_texture[c]) continue;
        double offset = 0;
        if (best > 0 && best < 2 * n) {
          const double a = costs[best - 1].at<float>(r, c), e = costs[best + 1].at<float>(r, c);
          const double curvature = a - 2 * b + e;
          if (curvature > 0) offset = std::clamp(0.5 * (a - e) / curvature, -0.5, 0.5);
        }
        sr[c] = std::clamp(static_cast<float>(sr[c] + (best - n + offset) * h), s_lo, s_hi);
      }
    }
  };
  search(options.refine_steps, step);
  // The per-pixel choice has no smoothness term: a 3x3 median removes its
  // isolated outliers (edges and ramps pass through it), and a pixel that
  // was more than a plane step off its median is not trusted.
  cv::Mat median;
  cv::medianBlur(s, median, 3);
  zncc.setTo(-1.0f, cv::abs(s - median) > step);
  median.copyTo(s, textured);
  return zncc;
}

}  // namespace

absl::Status ReferenceDepthOptions::Validate() const {
  for (const absl::Status& s : {
           Rule(neighbours >= 1 && neighbours <= 16, "neighbours",
                absl::StrFormat("must be in [1, 16] (got %d)", neighbours)),
           Rule(best_of >= 1 && best_of <= neighbours, "best_of",
                absl::StrFormat("must be in [1, neighbours = %d] (got %d)", neighbours, best_of)),
           Rule(min_planes >= 2, "min_planes",
                absl::StrFormat("must be at least 2 (got %d)", min_planes)),
           Rule(max_planes >= min_planes && max_planes <= 1024, "max_planes",
                absl::StrFormat("must be in [min_planes = %d, 1024] (got %d)", min_planes,
                                max_planes)),
           Rule(plane_step_px > 0 && std::isfinite(plane_step_px), "plane_step_px",
                absl::StrFormat("must be positive (got %g)", plane_step_px)),
           Rule(window >= 3 && window <= 31 && window % 2 == 1, "window",
                absl::StrFormat("must be odd and in [3, 31] (got %d)", window)),
           Rule(min_texture >= 0, "min_texture",
                absl::StrFormat("must not be negative (got %g)", min_texture)),
           Rule(min_zncc >= -1 && min_zncc < 1, "min_zncc",
                absl::StrFormat("must be in [-1, 1) (got %g)", min_zncc)),
           Rule(p1 >= 0 && p1 <= 1, "p1", absl::StrFormat("must be in [0, 1] (got %g)", p1)),
           Rule(p2 >= p1 && p2 <= 4, "p2",
                absl::StrFormat("must be in [p1 = %g, 4] (got %g)", p1, p2)),
           Rule(consistency_depth > 0, "consistency_depth",
                absl::StrFormat("must be positive (got %g)", consistency_depth)),
           Rule(consistency_px > 0, "consistency_px",
                absl::StrFormat("must be positive (got %g)", consistency_px)),
           Rule(min_consistent >= 0 && min_consistent <= neighbours, "min_consistent",
                absl::StrFormat("must be in [0, neighbours = %d] (got %d)", neighbours,
                                min_consistent)),
           Rule(coarse_levels >= 0 && coarse_levels <= 4, "coarse_levels",
                absl::StrFormat("must be in [0, 4] (got %d)", coarse_levels)),
           Rule(refine_steps >= 1 && refine_steps <= 8, "refine_steps",
                absl::StrFormat("must be in [1, 8] (got %d)", refine_steps)),
       }) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

std::vector<int> SelectDepthNeighbours(const std::vector<DepthView>& views, int index,
                                       int count) {
  const Camera& ref = views[index].camera;
  const DepthRange& range = views[index].depth_range;
  const Eigen::Vector3d centre = ref.Center();
  const Eigen::Vector3d focus =
      ref.WorldFromImg(Eigen::Vector2d(ref.width() / 2.0, ref.height() / 2.0),
                       std::sqrt(range.near * range.far));
  const Eigen::Vector3d forward =
      ref.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
  constexpr double kBestAngle = 12.0 * M_PI / 180.0;
  std::vector<std::pair<double, int>> scored;
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    if (i == index) continue;
    const Camera& other = views[i].camera;
    const auto seen = other.ImgFromWorld(focus);
    if (!seen || !other.InImage(*seen)) continue;
    const Eigen::Vector3d other_forward =
        other.cam_from_world().rotation.conjugate() * Eigen::Vector3d::UnitZ();
    if (forward.dot(other_forward) < std::cos(60.0 * M_PI / 180.0)) continue;
    const Eigen::Vector3d a = (centre - focus).normalized(),
                          b = (other.Center() - focus).normalized();
    const double angle = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
    if (angle < 1e-6) continue;  // the same centre: no parallax at all
    scored.push_back({std::abs(std::log(angle / kBestAngle)), i});
  }
  std::sort(scored.begin(), scored.end());
  std::vector<int> best;
  for (size_t i = 0; i < scored.size() && static_cast<int>(i) < count; ++i) {
    best.push_back(scored[i].second);
  }
  return best;
}

absl::StatusOr<ReferenceDepth> EstimateReferenceDepth(const std::vector<DepthView>& views,
                                                      int index,
                                                      const std::vector<int>& neighbours,
                                                      const ReferenceDepthOptions& options) {
  if (absl::Status valid = options.Validate(); !valid.ok()) return valid;
  if (index < 0 || index >= static_cast<int>(views.size())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("reference %d: not one of the %d views", index, views.size()));
  }
  for (int n : neighbours) {
    if (n < 0 || n >= static_cast<int>(views.size()) || n == index) {
      return absl::InvalidArgumentError(
          absl::StrFormat("reference %d: neighbour %d is not another of the %d views", index, n,
                          views.size()));
    }
  }
  for (int i : neighbours) {
    const DepthView& v = views[i];
    if (v.grey.type() != CV_32FC1 || v.grey.cols != v.camera.width() ||
        v.grey.rows != v.camera.height()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "view %d: grey must be a CV_32FC1 image of its camera's size", i));
    }
  }
  {
    const DepthView& v = views[index];
    if (v.grey.type() != CV_32FC1 || v.grey.cols != v.camera.width() ||
        v.grey.rows != v.camera.height()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "view %d: grey must be a CV_32FC1 image of its camera's size", index));
    }
    if (!(v.depth_range.near > 0 && v.depth_range.far > v.depth_range.near &&
          std::isfinite(v.depth_range.far))) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "view %d: depth range %g..%g: need 0 < near < far, finite", index, v.depth_range.near,
          v.depth_range.far));
    }
  }
  if (neighbours.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "reference %d: no neighbour to match against (one view, or none that sees what it "
        "sees with parallax)", index));
  }
  const DepthView& ref = views[index];
  const std::vector<double> s = InverseDepths(views, index, neighbours, options);
  const WindowStats stats = StatsOf(ref.grey, options.window);
  cv::Mat standard_deviation;
  cv::sqrt(cv::max(stats.variance, 0.0), standard_deviation);
  const cv::Mat textured = standard_deviation >= options.min_texture;
  if (options.coarse_levels > 0 &&
      std::min(ref.camera.width(), ref.camera.height()) / 2 >= 4 * options.window) {
    ReferenceDepthOptions coarse = options;
    coarse.coarse_levels = options.coarse_levels - 1;
    IBR_ASSIGN_OR_RETURN(ReferenceDepth half,
                         EstimateReferenceDepth(HalfSize(views, index, neighbours), index,
                                                neighbours, coarse));
    cv::Mat inverse;
    cv::divide(1.0, half.depth, inverse);
    cv::resize(inverse, inverse, ref.grey.size(), 0, 0, cv::INTER_LINEAR);
    const cv::Mat zncc = RefineInverseDepth(views, index, neighbours, stats, textured,
                                            s[1] - s[0], options, inverse);
    ReferenceDepth out;
    out.neighbours = neighbours;
    out.planes = half.planes;
    cv::divide(1.0, inverse, out.depth);
    const float min_zncc = static_cast<float>(options.min_zncc);
    out.confidence = (zncc - min_zncc) / (1.0f - min_zncc);
    out.confidence = cv::max(cv::min(out.confidence, 1.0), 0.0);
    out.confidence.setTo(0.0f, textured == 0);
    return out;
  }
  const CostVolume volume =
      BuildCostVolume(views, index, neighbours, s, stats, textured, options);

  std::vector<uint16_t> sum(volume.cost.size(), 0);
  const auto p1 = static_cast<uint16_t>(std::lround(options.p1 * kScale));
  const auto p2 = static_cast<uint16_t>(std::lround(options.p2 * kScale));
  constexpr int kDirections[kPaths][2] = {{1, 0}, {-1, 0}, {0, 1},  {0, -1},
                                          {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};
  for (const auto& [dx, dy] : kDirections) AggregatePath(volume, dx, dy, p1, p2, sum);

  ReferenceDepth out;
  out.neighbours = neighbours;
  out.planes = volume.planes;
  out.depth = cv::Mat::zeros(ref.grey.size(), CV_32FC1);
  out.confidence = cv::Mat::zeros(ref.grey.size(), CV_32FC1);
  const int d = volume.planes;
  const double step = s[1] - s[0];
  const float min_zncc = static_cast<float>(options.min_zncc);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < volume.height; ++r) {
    for (int c = 0; c < volume.width; ++c) {
      const uint16_t* total = &sum[(static_cast<size_t>(r) * volume.width + c) * d];
      const int best = static_cast<int>(std::min_element(total, total + d) - total);
      double offset = 0;
      if (best > 0 && best + 1 < d) {
        const double a = total[best - 1], b = total[best], e = total[best + 1];
        const double curvature = a - 2 * b + e;
        if (curvature > 0) offset = std::clamp(0.5 * (a - e) / curvature, -0.5, 0.5);
      }
      const double inverse = s[best] + offset * step;
      if (!(inverse > 0)) continue;
      out.depth.at<float>(r, c) = static_cast<float>(1.0 / inverse);
      if (!textured.at<uint8_t>(r, c)) continue;
      // How well the chosen depth matches, undoing the cost's scale.
      const float zncc = 1.0f - 2.0f * volume.At(r, c)[best] / static_cast<float>(kScale);
      out.confidence.at<float>(r, c) =
          std::clamp((zncc - min_zncc) / (1.0f - min_zncc), 0.0f, 1.0f);
    }
  }
  return out;
}

void ApplyGeometricConsistency(const std::vector<DepthView>& views,
                               std::vector<ReferenceDepth>& maps,
                               const ReferenceDepthOptions& options) {
  CHECK_EQ(views.size(), maps.size());
  // Decide every map from the unfiltered depths of the others, then apply.
  std::vector<cv::Mat> keep(maps.size());
  for (size_t i = 0; i < maps.size(); ++i) {
    if (maps[i].depth.empty()) continue;
    const Camera& ref = views[i].camera;
    keep[i] = cv::Mat::zeros(maps[i].depth.size(), CV_8UC1);
    // A map matched against fewer neighbours than min_consistent needs all of them.
    const int required =
        std::min(options.min_consistent, static_cast<int>(maps[i].neighbours.size()));
#pragma omp parallel for schedule(static)
    for (int r = 0; r < ref.height(); ++r) {
      for (int c = 0; c < ref.width(); ++c) {
        const float z = maps[i].depth.at<float>(r, c);
        if (!(z > 0) || !(maps[i].confidence.at<float>(r, c) > 0)) continue;
        const Eigen::Vector2d pixel(c + 0.5, r + 0.5);
        const Eigen::Vector3d point = ref.WorldFromImg(pixel, z);
        int agree = 0;
        for (int n : maps[i].neighbours) {
          if (maps[n].depth.empty()) continue;
          const Camera& other = views[n].camera;
          const Eigen::Vector3d in_other = other.cam_from_world() * point;
          const auto seen = other.ImgFromCam(in_other);
          if (!seen || !other.InImage(*seen)) continue;
          const int oc = std::min(static_cast<int>(seen->x()), other.width() - 1);
          const int orow = std::min(static_cast<int>(seen->y()), other.height() - 1);
          const float z_other = maps[n].depth.at<float>(orow, oc);
          if (!(maps[n].confidence.at<float>(orow, oc) > 0) || !(z_other > 0) ||
              std::abs(z_other - in_other.z()) > options.consistency_depth * in_other.z()) {
            continue;
          }
          const auto back = ref.ImgFromWorld(other.WorldFromImg(*seen, z_other));
          if (back && (*back - pixel).norm() <= options.consistency_px) ++agree;
        }
        if (agree >= required) keep[i].at<uint8_t>(r, c) = 1;
      }
    }
  }
  for (size_t i = 0; i < maps.size(); ++i) {
    if (!keep[i].empty()) maps[i].confidence.setTo(0.0f, keep[i] == 0);
  }
}

}  // namespace ibr
