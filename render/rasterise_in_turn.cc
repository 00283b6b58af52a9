// RasteriseInTurn (render/depth_warp.h): the references' meshes drawn into
// the target one after another, each only into the holes the ones before it
// left. Its blocks are drawn by a kernel built for any x86-64 and for AVX2
// (render/internal/cpu_dispatch.h).

#include <glog/logging.h>
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstddef>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "render/depth_warp.h"
#include "render/internal/cpu_dispatch.h"
#include "render/internal/mesh_raster.h"

namespace ibr {
namespace {

constexpr int kBlock = 16;  // grid cells per side of a block of a map's grid

// One map's projection into the target: q ~ z * a p + b for the pixel p
// (homogeneous, centres at +0.5) at depth z.
struct MapProjection {
  Eigen::Matrix3d a;
  Eigen::Vector3d b;
  int stride = 1;
  int w = 0, h = 0;  // vertices along each axis

  MapProjection(const Camera& target, const DepthMapView& map, int min_stride) {
    const Rigid3d t_from_r = target.cam_from_world() * map.camera.cam_from_world().Inverse();
    const Eigen::Matrix3d k_t = target.intrinsics().K();
    a = k_t * t_from_r.rotation.toRotationMatrix() * map.camera.intrinsics().K().inverse();
    b = k_t * t_from_r.translation;
    stride = std::max(min_stride, MeshStride(map.camera, target));
    w = (map.camera.width() - 1) / stride + 1;
    h = (map.camera.height() - 1) / stride + 1;
  }

  [[gnu::always_inline]] Eigen::Vector3d Ray(int r, int c) const {
    return a * Eigen::Vector3d(c * stride + 0.5, r * stride + 0.5, 1.0);
  }
};

// What drawing one map needs, the same for all its blocks.
struct MapPass {
  const DepthMapView& map;
  MapProjection p;
  Eigen::Vector3d step;  // a vertex's ray to the next one's along a row
  // The target's holes; `cull` is null where every pixel is one (nothing to
  // cull by), else `holes`.
  const HoleBits& holes;
  const HoleBits* cull;
  // The confidence a vertex needs to take part: min_confidence, or -inf for
  // a map without confidences (its depth then stands in for them).
  float floor;
  bool confident;  // the map has confidences
  float max_ratio;
  float planar_tolerance;
  int blocks_x;
};

// Into [lo, hi], the least and largest depth of the `n` vertices `stride`
// pixels apart from `depth` that take part (depth > 0, `confidence` at least
// `floor`), as selects so that the loop vectorises.
[[gnu::always_inline]] inline void BoundDepths(const float* depth, const float* confidence,
                                               float floor, int n, int stride, float& lo,
                                               float& hi) {
  float l = lo, h = hi;
#pragma omp simd reduction(min : l) reduction(max : h)
  for (int i = 0; i < n; ++i) {
    const float z = depth[i * stride];
    const bool part = (z > 0) & (confidence[i * stride] >= floor);
    l = std::min(l, part ? z : std::numeric_limits<float>::infinity());
    h = std::max(h, part ? z : 0.0f);
  }
  lo = l;
  hi = h;
}

// Whether the vertices [r0, r1] x [c0, c1] of the pass's map can draw into a
// hole (a pixel centre within a pixel of their bound): every point of them
// lies, in 3D, in the frustum between the block's least and largest depth
// over its corner rays, which projects inside the hull of its 8 corners.
// False also where the block has no vertex.
[[gnu::always_inline]] inline bool BlockMeetsHoles(const MapPass& pass, int r0, int r1, int c0,
                                                   int c1) {
  const MapProjection& p = pass.p;
  float lo = std::numeric_limits<float>::infinity(), hi = 0;
  for (int r = r0; r <= r1; ++r) {
    const float* depth = pass.map.depth.ptr<float>(r * p.stride) + c0 * p.stride;
    const float* confidence =
        pass.confident ? pass.map.confidence.ptr<float>(r * p.stride) + c0 * p.stride : depth;
    // A stride of 1 (the usual) has a loop of its own, over contiguous floats.
    if (p.stride == 1) {
      BoundDepths(depth, confidence, pass.floor, c1 - c0 + 1, 1, lo, hi);
    } else {
      BoundDepths(depth, confidence, pass.floor, c1 - c0 + 1, p.stride, lo, hi);
    }
  }
  if (hi == 0) return false;
  float x_lo = std::numeric_limits<float>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (int corner = 0; corner < 4; ++corner) {
    const Eigen::Vector3d ray = p.Ray(corner < 2 ? r0 : r1, corner % 2 == 0 ? c0 : c1);
    for (const float z : {lo, hi}) {
      const Eigen::Vector3d q = static_cast<double>(z) * ray + p.b;
      if (!(q.z() > 1e-9)) return true;  // reaches behind the target: no bound
      const auto x = static_cast<float>(q.x() / q.z()), y = static_cast<float>(q.y() / q.z());
      x_lo = std::min(x_lo, x);
      x_hi = std::max(x_hi, x);
      y_lo = std::min(y_lo, y);
      y_hi = std::max(y_hi, y);
    }
  }
  return pass.holes.Any(x_lo - 1, x_hi + 1, y_lo - 1, y_hi + 1);
}

// `n` vertices of one row of the pass's map from `ray` (the first one's),
// `stride` pixels apart, into `out`: a loop without branches, which GCC
// vectorises; a vertex that takes no part, or is behind the target, at (NaN,
// NaN), its inverse and depth 0.
[[gnu::always_inline]] inline void ProjectVertexRow(const MapPass& pass, const Eigen::Vector3d& ray,
                                                    const float* depth_row,
                                                    const float* confidence_row, int stride, int n,
                                                    Vertex* out) {
  constexpr float kNoPart = std::numeric_limits<float>::quiet_NaN();
  const double ax = ray.x(), ay = ray.y(), az = ray.z();
  const double sx = pass.step.x(), sy = pass.step.y(), sz = pass.step.z();
  const double bx = pass.p.b.x(), by = pass.p.b.y(), bz = pass.p.b.z();
  const float floor = pass.floor;
#pragma omp simd
  for (int i = 0; i < n; ++i) {
    const float z = depth_row[i * stride];
    const double d = z, f = i;
    const double qx = d * (ax + f * sx) + bx, qy = d * (ay + f * sy) + by,
                 qz = d * (az + f * sz) + bz;
    // Takes part, and is in front of the target.
    const bool ok = (z > 0) & (confidence_row[i * stride] >= floor) & (qz > 1e-9);
    // One division: x and y in double to within an ulp, then float.
    const double inverse = 1.0 / qz;
    out[i].x = ok ? static_cast<float>(qx * inverse) : kNoPart;
    out[i].y = ok ? static_cast<float>(qy * inverse) : kNoPart;
    out[i].inverse = ok ? static_cast<float>(inverse) : 0.0f;
    out[i].depth = ok ? z : 0.0f;
  }
}

// A block's projected vertices, `w` per row.
struct BlockVertices {
  const Vertex* vertices;
  int w;
  const Vertex& at(int r, int c) const { return vertices[static_cast<size_t>(r) * w + c]; }
};

// The vertices [r0, r1] x [c0, c1] of the pass's map, projected into
// `block` (c1 - c0 + 1 per row).
[[gnu::always_inline]] inline void ProjectBlock(const MapPass& pass, int r0, int r1, int c0, int c1,
                                                Vertex* block) {
  const MapProjection& p = pass.p;
  const int bw = c1 - c0 + 1;
  for (int r = r0; r <= r1; ++r) {
    const float* depth_row = pass.map.depth.ptr<float>(r * p.stride) + c0 * p.stride;
    const float* confidence_row =
        pass.confident ? pass.map.confidence.ptr<float>(r * p.stride) + c0 * p.stride : depth_row;
    Vertex* out = &block[static_cast<size_t>(r - r0) * bw];
    if (p.stride == 1) {
      ProjectVertexRow(pass, p.Ray(r, c0), depth_row, confidence_row, 1, bw, out);
    } else {
      ProjectVertexRow(pass, p.Ray(r, c0), depth_row, confidence_row, p.stride, bw, out);
    }
  }
}

// Whether the vertices [r0, r1] x [c0, c1] of `block` all take part and lie
// on one plane of the reference: their inverse depths (in the reference)
// affine over its pixel grid to within `tolerance` of themselves. A strip one
// cell wide is not: any two lines of vertices are affine across it, a depth
// jump between them too.
[[gnu::always_inline]] inline bool Planar(const BlockVertices& block, int r0, int r1, int c0,
                                          int c1, float tolerance) {
  if (r1 - r0 < 2 || c1 - c0 < 2) return false;
  const Vertex &a = block.at(r0, c0), &b = block.at(r0, c1), &c = block.at(r1, c0),
               &d = block.at(r1, c1);
  if (a.inverse == 0 || b.inverse == 0 || c.inverse == 0 || d.inverse == 0) return false;
  const float i00 = 1 / a.depth, i01 = 1 / b.depth, i10 = 1 / c.depth, i11 = 1 / d.depth;
  if (std::abs(i00 + i11 - i01 - i10) > tolerance * i00) return false;  // no twist
  const float per_row = (i10 - i00) / static_cast<float>(r1 - r0),
              per_col = (i01 - i00) / static_cast<float>(c1 - c0);
  for (int r = r0; r <= r1; ++r) {
    const Vertex* row = &block.at(r, 0);
    const float start = i00 + static_cast<float>(r - r0) * per_row;
    bool off = false;
    for (int col = c0; col <= c1; ++col) {
      const float expected = start + static_cast<float>(col - c0) * per_col;
      // A vertex that takes no part has depth 0: 1 / 0 is off any plane.
      off |= !(std::abs(1 / row[col].depth - expected) <= tolerance * expected);
    }
    if (off) return false;
  }
  return true;
}

// Whether a triangle of the vertices [r0, r1] x [c0, c1] of `block` can
// draw into a hole: a pixel centre in the box of those that take part is one.
[[gnu::always_inline]] inline bool SquareMeetsHoles(const BlockVertices& block, int r0, int r1,
                                                    int c0, int c1, const HoleBits& holes) {
  float x_lo = std::numeric_limits<float>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  for (int r = r0; r <= r1; ++r) {
    const Vertex* row = &block.at(r, 0);
    for (int c = c0; c <= c1; ++c) {
      // A vertex that takes no part is at NaN: std::min and std::max keep
      // their first argument against it.
      x_lo = std::min(x_lo, row[c].x);
      x_hi = std::max(x_hi, row[c].x);
      y_lo = std::min(y_lo, row[c].y);
      y_hi = std::max(y_hi, row[c].y);
    }
  }
  return x_lo <= x_hi && holes.Any(x_lo, x_hi, y_lo, y_hi);
}

// Draws the cells [0, rows) x [0, cols) of `block` into `nearest`: a square
// of cells as two triangles where it is planar (and more than one cell),
// else split in four down to single cells, each drawn as two triangles
// where they span no depth jump. With `cull`, only into its holes, and a
// square of 3 or 4 cells a side that is split is left whole where the box of
// its vertices holds no hole (the side where that test saves the most
// triangle set-ups for what it costs). The squares wait on a stack, visited
// in the order of a recursion, which would not inline into the AVX2 build.
[[gnu::always_inline]] inline void DrawCells(const BlockVertices& block, int rows, int cols,
                                             float tolerance, float max_ratio, const HoleBits* cull,
                                             cv::Mat& nearest) {
  struct Square {
    int r0, r1, c0, c1;
  };
  // Each split waits 3 squares and halves the longer side: 4 splits from
  // kBlock cells down to one.
  static_assert(kBlock <= 16);
  std::array<Square, 16> stack;
  int waiting = 0;
  stack[waiting++] = {0, rows, 0, cols};
  while (waiting > 0) {
    const auto [r0, r1, c0, c1] = stack[--waiting];
    const bool single = r1 - r0 == 1 && c1 - c0 == 1;
    if (single || (tolerance > 0 && Planar(block, r0, r1, c0, c1, tolerance))) {
      const Vertex &v00 = block.at(r0, c0), &v01 = block.at(r0, c1), &v10 = block.at(r1, c0),
                   &v11 = block.at(r1, c1);
      if (!single || Spans(v00, v01, v10, max_ratio)) DrawTriangle(v00, v01, v10, nearest, cull);
      if (!single || Spans(v01, v11, v10, max_ratio)) DrawTriangle(v01, v11, v10, nearest, cull);
      continue;
    }
    const int side = std::max(r1 - r0, c1 - c0);
    if (cull != nullptr && side <= 4 && side > 2 &&
        !SquareMeetsHoles(block, r0, r1, c0, c1, *cull)) {
      continue;
    }
    const int rm = r1 - r0 > 1 ? (r0 + r1) / 2 : r1, cm = c1 - c0 > 1 ? (c0 + c1) / 2 : c1;
    // Pushed last to first, so that the top-left square is drawn first.
    if (rm < r1 && cm < c1) stack[waiting++] = {rm, r1, cm, c1};
    if (rm < r1) stack[waiting++] = {rm, r1, c0, cm};
    if (cm < c1) stack[waiting++] = {r0, rm, cm, c1};
    stack[waiting++] = {r0, rm, c0, cm};
  }
}

// The kernel: block row `by` of the pass's map drawn into `nearest`, the
// blocks that cannot reach a hole skipped; `block` is the thread's scratch.
[[gnu::always_inline]] inline void DrawBlockRow(const MapPass& pass, int by,
                                                std::vector<Vertex>& block, cv::Mat& nearest) {
  const MapProjection& p = pass.p;
  const int r0 = by * kBlock, r1 = std::min(r0 + kBlock, p.h - 1);
  for (int bx = 0; bx < pass.blocks_x; ++bx) {
    const int c0 = bx * kBlock, c1 = std::min(c0 + kBlock, p.w - 1);
    if (pass.cull != nullptr && !BlockMeetsHoles(pass, r0, r1, c0, c1)) continue;
    ProjectBlock(pass, r0, r1, c0, c1, block.data());
    const int bw = c1 - c0 + 1;
    DrawCells(BlockVertices{block.data(), bw}, r1 - r0, bw - 1, pass.planar_tolerance,
              pass.max_ratio, pass.cull, nearest);
  }
}

void DrawBlockRowPortable(const MapPass& pass, int by, std::vector<Vertex>& block,
                          cv::Mat& nearest) {
  DrawBlockRow(pass, by, block, nearest);
}

#if IBR_AVX2_BUILD
[[gnu::target("avx2")]] void DrawBlockRowAvx2(const MapPass& pass, int by,
                                              std::vector<Vertex>& block, cv::Mat& nearest) {
  DrawBlockRow(pass, by, block, nearest);
}
#endif

// RasteriseInTurn, its blocks drawn by the AVX2 build where `avx2`.
void RasteriseInTurnWith(bool avx2, const Camera& target, const std::vector<DepthMapView>& maps,
                         const DepthWarpOptions& options, cv::Mat& depth) {
  const cv::Size size(target.width(), target.height());
  CHECK(depth.type() == CV_32FC1 && depth.size() == size);
  // Each thread draws into its own buffer of inverse depths (larger is
  // nearer); a hole takes the nearest of them after each map. A buffer is 0
  // at every hole left (a pixel drawn is no longer one), so none is cleared
  // between maps.
  std::vector<cv::Mat> nearest(static_cast<size_t>(omp_get_max_threads()));
  HoleBits bits(size);
  int holes = bits.Refill({}, depth);
  for (const DepthMapView& map : maps) {
    CHECK_EQ(map.depth.type(), CV_32FC1);
    CHECK(map.depth.rows == map.camera.height() && map.depth.cols == map.camera.width());
    CHECK(map.confidence.empty() ||
          (map.confidence.type() == CV_32FC1 && map.confidence.size() == map.depth.size()));
    if (holes == 0) return;
    const bool all_holes = holes == static_cast<int>(depth.total());
    for (cv::Mat& m : nearest) {
      if (m.empty()) m = cv::Mat::zeros(size, CV_32FC1);
    }
    const MapProjection p(target, map, &map == &maps.front() ? 1 : options.later_stride);
    if (p.w < 2 || p.h < 2) continue;
    const bool confident = !map.confidence.empty();
    const MapPass pass{
        .map = map,
        .p = p,
        .step = p.stride * p.a.col(0),
        .holes = bits,
        .cull = all_holes ? nullptr : &bits,
        .floor = confident ? options.min_confidence : -std::numeric_limits<float>::infinity(),
        .confident = confident,
        .max_ratio = static_cast<float>(options.max_depth_ratio),
        .planar_tolerance = options.planar_tolerance,
        .blocks_x = (p.w - 2) / kBlock + 1};
    const int blocks_y = (p.h - 2) / kBlock + 1;
#pragma omp parallel
    {
      cv::Mat& mine = nearest[static_cast<size_t>(omp_get_thread_num())];
      std::vector<Vertex> block(static_cast<size_t>(kBlock + 1) * (kBlock + 1));
#pragma omp for schedule(dynamic, 1)
      for (int by = 0; by < blocks_y; ++by) {
#if IBR_AVX2_BUILD
        if (avx2) {
          DrawBlockRowAvx2(pass, by, block, mine);
          continue;
        }
#endif
        DrawBlockRowPortable(pass, by, block, mine);
      }
    }
    // The holes the map covers take the nearest surface any thread drew;
    // those left are counted for the next map.
    holes = bits.Refill(nearest, depth);
  }
}

}  // namespace

void RasteriseInTurn(const Camera& target, const std::vector<DepthMapView>& maps,
                     const DepthWarpOptions& options, cv::Mat& depth) {
  RasteriseInTurnWith(CpuHasAvx2(), target, maps, options, depth);
}

void RasteriseInTurnPortable(const Camera& target, const std::vector<DepthMapView>& maps,
                             const DepthWarpOptions& options, cv::Mat& depth) {
  RasteriseInTurnWith(false, target, maps, options, depth);
}

}  // namespace ibr
