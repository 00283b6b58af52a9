#ifndef IBR_RENDER_INTERNAL_BLEND_AVX2_H_
#define IBR_RENDER_INTERNAL_BLEND_AVX2_H_

// The blend's AVX2 code, internal to render/blend.cc: only its AVX2 build
// calls it, on a CPU that has AVX2.

#include "render/internal/cpu_dispatch.h"

#if IBR_AVX2_BUILD
#include <immintrin.h>

#include <opencv2/core/mat.hpp>

namespace ibr {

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
[[gnu::target("avx2")]] inline int SumSamplesAvx2(const cv::Mat& image, float inverse_gain,
                                                  const float* weight, const float* xs,
                                                  const float* ys, const uchar* mask, int from,
                                                  int to, float* total, float* sum_b, float* sum_g,
                                                  float* sum_r) {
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

}  // namespace ibr
#endif

#endif  // IBR_RENDER_INTERNAL_BLEND_AVX2_H_
