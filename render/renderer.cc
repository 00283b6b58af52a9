#include "render/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include <glog/logging.h>

#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/status.h"
#include "render/depth_warp.h"
#include "render/epipolar.h"
#include "render/internal/epipolar_mesh.h"
#include "render/internal/sampling.h"
#include "scene/ranking.h"

namespace ibr {
namespace {

constexpr float kNoDepth = 0.0f;
// A point is hidden from a reference when it is this much farther than what
// the reference's z-buffer holds there (3%: the z-buffer's own interpolation
// error on slanted surfaces stays under it).
constexpr double kOcclusionMargin = 1.03;

double PlaneDepth(const RenderOptions& options) {
  return options.plane_depth > 0 ? options.plane_depth
                                 : std::sqrt(options.depth_range.near * options.depth_range.far);
}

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

// The reference best aligned with the target (SelectReferences' first).
size_t BestAligned(const Camera& target, const std::vector<ReferenceView>& refs,
                   double focus_depth) {
  std::vector<Camera> cameras;
  for (const ReferenceView& ref : refs) cameras.push_back(ref.camera);
  return SelectReferences(target, cameras, 1, focus_depth)[0];
}

// --- texture mapping (thesis §5.2.3) ---------------------------------------

// One reference as the blend sees it. Everything is in the target's camera
// frame: a target pixel p at depth d is the point X = d K^-1 p, seen in the
// reference at h ~ d (H p) + e, with H the infinite homography and e = K_ref t
// the epipole (the target's centre seen by the reference). H p is linear along
// a row: a step right adds H's first column (the epipolar search's incremental
// form).
struct BlendReference {
  cv::Mat colour;               // CV_8UC3, the reference's image (sampled as it is)
  Eigen::Matrix3d homography;   // H, target pixel to reference pixel at infinite depth
  Eigen::Vector3d epipole;      // e = K_ref t, homogeneous
  Eigen::Vector3d centre;       // the reference's centre
  cv::Mat zbuffer;              // CV_32FC1, the nearest depth it sees (occlusion test only)
  cv::Mat own_depth;            // ReferenceView::depth: what it sees, when the scene ships it
  cv::Mat confidence;           // ReferenceView::confidence
  bool has_depth = false;       // own_depth is set
  bool has_confidence = false;  // confidence is set
  float inverse_gain = 1;       // its samples times this: its exposure against the others'
};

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

// The references' view of one target row, reference-major (reference j's
// sample of column c at j * cols + c): projecting a row into one reference is
// one loop without branches, which the compiler vectorises (4 floats at a
// time). Float, not double: a position of 640 px is held to 4e-5 px, the
// angle to 1e-6 of itself, far below what an 8-bit bilinear sample resolves.
// A thread's scratch.
struct RowSamples {
  RowSamples(size_t k, int cols)
      : cols(cols),
        x(k * cols),
        y(k * cols),
        z(k * cols),
        angle(k * cols),
        confidence(k * cols),
        inv_scale(cols),
        total(cols),
        sum(3 * static_cast<size_t>(cols)) {}
  size_t at(size_t j, int c) const { return j * static_cast<size_t>(cols) + c; }
  int cols;
  std::vector<float> x, y;        // where the reference sees the column's point
  std::vector<float> z;           // the point's depth in the reference
  std::vector<float> angle;       // between the reference's ray and the target's, radians;
                                  // < 0: the reference does not see the point
  std::vector<float> confidence;  // of the reference's own depth there (1 without one)
  // BlendRowByReference's: 1 / the angle the weights are relative to, and the
  // weights' and weighted colours' sums (a row of B, then of G, then of R).
  std::vector<float> inv_scale, total, sum;
};

// asin(x) for 0 <= x <= sqrt(1/2), to float precision (Cephes' asinf, its
// branch as a select so that a loop over it vectorises): above 1/2, from
// asin(x) = pi/2 - 2 asin(sqrt((1 - x) / 2)).
inline float AsinToHalfRightAngle(float x) {
  const bool big = x > 0.5f;
  const float z = big ? 0.5f * (1.0f - x) : x * x;
  const float root = std::sqrt(z);  // unconditional: no branch in the loop
  const float s = big ? root : x;
  float p = 4.2163199048e-2f;  // Horner's scheme in z = s^2
  p = p * z + 2.4181311049e-2f;
  p = p * z + 4.5470025998e-2f;
  p = p * z + 7.4953002686e-2f;
  p = p * z + 1.6666752422e-1f;
  p = p * z * s + s;
  constexpr float kHalfPi = 1.57079632679489662f;
  return big ? kHalfPi - 2.0f * p : p;
}

// Reference `j`'s samples of target row `r` at `row_depth`, columns
// [from, to): where it sees each column's point and at what angle to the
// target's ray; angle -1 where it does not (no depth, behind it, outside its
// image or past a right angle from the target's side). Always inlined, as is
// TestOcclusionInRow: the blend and ExposureGains both call them, and as
// calls the blend was 10-20% slower.
[[gnu::always_inline]] inline void ProjectRow(const BlendReference& ref, size_t j,
                                              const Eigen::Matrix3d& k_inv, const float* row_depth,
                                              int r, int from, int to, RowSamples& samples) {
  const Eigen::Vector3d first(0.5, r + 0.5, 1.0);
  const Eigen::Vector3d a = ref.homography * first, a_step = ref.homography.col(0);
  const Eigen::Vector3d ray = k_inv * first, ray_step = k_inv.col(0);
  const float ax = static_cast<float>(a.x()), ay = static_cast<float>(a.y()),
              az = static_cast<float>(a.z());
  const float sx = static_cast<float>(a_step.x()), sy = static_cast<float>(a_step.y()),
              sz = static_cast<float>(a_step.z());
  const float ex = static_cast<float>(ref.epipole.x()), ey = static_cast<float>(ref.epipole.y()),
              ez = static_cast<float>(ref.epipole.z());
  const float rx = static_cast<float>(ray.x()), ry = static_cast<float>(ray.y()),
              rz = static_cast<float>(ray.z());
  const float qx = static_cast<float>(ray_step.x()), qy = static_cast<float>(ray_step.y()),
              qz = static_cast<float>(ray_step.z());
  const float cx = static_cast<float>(ref.centre.x()), cy = static_cast<float>(ref.centre.y()),
              cz = static_cast<float>(ref.centre.z());
  // SampleU8's taps all inside: x - 0.5 in [0, cols - 1].
  const float x_hi = static_cast<float>(ref.colour.cols) - 0.5f,
              y_hi = static_cast<float>(ref.colour.rows) - 0.5f;
  const float sine_right = static_cast<float>(std::sqrt(0.5));  // sin(45 deg)
  const size_t base = samples.at(j, 0);
  float* __restrict xs = samples.x.data() + base;
  float* __restrict ys = samples.y.data() + base;
  float* __restrict zs = samples.z.data() + base;
  float* __restrict angles = samples.angle.data() + base;
#pragma omp simd
  for (int c = from; c < to; ++c) {
    const float d = row_depth[c], fc = static_cast<float>(c);
    const float hx = d * (ax + fc * sx) + ex, hy = d * (ay + fc * sy) + ey,
                hz = d * (az + fc * sz) + ez;
    const float x = hx / hz, y = hy / hz;
    // The point, in the target's frame; the half chord between the unit rays
    // from it to the reference's centre and to the target's is sin(angle / 2),
    // exact for small angles where 1 - cos would cancel.
    const float px = d * (rx + fc * qx), py = d * (ry + fc * qy), pz = d * (rz + fc * qz);
    const float ux = cx - px, uy = cy - py, uz = cz - pz;
    const float u_inv = 1.0f / std::sqrt(ux * ux + uy * uy + uz * uz);
    const float p_inv = 1.0f / std::sqrt(px * px + py * py + pz * pz);
    const float dx = ux * u_inv + px * p_inv, dy = uy * u_inv + py * p_inv,
                dz = uz * u_inv + pz * p_inv;
    const float sine = 0.5f * std::sqrt(dx * dx + dy * dy + dz * dz);
    const bool sees = (d > 0) & (d <= std::numeric_limits<float>::max()) & (hz > 0) & (x >= 0.5f) &
                      (y >= 0.5f) & (x <= x_hi) & (y <= y_hi) & (sine < sine_right);
    // Where it does not see the point, at its first pixel's centre: any
    // position read there is one of its pixels.
    xs[c] = sees ? x : 0.5f;
    ys[c] = sees ? y : 0.5f;
    zs[c] = hz;
    angles[c] = sees ? 2.0f * AsinToHalfRightAngle(sine) : -1.0f;
  }
}

// Reference `j`'s occlusion tests and confidences over columns [from, to) of
// the row ProjectRow gave: a point behind its z-buffer (with `occlusion`) or
// well behind what its confident own depth sees is hidden from it.
[[gnu::always_inline]] inline void TestOcclusionInRow(const BlendReference& ref, size_t j,
                                                      bool occlusion, int from, int to,
                                                      RowSamples& samples) {
  constexpr float kMargin = static_cast<float>(kOcclusionMargin);
  const size_t base = samples.at(j, 0);
  float* __restrict angle = samples.angle.data() + base;
  float* __restrict confidence = samples.confidence.data() + base;
  const float* __restrict xs = samples.x.data() + base;
  const float* __restrict ys = samples.y.data() + base;
  const float* __restrict zs = samples.z.data() + base;
  if (occlusion) {
    for (int c = from; c < to; ++c) {
      if (angle[c] >= 0 && zs[c] > kMargin * ref.zbuffer.at<float>(static_cast<int>(ys[c]),
                                                                   static_cast<int>(xs[c]))) {
        angle[c] = -1;  // something nearer is in the way
      }
    }
  }
  if (!ref.has_depth) {
    std::fill(confidence + from, confidence + to, 1.0f);
    return;
  }
  // The reference's own depth, where it is confident, says what it sees
  // there: a point well behind that is hidden from it. Branchless (a column
  // the reference does not see reads pixel 0 and keeps its angle; without a
  // confidence map, a second read of the depth map stands in for its read,
  // then trust is 1), so that the loop vectorises, its reads gathered: with
  // the read of the confidence map conditional, it did not, and the test was
  // a third of the blend's time.
  const float* __restrict own = ref.own_depth.ptr<float>(0);
  const int own_step = static_cast<int>(ref.own_depth.step1());
  const bool confident = ref.has_confidence;
  const float* __restrict trusted = confident ? ref.confidence.ptr<float>(0) : own;
  const int trusted_step = confident ? static_cast<int>(ref.confidence.step1()) : own_step;
#pragma omp simd
  for (int c = from; c < to; ++c) {
    const bool sees = angle[c] >= 0;
    const auto col = static_cast<int>(xs[c]), row = static_cast<int>(ys[c]);
    const float seen = own[row * own_step + col];
    const float read = trusted[row * trusted_step + col];
    const float trust = confident ? read : 1.0f;
    const bool hidden = sees & (trust > 0) & (seen > 0) & (zs[c] > kMargin * seen);
    angle[c] = hidden ? -1.0f : angle[c];
    confidence[c] = sees & !hidden ? trust : 1.0f;
  }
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

#if defined(__x86_64__) && defined(__GNUC__)
// The byte of each lane of `word` that starts at bit `shift`, as a float.
[[gnu::target("avx2"), gnu::always_inline]] inline __m256 ByteAvx2(__m256i word, int shift) {
  return _mm256_cvtepi32_ps(
      _mm256_and_si256(_mm256_srli_epi32(word, shift), _mm256_set1_epi32(0xff)));
}

// BlendRowByReference's sums of one reference's samples, for AVX2: 8
// columns at a time from `from`, as many groups of 8 as fit before `to`; the
// first column not summed. The lanes do what the one-column loop does for
// each column, SampleBgrInside's arithmetic per channel, so the same sums to
// the bit; a column of weight 0 (or outside `mask`) adds 0 to them, which
// changes no sum, where the loop skips it (every column's position is one
// of the reference's pixels, ProjectRow's or the one it gives a column the
// reference does not see, so its taps are inside the image). A group of
// weight 0 is skipped.
[[gnu::target("avx2")]] int SumSamplesAvx2(const cv::Mat& image, float inverse_gain,
                                           const float* weight, const float* xs, const float* ys,
                                           const uchar* mask, int from, int to, float* total,
                                           float* sum_b, float* sum_g, float* sum_r) {
  const __m256 half = _mm256_set1_ps(0.5f), gain = _mm256_set1_ps(inverse_gain);
  const __m256i x_max = _mm256_set1_epi32(image.cols - 2),
                y_max = _mm256_set1_epi32(image.rows - 2);
  const __m256i step = _mm256_set1_epi32(static_cast<int>(image.step[0]));
  const __m256i three = _mm256_set1_epi32(3), two = _mm256_set1_epi32(2);
  const auto* pixels = reinterpret_cast<const int*>(image.data);
  float* sums[3] = {sum_b, sum_g, sum_r};
  int c = from;
  for (; c + 8 <= to; c += 8) {
    __m256 w = _mm256_loadu_ps(weight + c);
    if (mask != nullptr) {
      const __m256i in =
          _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(mask + c)));
      w = _mm256_and_ps(w, _mm256_castsi256_ps(_mm256_cmpgt_epi32(in, _mm256_setzero_si256())));
    }
    if (_mm256_movemask_ps(_mm256_cmp_ps(w, _mm256_setzero_ps(), _CMP_GT_OQ)) == 0) continue;
    const __m256 u = _mm256_sub_ps(_mm256_loadu_ps(xs + c), half);
    const __m256 v = _mm256_sub_ps(_mm256_loadu_ps(ys + c), half);
    const __m256i x0 = _mm256_min_epi32(_mm256_cvttps_epi32(u), x_max);
    const __m256i y0 = _mm256_min_epi32(_mm256_cvttps_epi32(v), y_max);
    const __m256 fx = _mm256_sub_ps(u, _mm256_cvtepi32_ps(x0));
    const __m256 fy = _mm256_sub_ps(v, _mm256_cvtepi32_ps(y0));
    // Each row's two taps as SampleBgrInside reads them: B0 G0 R0 B1 at the
    // left tap, R0 B1 G1 R1 two bytes on.
    const __m256i top =
        _mm256_add_epi32(_mm256_mullo_epi32(y0, step), _mm256_mullo_epi32(x0, three));
    const __m256i bottom = _mm256_add_epi32(top, step);
    const __m256i a = _mm256_i32gather_epi32(pixels, top, 1);
    const __m256i b = _mm256_i32gather_epi32(pixels, _mm256_add_epi32(top, two), 1);
    const __m256i d = _mm256_i32gather_epi32(pixels, bottom, 1);
    const __m256i e = _mm256_i32gather_epi32(pixels, _mm256_add_epi32(bottom, two), 1);
    _mm256_storeu_ps(total + c, _mm256_add_ps(_mm256_loadu_ps(total + c), w));
    for (int ch = 0; ch < 3; ++ch) {
      const __m256 left_top = ByteAvx2(a, 8 * ch), right_top = ByteAvx2(b, 8 * ch + 8);
      const __m256 left_bottom = ByteAvx2(d, 8 * ch), right_bottom = ByteAvx2(e, 8 * ch + 8);
      const __m256 upper =
          _mm256_add_ps(left_top, _mm256_mul_ps(fx, _mm256_sub_ps(right_top, left_top)));
      const __m256 lower =
          _mm256_add_ps(left_bottom, _mm256_mul_ps(fx, _mm256_sub_ps(right_bottom, left_bottom)));
      const __m256 colour =
          _mm256_mul_ps(_mm256_add_ps(upper, _mm256_mul_ps(fy, _mm256_sub_ps(lower, upper))), gain);
      float* out = sums[ch] + c;
      _mm256_storeu_ps(out, _mm256_add_ps(_mm256_loadu_ps(out), _mm256_mul_ps(w, colour)));
    }
  }
  return c;
}
#endif

// BlendPixel over columns [from, to) of the row ProjectRow and
// TestOcclusionInRow gave, reference-major: each step a loop over the row
// (the weights' vectorise), no per-pixel gathering of samples. The same
// weights as AngularWeights (one sample: any weight blends to its colour
// alone), times the confidence factor, the same sums in the same order.
// With kAvx2 (the AVX2 build only), the samples are summed 8 columns at a
// time (SumSamplesAvx2): the oracle's 3-reference pass on `forward` at
// 640x480 then took 6.3 ms on one thread, not 8.6.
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
#if defined(__x86_64__) && defined(__GNUC__)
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

// BlendRowBody compiled twice: for any x86-64 (SSE2, 4 floats a vector) and
// for AVX2 (8), chosen once by what the CPU has. No FMA in either: the
// same operations, rounded alike, so the same image on every machine.
void BlendRowPortable(const std::vector<BlendReference>& blend, const Eigen::Matrix3d& k_inv,
                      const cv::Mat& depth, const RenderOptions& options, int r, const uchar* mask,
                      RowSamples& row, PixelSamples& samples, cv::Vec3b* bgr, uchar* coverage) {
  BlendRowBody<false>(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
}

#if defined(__x86_64__) && defined(__GNUC__)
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
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) {
    BlendRowAvx2(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
    return;
  }
#endif
  BlendRowPortable(blend, k_inv, depth, options, r, mask, row, samples, bgr, coverage);
}

// Each reference's exposure gain against the others' (after Brown and Lowe's
// gain compensation of panoramas, in the log domain): on a grid of about
// kGainPixels pixels of the view, each reference that sees the point (and,
// with its own depth, is confident there) gives the grey level of its sample,
// saturated and dark ones left out. Then, 8 times in turn, each pixel's level
// a_p is the mean over its samples of log I_jp - g_j, and each reference's log
// gain g_j the median over its samples of log I_jp - a_p (robust to the
// points a reference sees otherwise: a highlight, a wrong depth), the logs
// centred to sum to 0 over the references: a view is rendered at their mean
// exposure (its own is unknown). A reference with too few samples, or fewer
// than 2 references, keeps gain 1.
std::vector<float> ExposureGains(const std::vector<BlendReference>& blend,
                                 const Eigen::Matrix3d& k_inv, const cv::Mat& depth) {
  const size_t k = blend.size();
  std::vector<float> gains(k, 1.0f);
  if (k < 2) return gains;
  // About kGainPixels pixels at any size: every 16th of every 16th row at
  // 640x480 (more cost the blend 10%), every 4th at 160x120 (fewer leave
  // an object on a plain background too few samples).
  constexpr double kGainPixels = 1200;
  const int stride = std::max(1, static_cast<int>(std::sqrt(depth.total() / kGainPixels)));
  constexpr float kMinConfidence = 0.5f;
  constexpr float kDark = 8, kBright = 247;  // usable grey levels of a sample, all channels
  constexpr int kMinSamples = 32;
  // The samples of each grid row, grouped by pixel: log grey level and
  // reference, and where each pixel's end. Rows in parallel (a tenth of the
  // blend's time at 640x480, all of it serial before), joined in order.
  struct GridRow {
    std::vector<float> level;
    std::vector<int> reference;
    std::vector<size_t> pixel_end;
  };
  const int first_row = stride / 2, grid_rows = (depth.rows - first_row + stride - 1) / stride;
  std::vector<GridRow> grid(static_cast<size_t>(std::max(grid_rows, 0)));
#pragma omp parallel
  {
    RowSamples row(k, depth.cols);
#pragma omp for schedule(dynamic, 1)
    for (int g = 0; g < grid_rows; ++g) {
      const int r = first_row + g * stride;
      GridRow& out = grid[static_cast<size_t>(g)];
      const float* row_depth = depth.ptr<float>(r);
      for (int c = stride / 2; c < depth.cols; c += stride) {
        const size_t first = out.level.size();
        for (size_t j = 0; j < k; ++j) {  // the grid's columns only
          ProjectRow(blend[j], j, k_inv, row_depth, r, c, c + 1, row);
          TestOcclusionInRow(blend[j], j, false, c, c + 1, row);
        }
        for (size_t j = 0; j < k; ++j) {
          const size_t i = row.at(j, c);
          if (!(row.angle[i] >= 0) || (blend[j].has_depth && row.confidence[i] < kMinConfidence)) {
            continue;
          }
          float colour[3] = {0, 0, 0};
          SampleU8<3>(blend[j].colour, row.x[i], row.y[i], colour);
          const float lo = std::min({colour[0], colour[1], colour[2]}),
                      hi = std::max({colour[0], colour[1], colour[2]});
          if (lo < kDark || hi > kBright) continue;
          out.level.push_back(std::log((colour[0] + colour[1] + colour[2]) / 3));
          out.reference.push_back(static_cast<int>(j));
        }
        if (out.level.size() - first < 2) {  // nothing to compare
          out.level.resize(first);
          out.reference.resize(first);
        } else {
          out.pixel_end.push_back(out.level.size());
        }
      }
    }
  }
  std::vector<float> level;
  std::vector<int> reference;
  std::vector<size_t> pixel_start{0};
  for (const GridRow& g : grid) {
    const size_t offset = level.size();
    level.insert(level.end(), g.level.begin(), g.level.end());
    reference.insert(reference.end(), g.reference.begin(), g.reference.end());
    for (const size_t end : g.pixel_end) pixel_start.push_back(offset + end);
  }
  std::vector<std::vector<float>> residuals(k);
  for (size_t j = 0; j < k; ++j) residuals[j].reserve(level.size() / k + 1);
  std::vector<double> log_gain(k, 0.0);
  for (int iteration = 0; iteration < 8; ++iteration) {
    for (auto& r : residuals) r.clear();
    for (size_t p = 0; p + 1 < pixel_start.size(); ++p) {
      double a = 0;
      for (size_t s = pixel_start[p]; s < pixel_start[p + 1]; ++s) {
        a += level[s] - log_gain[static_cast<size_t>(reference[s])];
      }
      a /= static_cast<double>(pixel_start[p + 1] - pixel_start[p]);
      for (size_t s = pixel_start[p]; s < pixel_start[p + 1]; ++s) {
        residuals[static_cast<size_t>(reference[s])].push_back(static_cast<float>(level[s] - a));
      }
    }
    double sum = 0;
    int counted = 0;
    for (size_t j = 0; j < k; ++j) {
      std::vector<float>& r = residuals[j];
      if (r.size() < kMinSamples) {
        log_gain[j] = 0;
        continue;
      }
      std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
      log_gain[j] = r[r.size() / 2];
      sum += log_gain[j];
      ++counted;
    }
    for (size_t j = 0; j < k; ++j) {
      if (residuals[j].size() >= kMinSamples) log_gain[j] -= sum / counted;
    }
  }
  for (size_t j = 0; j < k; ++j) gains[j] = static_cast<float>(std::exp(log_gain[j]));
  return gains;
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

// --- plane sweep (Yang et al.; Collins' space sweep) -----------------------

cv::Mat PlaneSweepDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                        const RenderOptions& options) {
  const cv::Size size(target.width(), target.height());
  const int k = static_cast<int>(refs.size());
  std::vector<EpipolarGeometry> geometry;
  for (const ReferenceView& ref : refs) geometry.emplace_back(target, ref.camera);
  const Eigen::Matrix3d k_target_inv = target.intrinsics().K().inverse();
  std::vector<cv::Mat> grey;
  for (const ReferenceView& ref : refs) grey.push_back(ToGrey(ref.bgr));
  cv::Mat best_cost(size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat depth(size, CV_32FC1, cv::Scalar(kNoDepth));
  const int planes = options.planes;
  const double s_far = 1.0 / options.depth_range.far, s_near = 1.0 / options.depth_range.near;
  const float truncation = static_cast<float>(options.truncation);
  // Out-of-image pixels warp to NaN, so that any difference with them is NaN
  // and is replaced by the truncation below.
  const float kOutside = std::numeric_limits<float>::quiet_NaN();
  std::vector<cv::Mat> warped(k);
  cv::Mat cost, diff;
  const int anchor = static_cast<int>(BestAligned(target, refs, PlaneDepth(options)));
  for (int i = 0; i < planes; ++i) {
    const double d = 1.0 / (s_far + (s_near - s_far) * i / (planes - 1));
    for (int j = 0; j < k; ++j) {
      // The plane z = d of the target: x_ref ~ K_ref (R + t n^T / d) K_target^-1 x.
      Eigen::Matrix3d m = geometry[j].rotation();
      m.col(2) += geometry[j].translation() / d;
      const Eigen::Matrix3d h = refs[j].camera.intrinsics().K() * m * k_target_inv;
      cv::warpPerspective(grey[j], warped[j], ToOpenCvHomography(h), size,
                          cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                          cv::Scalar(kOutside));
    }
    // Truncated differences of the anchor with each other reference, the
    // same cost as the epipolar search.
    cost = cv::Mat::zeros(size, CV_32FC1);
    for (int b = 0; b < k; ++b) {
      if (b == anchor) continue;
      cv::absdiff(warped[anchor], warped[b], diff);
      cv::patchNaNs(diff, truncation);
      cv::min(diff, truncation, diff);
      cost += diff;
    }
    cv::boxFilter(cost, cost, -1, cv::Size(options.window, options.window));
    cv::Mat better = cost < best_cost;
    cost.copyTo(best_cost, better);
    depth.setTo(static_cast<float>(d), better);
  }
  return depth;
}

// --- RenderView's steps ------------------------------------------------------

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

// kDepth's references: the first `options.refs` (the caller's best) blend;
// the rest only fill what those do not see.
std::pair<std::vector<ReferenceView>, std::vector<ReferenceView>> SplitForDepth(
    const std::vector<ReferenceView>& refs, const RenderOptions& options) {
  const size_t used = std::min(refs.size(), static_cast<size_t>(options.refs));
  return {{refs.begin(), refs.begin() + static_cast<std::ptrdiff_t>(used)},
          {refs.begin() + static_cast<std::ptrdiff_t>(used), refs.end()}};
}

// The meshes' maps of `refs` (those that have one).
std::vector<DepthMapView> MapsOf(const std::vector<ReferenceView>& refs) {
  std::vector<DepthMapView> maps;
  for (const ReferenceView& ref : refs) {
    if (ref.depth.empty()) continue;
    maps.push_back({ref.camera, ref.mesh_depth.empty() ? MeshDepthOf(ref) : ref.mesh_depth, {}});
  }
  return maps;
}

// kDepth: the references' depth maps rasterised into the target, the best
// aligned one's first (the surface the target sees is in front in it too,
// but where its map is wrong), the next used ones' into what it leaves, the
// spare references' into what those leave; then the far side of what
// surrounds a hole, else the far end of the depth range, so that no pixel is
// left without depth. Rasterising each map only into the holes of the ones
// before skips most of their triangles: on `forward` at 640x480 with 3
// references (BM_RenderDepth640x480, loaded machine) 164 ms against 251 ms
// for z-buffering every used map whole, and `ibr bench render --quick`
// `depth` PSNR forward / object / orbit / corridor 28.31 / 27.49 / 22.01 /
// 24.04 dB against 28.31 / 27.24 / 21.99 / 24.06.
cv::Mat DepthFromReferenceMaps(const Camera& target, const std::vector<ReferenceView>& refs,
                               const RenderOptions& options) {
  const auto [used, spare] = SplitForDepth(refs, options);
  cv::Mat depth = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  std::vector<DepthMapView> maps = MapsOf(used);
  for (const DepthMapView& map : MapsOf(spare)) maps.push_back(map);
  RasteriseInTurn(target, maps, DepthWarpOptions(), depth);
  FillDepthHoles(depth, static_cast<float>(options.depth_range.far));
  return depth;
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

// kDepth's blend: the used references, then the spare ones where those see
// nothing, then the colour around what no reference sees, never black.
void BlendReferenceDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                         const cv::Mat& depth, const RenderOptions& options, cv::Mat* bgr,
                         cv::Mat* coverage) {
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
  if (!spare.empty() && cv::countNonZero(*coverage) < static_cast<int>(coverage->total())) {
    BlendInto(target, spare, depth, options, of(used.size(), spare.size()), *coverage == 0, bgr,
              coverage);
  }
  FillColourHoles(*coverage, *bgr);
}

// The per-pixel depth of the chosen method, which is not kNearest.
cv::Mat TargetDepth(const Camera& target, const std::vector<ReferenceView>& refs,
                    const RenderOptions& options, const MethodChoice& choice,
                    RenderResult::MeshStats* mesh) {
  if (choice.method == RenderMethod::kHomography) {
    return PlaneDepthMap(choice.plane, target.width(), target.height());
  }
  if (choice.method == RenderMethod::kOracle) return options.oracle_depth;
  if (choice.method == RenderMethod::kDepth) return DepthFromReferenceMaps(target, refs, options);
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
    result.depth = TargetDepth(target, refs, options, choice, &result.mesh);
    // The oracle given more references than it blends does as kDepth does
    // with them: the floor of that same blend, with the true depth.
    if (choice.method == RenderMethod::kDepth ||
        (choice.method == RenderMethod::kOracle &&
         refs.size() > static_cast<size_t>(options.refs))) {
      BlendReferenceDepth(target, refs, result.depth, options, &result.bgr, &result.coverage);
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
