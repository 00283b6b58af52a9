#ifndef IBR_RENDER_INTERNAL_MESH_RASTER_H_
#define IBR_RENDER_INTERNAL_MESH_RASTER_H_

// The depth maps' meshes as the rasterisers draw them, internal to render/:
// shared by RasteriseIntoHoles (render/depth_warp.cc) and RasteriseInTurn
// (render/rasterise_in_turn.cc). Always inlined: the AVX2 build of
// RasteriseInTurn's blocks compiles them (render/internal/cpu_dispatch.h).

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "scene/camera.h"

namespace ibr {

// A reference pixel's vertex in the target: image position and 1/depth
// (affine in the image over a planar triangle, so it interpolates exactly);
// inverse 0 marks a vertex that takes no part (in RasteriseInTurn, at x and y
// NaN too).
struct Vertex {
  float x = 0, y = 0;
  float inverse = 0;
  float depth = 0;  // in the reference, for the jump test
};

// The mesh's vertex spacing, in reference pixels: about one target pixel.
// A reference sharper than the target (its focal length, in pixels, a
// multiple of the target's) would otherwise draw several triangles per
// target pixel, at no gain: a 640x480 map into a 320x240 view drew four.
inline int MeshStride(const Camera& reference, const Camera& target) {
  const double ratio = reference.intrinsics().fx / target.intrinsics().fx;
  return std::clamp(static_cast<int>(std::floor(ratio + 1e-9)), 1, 8);
}

// The pixels, of `n` along an axis, whose centres (at +0.5: pixel i covers
// [i, i + 1)) lie in [lo, hi]: first to last, none where first > last.
// Clamped in float first: a vertex just in front of the target projects far
// outside it, beyond what an int holds.
struct PixelSpan {
  int first, last;
};
[[gnu::always_inline]] inline PixelSpan CentresIn(float lo, float hi, int n) {
  const auto last = static_cast<float>(n - 1);
  return {static_cast<int>(std::ceil(std::clamp(lo - 0.5f, 0.0f, last + 1))),
          static_cast<int>(std::floor(std::clamp(hi - 0.5f, -1.0f, last)))};
}

// Which pixels of the target are holes (its depth at 0), a bit each (small
// enough to stay in cache), so that whether a box holds one costs a word or
// two per row of it. Bit i of a row's word w is its pixel 64 w + i.
class HoleBits {
 public:
  // Every pixel may be a hole until Refill says which are.
  explicit HoleBits(cv::Size size)
      : words_((size.width + 63) / 64),
        width_(size.width),
        height_(size.height),
        bits_(static_cast<size_t>(words_) * size.height, ~uint64_t{0}) {}

  // Gives each hole of `depth` the nearest surface any of `nearest` (inverse
  // depths, larger is nearer, 0: none; none: the holes stay) holds there,
  // then records the holes left, in one pass: only over the bytes (8 pixels
  // of a row) that held one, as `depth`'s holes are only ever filled. The
  // number of holes.
  int Refill(const std::vector<cv::Mat>& nearest, cv::Mat& depth) {
    int holes = 0;
    const int row_bytes = (width_ + 7) / 8;
#pragma omp parallel reduction(+ : holes)
    {
      std::vector<const float*> drawn(nearest.size());
#pragma omp for schedule(static)
      for (int y = 0; y < height_; ++y) {
        float* out = depth.ptr<float>(y);
        for (size_t i = 0; i < nearest.size(); ++i) drawn[i] = nearest[i].ptr<float>(y);
        auto* bytes = reinterpret_cast<uint8_t*>(&bits_[static_cast<size_t>(y) * words_]);
        for (int b = 0; b < row_bytes; ++b) {
          if (bytes[b] == 0) continue;  // no hole there, nor ever again
          const int x0 = 8 * b, x1 = std::min(x0 + 8, width_);
          unsigned byte = 0;
          for (int x = x0; x < x1; ++x) {
            if (out[x] == 0) {
              float best = 0;
              for (const float* d : drawn) best = std::max(best, d[x]);
              if (best > 0) out[x] = 1.0f / best;
            }
            byte |= static_cast<unsigned>(out[x] == 0) << (x - x0);
          }
          bytes[b] = static_cast<uint8_t>(byte);
          holes += std::popcount(byte);
        }
      }
    }
    return holes;
  }

  // Whether a pixel of columns `c` and rows `r` is a hole.
  [[gnu::always_inline]] bool Any(PixelSpan c, PixelSpan r) const {
    if (c.first > c.last || r.first > r.last) return false;
    const int w0 = c.first / 64, w1 = c.last / 64;
    const uint64_t head = ~uint64_t{0} << (c.first % 64), tail = ~uint64_t{0} >> (63 - c.last % 64);
    for (int y = r.first; y <= r.last; ++y) {
      const uint64_t* row = &bits_[static_cast<size_t>(y) * words_];
      if (w0 == w1) {
        if (row[w0] & head & tail) return true;
        continue;
      }
      uint64_t any = (row[w0] & head) | (row[w1] & tail);
      for (int w = w0 + 1; w < w1; ++w) any |= row[w];
      if (any) return true;
    }
    return false;
  }

  // Whether a pixel centre in [x_lo, x_hi] x [y_lo, y_hi] (target pixel
  // coordinates, centres at +0.5) is a hole.
  [[gnu::always_inline]] bool Any(float x_lo, float x_hi, float y_lo, float y_hi) const {
    return Any(CentresIn(x_lo, x_hi, width_), CentresIn(y_lo, y_hi, height_));
  }

 private:
  static_assert(std::endian::native == std::endian::little, "a row's bytes are its words'");
  int words_, width_, height_;
  std::vector<uint64_t> bits_;
};

// Draws one triangle into a z-buffer of inverse depths (larger is nearer):
// every pixel centre inside it (edges included, so that neighbours leave no
// crack) keeps the larger of what it has and the triangle's 1/depth there.
//
// With `holes`, only into the target's holes: a triangle whose pixel
// centres hold none is left before it is set up.
[[gnu::always_inline]] inline void DrawTriangle(const Vertex& p0, const Vertex& p1,
                                                const Vertex& p2, cv::Mat& nearest,
                                                const HoleBits* holes) {
  const auto [x_lo, x_hi] =
      CentresIn(std::min({p0.x, p1.x, p2.x}), std::max({p0.x, p1.x, p2.x}), nearest.cols);
  const auto [y_lo, y_hi] =
      CentresIn(std::min({p0.y, p1.y, p2.y}), std::max({p0.y, p1.y, p2.y}), nearest.rows);
  // A triangle whose box holds no pixel centre leaves before the division
  // (a mesh of several vertices per target pixel has many).
  if (x_lo > x_hi || y_lo > y_hi) return;
  if (holes != nullptr && !holes->Any({x_lo, x_hi}, {y_lo, y_hi})) return;
  const float area = (p1.x - p0.x) * (p2.y - p0.y) - (p2.x - p0.x) * (p1.y - p0.y);
  if (std::abs(area) < 1e-8f) return;
  const float inv_area = 1.0f / area;
  for (int y = y_lo; y <= y_hi; ++y) {
    float* row = nearest.ptr<float>(y);
    const float py = y + 0.5f;
    for (int x = x_lo; x <= x_hi; ++x) {
      const float px = x + 0.5f;
      // Barycentric coordinates of the pixel centre.
      const float b1 = ((px - p0.x) * (p2.y - p0.y) - (p2.x - p0.x) * (py - p0.y)) * inv_area;
      const float b2 = ((p1.x - p0.x) * (py - p0.y) - (px - p0.x) * (p1.y - p0.y)) * inv_area;
      const float b0 = 1.0f - b1 - b2;
      constexpr float kEdge = -1e-5f;
      if (b0 < kEdge || b1 < kEdge || b2 < kEdge) continue;
      const float inverse = b0 * p0.inverse + b1 * p1.inverse + b2 * p2.inverse;
      row[x] = std::max(row[x], inverse);
    }
  }
}

// Whether a triangle of the mesh spans a surface: its vertices all take
// part and their depths differ by at most `max_ratio`.
[[gnu::always_inline]] inline bool Spans(const Vertex& a, const Vertex& b, const Vertex& c,
                                         float max_ratio) {
  // A vertex that takes no part has depth 0: then lo is 0. No branch.
  const float lo = std::min({a.depth, b.depth, c.depth}),
              hi = std::max({a.depth, b.depth, c.depth});
  return (lo > 0) & (hi <= max_ratio * lo);
}

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_MESH_RASTER_H_
