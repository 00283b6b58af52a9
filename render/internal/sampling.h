#ifndef IBR_RENDER_INTERNAL_SAMPLING_H_
#define IBR_RENDER_INTERNAL_SAMPLING_H_

// Image sampling shared by the renderers (internal to render/). Coordinates
// are continuous with pixel centres at +0.5, as everywhere in ibr.

#include <algorithm>
#include <cstdint>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/imgproc.hpp>

namespace ibr {

// Bilinear sample of a CV_8UC(n) image at (x, y), pixel centres at +0.5, into
// floats (0..255); false outside the area where all four taps exist. It reads
// the bytes as they are, not a float copy of the image (a colour image as floats
// is 12 bytes a pixel, written anew for every rendered view).
// Always inlined: called per sample from more than one loop, where GCC would
// otherwise make it a call.
template <int kChannels>
[[gnu::always_inline]] inline bool SampleU8(const cv::Mat& image, double x, double y, float* out) {
  const double u = x - 0.5, v = y - 0.5;
  if (!(u >= 0 && v >= 0 && u <= image.cols - 1 && v <= image.rows - 1)) return false;
  const int x0 = std::min(static_cast<int>(u), image.cols - 2);
  const int y0 = std::min(static_cast<int>(v), image.rows - 2);
  const float fx = static_cast<float>(u - x0), fy = static_cast<float>(v - y0);
  const uchar* r0 = image.ptr<uchar>(y0) + x0 * kChannels;
  const uchar* r1 = image.ptr<uchar>(y0 + 1) + x0 * kChannels;
  for (int c = 0; c < kChannels; ++c) {
    const float a = r0[c], b = r0[c + kChannels], d = r1[c], e = r1[c + kChannels];
    const float top = a + fx * (b - a);
    const float bottom = d + fx * (e - d);
    out[c] = top + fy * (bottom - top);
  }
  return true;
}

#if defined(__SSE2__)
// SampleU8<3>'s sample of a CV_8UC3 image at (x, y), where its four taps are
// all inside the image (the caller has checked), as B, G, R and a lane of no
// meaning: the same arithmetic in 4 lanes at once, so the same values. Each
// row's two taps are two 4-byte loads, the second 2 bytes on, that read
// nothing past the right tap: B0 G0 R0 B1 and R0 B1 G1 R1.
[[gnu::always_inline]] inline __m128 SampleBgrInside(const cv::Mat& image, float x, float y) {
  // x - 0.5 is exact in float for x under 2^22, as SampleU8's double.
  const float u = x - 0.5f, v = y - 0.5f;
  const int x0 = std::min(static_cast<int>(u), image.cols - 2);
  const int y0 = std::min(static_cast<int>(v), image.rows - 2);
  const __m128 fx = _mm_set1_ps(u - static_cast<float>(x0));
  const __m128 fy = _mm_set1_ps(v - static_cast<float>(y0));
  auto taps = [](const uchar* p, __m128* left, __m128* right) {
    uint32_t a, b;
    std::memcpy(&a, p, 4);
    std::memcpy(&b, p + 2, 4);
    const __m128i zero = _mm_setzero_si128();
    const __m128i l =
        _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(static_cast<int>(a)), zero), zero);
    const __m128i r = _mm_unpacklo_epi16(
        _mm_unpacklo_epi8(_mm_cvtsi32_si128(static_cast<int>(b >> 8)), zero), zero);
    *left = _mm_cvtepi32_ps(l);
    *right = _mm_cvtepi32_ps(r);
  };
  __m128 a, b, d, e;
  taps(image.ptr<uchar>(y0) + x0 * 3, &a, &b);
  taps(image.ptr<uchar>(y0 + 1) + x0 * 3, &d, &e);
  const __m128 top = _mm_add_ps(a, _mm_mul_ps(fx, _mm_sub_ps(b, a)));
  const __m128 bottom = _mm_add_ps(d, _mm_mul_ps(fx, _mm_sub_ps(e, d)));
  return _mm_add_ps(top, _mm_mul_ps(fy, _mm_sub_ps(bottom, top)));
}
#endif

// The (2r+1)^2 patch of a CV_32FC1 image centred at a continuous coordinate,
// by bilinear interpolation: every tap shares the centre's fractional offset,
// so the weights are computed once. False where the patch leaves the image.
inline bool SamplePatch(const cv::Mat& grey, double x, double y, int r, float* out) {
  const double u = x - 0.5 - r, v = y - 0.5 - r;  // top-left tap, OpenCV indices
  if (!(u >= 0 && v >= 0 && u + 2 * r < grey.cols - 1 && v + 2 * r < grey.rows - 1)) return false;
  const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
  const float fx = static_cast<float>(u - x0), fy = static_cast<float>(v - y0);
  const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
  const int side = 2 * r + 1;
  for (int dy = 0; dy < side; ++dy) {
    const float* top = grey.ptr<float>(y0 + dy) + x0;
    const float* bottom = grey.ptr<float>(y0 + dy + 1) + x0;
    for (int dx = 0; dx < side; ++dx) {
      *out++ = w00 * top[dx] + w10 * top[dx + 1] + w01 * bottom[dx] + w11 * bottom[dx + 1];
    }
  }
  return true;
}

// CV_8UC3 BGR to CV_32FC1 grey levels (0..255).
// OpenCV puts pixel centres at integers: a homography of ours (centres at
// +0.5), conjugated for cv::warpPerspective.
inline cv::Mat ToOpenCvHomography(const Eigen::Matrix3d& h) {
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = shift(1, 2) = 0.5;
  const Eigen::Matrix3d m = shift.inverse() * h * shift;
  cv::Mat out(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.at<double>(r, c) = m(r, c);
  }
  return out;
}

inline cv::Mat ToGrey(const cv::Mat& bgr) {
  cv::Mat grey, f;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(f, CV_32F);
  return f;
}

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_SAMPLING_H_
