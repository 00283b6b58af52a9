#include "render/blend.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <glog/logging.h>

#include <opencv2/core.hpp>

#include "render/epipolar.h"
#include "render/internal/blend_avx2.h"
#include "render/internal/cpu_dispatch.h"
#include "render/internal/exposure_gains.h"
#include "render/internal/reference_choice.h"
#include "render/internal/row_projection.h"
#include "render/internal/sampling.h"

namespace ibr {
namespace {

std::vector<BlendReference> PrepareBlendReferences(const Camera& target,
                                                   const std::vector<ReferenceView>& refs) {
  std::vector<BlendReference> blend;
  blend.reserve(refs.size());
  for (const ReferenceView& ref : refs) {
    const EpipolarGeometry geometry(target, ref.camera);
    blend.push_back({ref.bgr, geometry.InfiniteHomography(),
                     ref.camera.intrinsics().K() * geometry.translation(),
                     -(geometry.rotation().transpose() * geometry.translation()), cv::Mat(),
                     ref.depth, ref.confidence, !ref.depth.empty(), !ref.confidence.empty()});
  }
  return blend;
}

// Keeps the nearer of `z` and each of the 2x2 pixels of `zbuffer` whose
// bottom-right one is (x1, y1), those inside it.
void KeepNearer2x2(int x1, int y1, float z, cv::Mat& zbuffer) {
  for (int y = std::max(y1 - 1, 0); y <= std::min(y1, zbuffer.rows - 1); ++y) {
    float* row = zbuffer.ptr<float>(y);
    for (int x = std::max(x1 - 1, 0); x <= std::min(x1, zbuffer.cols - 1); ++x) {
      row[x] = std::min(row[x], z);
    }
  }
}

// Splats the points of the target's rows [from, to) at `depth` into the
// reference's z-buffer `zbuffer`: each into the 2x2 pixels around where the
// reference sees it, so that a surface the reference sees magnified leaves no
// holes, the nearest point kept.
void SplatIntoZBuffer(const cv::Mat& depth, const BlendReference& ref, int from, int to,
                      cv::Mat& zbuffer) {
  const Eigen::Matrix3d& h = ref.homography;
  const Eigen::Vector3d& e = ref.epipole;
  for (int r = from; r < to; ++r) {
    const float* row_depth = depth.ptr<float>(r);
    const Eigen::Vector3d a = h * Eigen::Vector3d(0.5, r + 0.5, 1.0);
    double ax = a.x(), ay = a.y(), az = a.z();
    for (int c = 0; c < depth.cols; ++c, ax += h(0, 0), ay += h(1, 0), az += h(2, 0)) {
      const double d = row_depth[c];
      if (!(d > 0 && d < std::numeric_limits<float>::max())) continue;
      const double pz = d * az + e.z();
      if (!(pz > 0)) continue;
      // OpenCV indices of the bottom-right pixel; +1 keeps the cast a floor.
      const double x = (d * ax + e.x()) / pz + 0.5, y = (d * ay + e.y()) / pz + 0.5;
      if (!(x > 0 && y > 0 && x < zbuffer.cols + 1 && y < zbuffer.rows + 1)) continue;
      KeepNearer2x2(static_cast<int>(x), static_cast<int>(y), static_cast<float>(pz), zbuffer);
    }
  }
}

// The occlusion test's z-buffers: what each reference sees of the depth, every
// target pixel's point splatted into it. A point farther than the z-buffer
// there is hidden from that reference by a nearer one.
void BuildZBuffers(const cv::Mat& depth, std::vector<BlendReference>& blend) {
  const int k = static_cast<int>(blend.size()), middle = depth.rows / 2;
  // Two halves of the target's rows per reference, each into its own buffer
  // (no write races), merged by a minimum.
  std::vector<cv::Mat> half(2 * k);
#pragma omp parallel for schedule(dynamic, 1)
  for (int task = 0; task < 2 * k; ++task) {
    const BlendReference& ref = blend[task / 2];
    half[task].create(ref.colour.size(), CV_32FC1);
    half[task].setTo(std::numeric_limits<float>::infinity());
    const bool top = task % 2 == 0;
    SplatIntoZBuffer(depth, ref, top ? 0 : middle, top ? middle : depth.rows, half[task]);
  }
  for (int j = 0; j < k; ++j) cv::min(half[2 * j], half[2 * j + 1], blend[j].zbuffer);
}

// One pixel's samples, from the references that see its point; scratch of
// one thread, sized for every reference.
struct PixelSamples {
  explicit PixelSamples(size_t k)
      : colour(k), angle(k), weight(k), confidence(k), reference(k), x(k), y(k) {}
  std::vector<std::array<float, 3>> colour;  // bilinear, BGR
  std::vector<float> angle;  // between the reference's ray and the target's, radians
  std::vector<float> weight;
  std::vector<float> confidence;  // of the reference's own depth there (1 without one)
  std::vector<int> reference;     // index into the blend's references
  std::vector<float> x, y;        // where that reference sees the point
  int count = 0;
};

// Column `c`'s samples, from the references that see its point.
void GatherSamples(const RowSamples& row, int c, PixelSamples& samples) {
  samples.count = 0;
  const size_t k = row.angle.size() / static_cast<size_t>(row.cols);
  for (size_t j = 0; j < k; ++j) {
    const size_t i = row.at(j, c);
    if (!(row.angle[i] >= 0)) continue;
    const int n = samples.count++;
    samples.angle[n] = row.angle[i];
    samples.confidence[n] = row.confidence[i];
    samples.reference[n] = static_cast<int>(j);
    samples.x[n] = row.x[i];
    samples.y[n] = row.y[i];
  }
}

// The colours of the samples whose weight is above 0 (the others count for
// nothing, and their sampling is skipped).
void SampleColours(const std::vector<BlendReference>& blend, PixelSamples& samples) {
  for (int j = 0; j < samples.count; ++j) {
    if (!(samples.weight[j] > 0)) continue;
    const BlendReference& ref = blend[static_cast<size_t>(samples.reference[j])];
    std::array<float, 3>& colour = samples.colour[j];
    SampleU8<3>(ref.colour, samples.x[j], samples.y[j], colour.data());
    for (float& v : colour) v *= ref.inverse_gain;
  }
}

// The samples' weights from their ray angles (RenderOptions::blending).
void AngularWeights(RenderOptions::Blending blending, int nearest, PixelSamples& samples) {
  const int n = samples.count;
  if (blending == RenderOptions::Blending::kCosine || n == 1) {
    for (int j = 0; j < n; ++j) samples.weight[j] = std::cos(samples.angle[j]);
    return;
  }
  float worst = 0;
  for (int j = 0; j < n; ++j) worst = std::max(worst, samples.angle[j]);
  // Relative to the worst angle (plus a little, so that it keeps a small
  // weight and equal angles blend equally); with `nearest` (> 0) and more
  // samples than that, relative to the angle of the first sample past the
  // `nearest` best, which gets 0 as do the ones after it (Buehler et al.'s
  // k-nearest threshold: the weights fall to 0 where a reference drops out of
  // the k best, so a view near one reference takes mostly that one).
  float scale = worst * 1.1f + 1e-12f;
  if (nearest > 0 && n > nearest) {
    std::array<float, 64> angles{};
    const int m = std::min(n, static_cast<int>(angles.size()));
    std::copy(samples.angle.begin(), samples.angle.begin() + m, angles.begin());
    std::nth_element(angles.begin(), angles.begin() + std::min(nearest, m - 1), angles.begin() + m);
    scale = angles[static_cast<size_t>(std::min(nearest, m - 1))] + 1e-12f;
  }
  const float inv_scale = 1.0f / scale;
  for (int j = 0; j < n; ++j) {
    samples.weight[j] = std::max(0.0f, 1.0f - samples.angle[j] * inv_scale);
  }
}

// Photo-consistency (RenderOptions::consistency, > 0): a sample that disagrees
// with the best-weighted one (the best-aligned reference) by a mean |colour
// difference| d loses weight by 1 / (1 + (d / consistency)^2): where the
// depth is wrong, or the point hidden from a reference, the references
// disagree, and a blend of them would ghost; the best-aligned one alone is
// sharper.
void LowerInconsistentWeights(double consistency, PixelSamples& samples) {
  const int n = samples.count;
  int top = 0;
  for (int j = 1; j < n; ++j) {
    if (samples.weight[j] > samples.weight[top]) top = j;
  }
  const std::array<float, 3>& best = samples.colour[top];
  for (int j = 0; j < n; ++j) {
    const std::array<float, 3>& colour = samples.colour[j];
    const double d = (std::abs(colour[0] - best[0]) + std::abs(colour[1] - best[1]) +
                      std::abs(colour[2] - best[2])) /
                     (3 * consistency);
    samples.weight[j] = static_cast<float>(samples.weight[j] / (1 + d * d));
  }
}

// The samples' mean by their weights, normalized; false where the weights sum
// to nothing.
bool WeightedMean(const PixelSamples& samples, cv::Vec3b* bgr) {
  float total = 0, acc[3] = {0, 0, 0};
  for (int j = 0; j < samples.count; ++j) {
    if (!(samples.weight[j] > 0)) continue;
    total += samples.weight[j];
    for (int ch = 0; ch < 3; ++ch) acc[ch] += samples.weight[j] * samples.colour[j][ch];
  }
  if (total <= 0) return false;
  for (int ch = 0; ch < 3; ++ch) (*bgr)[ch] = cv::saturate_cast<uchar>(acc[ch] / total);
  return true;
}

// One pixel's colour, blended from the samples GatherSamples gave; false
// (and black) where none sees it.
bool BlendPixel(const std::vector<BlendReference>& blend, const RenderOptions& options,
                PixelSamples& samples, cv::Vec3b* bgr) {
  *bgr = cv::Vec3b(0, 0, 0);
  if (samples.count == 0) return false;
  AngularWeights(options.blending, options.blend_nearest, samples);
  // Times the confidence of the reference's depth there, with a floor: where
  // no reference is confident (a uniform surface) they still blend.
  for (int j = 0; j < samples.count; ++j) samples.weight[j] *= 0.1f + 0.9f * samples.confidence[j];
  SampleColours(blend, samples);
  if (options.consistency > 0 && samples.count > 1) {
    LowerInconsistentWeights(options.consistency, samples);
  }
  return WeightedMean(samples, bgr);
}

// Whether BlendRowByReference blends as BlendPixel does for `options`: the
// default blending (relative angles, every reference that sees the point, no
// photo-consistency weighting), whose weights need no sample's colour and no
// sort.
bool BlendsByReference(const RenderOptions& options) {
  return options.blending == RenderOptions::Blending::kRelativeAngle &&
         options.blend_nearest == 0 && options.consistency == 0;
}

// BlendPixel over columns [from, to) of the row ProjectRow and
// TestOcclusionInRow gave, reference-major: each step a loop over the row
// (the weights' vectorise), no per-pixel gathering of samples. The same
// weights as AngularWeights (one sample: any weight blends to its colour
// alone), times the confidence factor, the same sums in the same order.
// With kAvx2 (the AVX2 build only), the samples are summed 8 columns at a
// time (SumSamplesAvx2).
template <bool kAvx2>
[[gnu::always_inline]] inline void BlendRowByReference(const std::vector<BlendReference>& blend,
                                                       int from, int to, const uchar* mask,
                                                       RowSamples& row, cv::Vec3b* bgr,
                                                       uchar* coverage) {
  const size_t k = blend.size();
  float* __restrict inv_scale = row.inv_scale.data();
  float* __restrict total = row.total.data();
  float* __restrict sum_b = row.sum.data();
  float* __restrict sum_g = sum_b + row.cols;
  float* __restrict sum_r = sum_g + row.cols;
  for (int c = from; c < to; ++c) inv_scale[c] = -1;  // the worst angle first
  for (size_t j = 0; j < k; ++j) {
    const float* __restrict angle = row.angle.data() + row.at(j, 0);
#pragma omp simd
    for (int c = from; c < to; ++c) inv_scale[c] = std::max(inv_scale[c], angle[c]);
  }
#pragma omp simd
  for (int c = from; c < to; ++c) {
    inv_scale[c] = 1.0f / (inv_scale[c] * 1.1f + 1e-12f);
    total[c] = 0;
  }
  for (float* sum : {sum_b, sum_g, sum_r}) std::fill(sum + from, sum + to, 0.0f);
  for (size_t j = 0; j < k; ++j) {
    const BlendReference& ref = blend[j];
    float* __restrict weight = row.angle.data() + row.at(j, 0);  // the angles become weights
    const float* __restrict confidence = row.confidence.data() + row.at(j, 0);
#pragma omp simd
    for (int c = from; c < to; ++c) {
      const float w =
          std::max(0.0f, 1.0f - weight[c] * inv_scale[c]) * (0.1f + 0.9f * confidence[c]);
      weight[c] = weight[c] >= 0 ? w : 0.0f;
    }
    const float* xs = row.x.data() + row.at(j, 0);
    const float* ys = row.y.data() + row.at(j, 0);
    int first = from;  // the first column the loop below sums
#if IBR_AVX2_BUILD
    if constexpr (kAvx2) {
      first = SumSamplesAvx2(ref.colour, ref.inverse_gain, weight, xs, ys, mask, from, to, total,
                             sum_b, sum_g, sum_r);
    }
#endif
#if defined(__SSE2__)
    const __m128 gain = _mm_set1_ps(ref.inverse_gain);
#endif
    for (int c = first; c < to; ++c) {
      const float w = weight[c];
      if (!(w > 0) || (mask != nullptr && !mask[c])) continue;
      total[c] += w;
      float colour[4];
#if defined(__SSE2__)
      _mm_storeu_ps(
          colour,
          _mm_mul_ps(_mm_set1_ps(w), _mm_mul_ps(SampleBgrInside(ref.colour, xs[c], ys[c]), gain)));
#else
      SampleU8<3>(ref.colour, xs[c], ys[c], colour);
      for (int ch = 0; ch < 3; ++ch) colour[ch] = w * (colour[ch] * ref.inverse_gain);
#endif
      sum_b[c] += colour[0];
      sum_g[c] += colour[1];
      sum_r[c] += colour[2];
    }
  }
  for (int c = from; c < to; ++c) {
    if (mask != nullptr && !mask[c]) continue;
    const bool seen = total[c] > 0;
    bgr[c] = seen ? cv::Vec3b(cv::saturate_cast<uchar>(sum_b[c] / total[c]),
                              cv::saturate_cast<uchar>(sum_g[c] / total[c]),
                              cv::saturate_cast<uchar>(sum_r[c] / total[c]))
                  : cv::Vec3b(0, 0, 0);
    coverage[c] = seen ? 255 : 0;
  }
}

// What BlendRow (below) does, for each instruction set it is compiled for.
template <bool kAvx2>
[[gnu::always_inline]] inline void BlendRowBody(const std::vector<BlendReference>& blend,
                                                const Eigen::Matrix3d& k_inv, const cv::Mat& depth,
                                                const RenderOptions& options, int r,
                                                const uchar* mask, RowSamples& row,
                                                PixelSamples& samples, cv::Vec3b* bgr,
                                                uchar* coverage) {
  // Only the span of the row that the mask covers is projected.
  int from = 0, to = depth.cols;
  if (mask != nullptr) {
    while (from < to && !mask[from]) ++from;
    while (to > from && !mask[to - 1]) --to;
    if (from == to) return;
  }
  const float* row_depth = depth.ptr<float>(r);
  for (size_t j = 0; j < blend.size(); ++j) {
    ProjectRow(blend[j], j, k_inv, row_depth, r, from, to, row);
    TestOcclusionInRow(blend[j], j, options.occlusion, from, to, row);
  }
  if (BlendsByReference(options)) {
    BlendRowByReference<kAvx2>(blend, from, to, mask, row, bgr, coverage);
    return;
  }
  for (int c = from; c < to; ++c) {
    if (mask != nullptr && !mask[c]) continue;
    GatherSamples(row, c, samples);
    coverage[c] = BlendPixel(blend, options, samples, &bgr[c]) ? 255 : 0;
  }
}

// BlendRowBody compiled for any x86-64 (SSE2, 4 floats a vector) and for
// AVX2 (8), as render/internal/cpu_dispatch.h says.
void BlendRowPortable(const std::vector<BlendReference>& blend, const Eigen::Matrix3d& k_inv,
                      const cv::Mat& depth, const RenderOptions& options, int r, const uchar* mask,
                      RowSamples& row, PixelSamples& samples, cv::Vec3b* bgr, uchar* coverage) {
  BlendRowBody<false>(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
}

#if IBR_AVX2_BUILD
[[gnu::target("avx2")]] void BlendRowAvx2(const std::vector<BlendReference>& blend,
                                          const Eigen::Matrix3d& k_inv, const cv::Mat& depth,
                                          const RenderOptions& options, int r, const uchar* mask,
                                          RowSamples& row, PixelSamples& samples, cv::Vec3b* bgr,
                                          uchar* coverage) {
  BlendRowBody<true>(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
}
#endif

// Row `r` of the blend, the pixels set in `mask` (null: all); `row` and
// `samples` are the thread's scratch.
void BlendRow(const std::vector<BlendReference>& blend, const Eigen::Matrix3d& k_inv,
              const cv::Mat& depth, const RenderOptions& options, int r, const uchar* mask,
              RowSamples& row, PixelSamples& samples, cv::Vec3b* bgr, uchar* coverage) {
#if IBR_AVX2_BUILD
  if (CpuHasAvx2()) {
    BlendRowAvx2(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
    return;
  }
#endif
  BlendRowPortable(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
}

// The blend of `refs` at `depth` into `bgr` and `coverage` (allocated, the
// target's size), at the pixels set in `mask` (CV_8UC1; empty: all), each
// reference's samples divided by its gain in `gains` (empty: all 1).
void BlendInto(const Camera& target, const std::vector<ReferenceView>& refs, const cv::Mat& depth,
               const RenderOptions& options, const std::vector<float>& gains, const cv::Mat& mask,
               cv::Mat* bgr, cv::Mat* coverage) {
  std::vector<BlendReference> blend = PrepareBlendReferences(target, refs);
  for (size_t j = 0; j < gains.size(); ++j) blend[j].inverse_gain = 1.0f / gains[j];
  if (options.occlusion) BuildZBuffers(depth, blend);
  const Eigen::Matrix3d k_inv = target.intrinsics().K().inverse();
#pragma omp parallel
  {
    RowSamples row(blend.size(), depth.cols);
    PixelSamples samples(blend.size());
#pragma omp for schedule(dynamic, 8)
    for (int r = 0; r < depth.rows; ++r) {
      BlendRow(blend, k_inv, depth, options, r, mask.empty() ? nullptr : mask.ptr<uchar>(r), row,
               samples, bgr->ptr<cv::Vec3b>(r), coverage->ptr<uchar>(r));
    }
  }
}

// The gains of `refs` for the blend at `depth` (ExposureGains), or all 1
// without RenderOptions::compensate_exposure.
std::vector<float> GainsFor(const Camera& target, const std::vector<ReferenceView>& refs,
                            const cv::Mat& depth, const RenderOptions& options) {
  if (!options.compensate_exposure) return {};
  return ExposureGains(PrepareBlendReferences(target, refs), target.intrinsics().K().inverse(),
                       depth);
}

// Gives every pixel not set in `coverage` the mean colour of the nearest set
// pixels met going left, right, up and down (none set: left as it is): a
// colour near what surrounds it rather than black.
void FillColourHoles(const cv::Mat& coverage, cv::Mat& bgr) {
  if (cv::countNonZero(coverage) == static_cast<int>(coverage.total())) return;
  const int w = bgr.cols, h = bgr.rows;
  cv::Mat sum = cv::Mat::zeros(bgr.size(), CV_32FC4);  // B, G, R, count
  // Each pass walks the rows in memory order (the vertical ones keep the
  // last covered colour met in each column), each thread its own rows or
  // columns.
  auto visit = [&](int r, int c, const cv::Vec3b*& seen) {
    if (coverage.at<uchar>(r, c)) {
      seen = &bgr.at<cv::Vec3b>(r, c);
    } else if (seen != nullptr) {
      sum.at<cv::Vec4f>(r, c) += cv::Vec4f((*seen)[0], (*seen)[1], (*seen)[2], 1);
    }
  };
#pragma omp parallel for schedule(static)
  for (int r = 0; r < h; ++r) {
    const cv::Vec3b* seen = nullptr;
    for (int c = 0; c < w; ++c) visit(r, c, seen);
    seen = nullptr;
    for (int c = w - 1; c >= 0; --c) visit(r, c, seen);
  }
  constexpr int kColumns = 64;
#pragma omp parallel for schedule(static)
  for (int from = 0; from < w; from += kColumns) {
    const int to = std::min(w, from + kColumns);
    const cv::Vec3b* seen[kColumns];
    for (const bool down : {true, false}) {
      std::fill(seen, seen + kColumns, nullptr);
      for (int i = 0; i < h; ++i) {
        const int r = down ? i : h - 1 - i;
        for (int c = from; c < to; ++c) visit(r, c, seen[c - from]);
      }
    }
  }
#pragma omp parallel for schedule(static)
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const cv::Vec4f& s = sum.at<cv::Vec4f>(r, c);
      if (coverage.at<uchar>(r, c) || s[3] == 0) continue;
      bgr.at<cv::Vec3b>(r, c) =
          cv::Vec3b(cv::saturate_cast<uchar>(s[0] / s[3]), cv::saturate_cast<uchar>(s[1] / s[3]),
                    cv::saturate_cast<uchar>(s[2] / s[3]));
    }
  }
}

}  // namespace

void BlendReferenceDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                         const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                         cv::Mat* coverage, const KnownBackground* background) {
  const auto [used, spare] = SplitForDepth(refs, options);
  // One set of gains over all of them, so that the spare ones' fill matches.
  const std::vector<float> gains = GainsFor(target, refs, depth, options);
  auto of = [&](size_t from, size_t count) {
    return gains.empty()
               ? gains
               : std::vector<float>(gains.begin() + static_cast<std::ptrdiff_t>(from),
                                    gains.begin() + static_cast<std::ptrdiff_t>(from + count));
  };
  bgr->create(depth.size(), CV_8UC3);
  coverage->create(depth.size(), CV_8UC1);
  BlendInto(target, used, depth, options, of(0, used.size()), cv::Mat(), bgr, coverage);
  if (background != nullptr) {
    const cv::Vec3b& colour = background->bgr;
    bgr->setTo(cv::Scalar(colour[0], colour[1], colour[2]), background->mask);
    coverage->setTo(255, background->mask);
  }
  if (!spare.empty() && cv::countNonZero(*coverage) < static_cast<int>(coverage->total())) {
    BlendInto(target, spare, depth, options, of(used.size(), spare.size()), *coverage == 0, bgr,
              coverage);
  }
  FillColourHoles(*coverage, *bgr);
}

void BlendWithDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                    const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                    cv::Mat* coverage) {
  CHECK_EQ(depth.type(), CV_32FC1);
  CHECK_EQ(depth.cols, target.width());
  CHECK_EQ(depth.rows, target.height());
  bgr->create(depth.size(), CV_8UC3);
  coverage->create(depth.size(), CV_8UC1);
  BlendInto(target, refs, depth, options, GainsFor(target, refs, depth, options), cv::Mat(), bgr,
            coverage);
}

}  // namespace ibr
