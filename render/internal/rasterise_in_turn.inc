// The rasteriser's code, for render/depth_warp.cc only, which includes it
// twice: for any x86-64 and for AVX2 (no guard: each time into a namespace
// of its own, after the headers it needs and Vertex and MeshStride).

// The pixels, of `n` along an axis, whose centres (at +0.5: pixel i covers
// [i, i + 1)) lie in [lo, hi]: first to last, none where first > last.
// Clamped in float first: a vertex just in front of the target projects far
// outside it, beyond what an int holds.
struct PixelSpan {
  int first, last;
};
PixelSpan CentresIn(float lo, float hi, int n) {
  const auto last = static_cast<float>(n - 1);
  return {static_cast<int>(std::ceil(std::clamp(lo - 0.5f, 0.0f, last + 1))),
          static_cast<int>(std::floor(std::clamp(hi - 0.5f, -1.0f, last)))};
}

// Which pixels of the target are holes (its depth at 0), a bit each (at
// 640x480, 38 KB: in cache, where a table of counts of 1.2 MB was not), so
// that whether a box holds one costs a word or two per row of it. Bit i of
// a row's word w is its pixel 64 w + i.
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
  bool Any(PixelSpan c, PixelSpan r) const {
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
  bool Any(float x_lo, float x_hi, float y_lo, float y_hi) const {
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
void DrawTriangle(const Vertex& p0, const Vertex& p1, const Vertex& p2, cv::Mat& nearest,
                  const HoleBits* holes) {
  const auto [x_lo, x_hi] =
      CentresIn(std::min({p0.x, p1.x, p2.x}), std::max({p0.x, p1.x, p2.x}), nearest.cols);
  const auto [y_lo, y_hi] =
      CentresIn(std::min({p0.y, p1.y, p2.y}), std::max({p0.y, p1.y, p2.y}), nearest.rows);
  // A triangle whose box holds no pixel centre leaves before the division
  // (a mesh of several vertices per target pixel has many; one of about a
  // pixel per vertex, few: 4% of the best map's on `forward` at 640x480).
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

bool Spans(const Vertex& a, const Vertex& b, const Vertex& c, float max_ratio) {
  // A vertex that takes no part has depth 0: then lo is 0. No branch.
  const float lo = std::min({a.depth, b.depth, c.depth}),
              hi = std::max({a.depth, b.depth, c.depth});
  return (lo > 0) & (hi <= max_ratio * lo);
}

// One map's projection into the target: q ~ z * a p + b for the pixel p
// (homogeneous, centres at +0.5) at depth z.
struct MapProjection {
  Eigen::Matrix3d a;
  Eigen::Vector3d b;
  int stride = 1;
  int w = 0, h = 0;  // vertices along each axis

  MapProjection(const Camera& target, const DepthMapView& map) {
    const Rigid3d t_from_r = target.cam_from_world() * map.camera.cam_from_world().Inverse();
    const Eigen::Matrix3d k_t = target.intrinsics().K();
    a = k_t * t_from_r.rotation.toRotationMatrix() * map.camera.intrinsics().K().inverse();
    b = k_t * t_from_r.translation;
    stride = MeshStride(map.camera, target);
    w = (map.camera.width() - 1) / stride + 1;
    h = (map.camera.height() - 1) / stride + 1;
  }

  Eigen::Vector3d Ray(int r, int c) const {
    return a * Eigen::Vector3d(c * stride + 0.5, r * stride + 0.5, 1.0);
  }
};

// Whether the vertices [r0, r1] x [c0, c1] of `map` can draw into a hole
// (a pixel centre within a pixel of their bound): every point of them lies,
// in 3D, in the frustum between the block's least and largest depth over its
// corner rays, which projects inside the hull of its 8 corners. False also
// where the block has no vertex.
bool BlockMeetsHoles(const DepthMapView& map, const MapProjection& p, float min_confidence, int r0,
                     int r1, int c0, int c1, const HoleBits& holes) {
  float lo = std::numeric_limits<float>::infinity(), hi = 0;
  // Over the vertices that take part (depth > 0, confidence at least
  // `min_confidence`), as selects so that the loop vectorises; without
  // confidences, the depth stands in for them, at no floor. A stride of 1
  // (the usual) has a loop of its own, over contiguous floats.
  auto bound = [&](const float* depth, const float* confidence, float floor, int n, int stride) {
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
  };
  const bool confident = !map.confidence.empty();
  const float floor = confident ? min_confidence : -std::numeric_limits<float>::infinity();
  for (int r = r0; r <= r1; ++r) {
    const float* depth = map.depth.ptr<float>(r * p.stride) + c0 * p.stride;
    const float* confidence =
        confident ? map.confidence.ptr<float>(r * p.stride) + c0 * p.stride : depth;
    if (p.stride == 1) {
      bound(depth, confidence, floor, c1 - c0 + 1, 1);
    } else {
      bound(depth, confidence, floor, c1 - c0 + 1, p.stride);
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
  return holes.Any(x_lo - 1, x_hi + 1, y_lo - 1, y_hi + 1);
}

// A block's projected vertices, `w` per row.
struct BlockVertices {
  const Vertex* vertices;
  int w;
  const Vertex& at(int r, int c) const { return vertices[static_cast<size_t>(r) * w + c]; }
};

// Whether the vertices [r0, r1] x [c0, c1] of `block` all take part and lie
// on one plane of the reference: their inverse depths (in the reference)
// affine over its pixel grid to within `tolerance` of themselves.
bool Planar(const BlockVertices& block, int r0, int r1, int c0, int c1, float tolerance) {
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
bool SquareMeetsHoles(const BlockVertices& block, int r0, int r1, int c0, int c1,
                      const HoleBits& holes) {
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

// Draws the cells [r0, r1) x [c0, c1) of `block`: as two triangles where
// they are planar (and more than one), else split in four down to single
// cells, each drawn as two triangles where they span no depth jump. With
// `holes`, a square of 3 or 4 cells a side that is split is left whole where
// the box of its vertices holds no hole: on `forward`'s shipped maps at
// 640x480, the 8 later maps then set up 130k triangles, not 1.2M, and the
// rasteriser takes 17 ms, not 23-24 (two threads); testing at every level,
// or at 5 to 8 cells a side only, saved less (19 ms).
// `draw(v0, v1, v2)` draws one triangle.
template <typename Draw>
void DrawCells(const BlockVertices& block, int r0, int r1, int c0, int c1, float tolerance,
               float max_ratio, const HoleBits* holes, Draw& draw) {
  const bool single = r1 - r0 == 1 && c1 - c0 == 1;
  if (single || (tolerance > 0 && Planar(block, r0, r1, c0, c1, tolerance))) {
    const Vertex &v00 = block.at(r0, c0), &v01 = block.at(r0, c1), &v10 = block.at(r1, c0),
                 &v11 = block.at(r1, c1);
    if (!single || Spans(v00, v01, v10, max_ratio)) draw(v00, v01, v10);
    if (!single || Spans(v01, v11, v10, max_ratio)) draw(v01, v11, v10);
    return;
  }
  const int side = std::max(r1 - r0, c1 - c0);
  if (holes != nullptr && side <= 4 && side > 2 &&
      !SquareMeetsHoles(block, r0, r1, c0, c1, *holes)) {
    return;
  }
  const int rm = r1 - r0 > 1 ? (r0 + r1) / 2 : r1, cm = c1 - c0 > 1 ? (c0 + c1) / 2 : c1;
  DrawCells(block, r0, rm, c0, cm, tolerance, max_ratio, holes, draw);
  if (cm < c1) DrawCells(block, r0, rm, cm, c1, tolerance, max_ratio, holes, draw);
  if (rm < r1) {
    DrawCells(block, rm, r1, c0, cm, tolerance, max_ratio, holes, draw);
    if (cm < c1) DrawCells(block, rm, r1, cm, c1, tolerance, max_ratio, holes, draw);
  }
}

void RasteriseInTurn(const Camera& target, const std::vector<DepthMapView>& maps,
                     const DepthWarpOptions& options, cv::Mat& depth) {
  const cv::Size size(target.width(), target.height());
  CHECK(depth.type() == CV_32FC1 && depth.size() == size);
  // Each thread draws into its own buffer of inverse depths (larger is
  // nearer); a hole takes the nearest of them after each map. A buffer is 0
  // at every hole left (a pixel drawn is no longer one), so none is cleared
  // between maps.
  std::vector<cv::Mat> nearest(static_cast<size_t>(omp_get_max_threads()));
  const auto max_ratio = static_cast<float>(options.max_depth_ratio);
  const float min_confidence = options.min_confidence;
  constexpr int kBlock = 16;  // grid cells per block side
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
    const MapProjection p(target, map);
    if (p.w < 2 || p.h < 2) continue;
    // Where every pixel is a hole (the first map), nothing to cull by.
    const HoleBits* holes_in = all_holes ? nullptr : &bits;
    const int blocks_x = (p.w - 2) / kBlock + 1, blocks_y = (p.h - 2) / kBlock + 1;
    const bool confident = !map.confidence.empty();
    const float floor = confident ? min_confidence : -std::numeric_limits<float>::infinity();
    const Eigen::Vector3d step = p.stride * p.a.col(0);
    constexpr float kNoPart = std::numeric_limits<float>::quiet_NaN();
    // `n` vertices of one row from `ray` (the first one's), `stride` pixels
    // apart; one that takes no part at (NaN, NaN), inverse and depth 0.
    auto project = [&](const Eigen::Vector3d& ray, const float* depth_row,
                       const float* confidence_row, int stride, int n, Vertex* out) {
      const double ax = ray.x(), ay = ray.y(), az = ray.z();
      const double sx = step.x(), sy = step.y(), sz = step.z();
      const double bx = p.b.x(), by = p.b.y(), bz = p.b.z();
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
    };
#pragma omp parallel
    {
      cv::Mat& mine = nearest[static_cast<size_t>(omp_get_thread_num())];
      std::vector<Vertex> block(static_cast<size_t>(kBlock + 1) * (kBlock + 1));
#pragma omp for schedule(dynamic, 1)
      for (int by = 0; by < blocks_y; ++by) {
        const int r0 = by * kBlock, r1 = std::min(r0 + kBlock, p.h - 1);
        for (int bx = 0; bx < blocks_x; ++bx) {
          const int c0 = bx * kBlock, c1 = std::min(c0 + kBlock, p.w - 1);
          if (!all_holes && !BlockMeetsHoles(map, p, min_confidence, r0, r1, c0, c1, bits)) {
            continue;
          }
          // The block's vertices, projected: a loop without branches per
          // row, which GCC vectorises (a vertex that takes no part, or is
          // behind the target, at NaN, its inverse and depth 0).
          const int bw = c1 - c0 + 1;
          for (int r = r0; r <= r1; ++r) {
            const float* depth_row = map.depth.ptr<float>(r * p.stride) + c0 * p.stride;
            const float* confidence_row =
                confident ? map.confidence.ptr<float>(r * p.stride) + c0 * p.stride : depth_row;
            Vertex* out = &block[static_cast<size_t>(r - r0) * bw];
            if (p.stride == 1) {
              project(p.Ray(r, c0), depth_row, confidence_row, 1, bw, out);
            } else {
              project(p.Ray(r, c0), depth_row, confidence_row, p.stride, bw, out);
            }
          }
          auto draw = [&](const Vertex& a, const Vertex& b, const Vertex& c) {
            DrawTriangle(a, b, c, mine, holes_in);
          };
          DrawCells(BlockVertices{block.data(), bw}, 0, r1 - r0, 0, bw - 1,
                    options.planar_tolerance, max_ratio, holes_in, draw);
        }
      }
    }
    // The holes the map covers take the nearest surface any thread drew;
    // those left are counted for the next map.
    holes = bits.Refill(nearest, depth);
  }
}
