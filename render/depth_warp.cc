#include "render/depth_warp.h"

#include <glog/logging.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>

#include "render/internal/mesh_raster.h"

namespace ibr {
namespace {

// The vertices of one reference's map, every `stride`-th pixel along both
// axes, projected into the target: q ~ z * (K_t R K_r^-1) p + K_t t, with
// (R, t) = target_from_reference, stepped along each row. `w` x `h` of them.
struct VertexGrid {
  int w = 0, h = 0;
  std::vector<Vertex> vertices;
  const Vertex& at(int r, int c) const { return vertices[static_cast<size_t>(r) * w + c]; }
};

VertexGrid ProjectVertices(const Camera& target, const DepthMapView& map, float min_confidence,
                           int stride) {
  VertexGrid grid;
  grid.w = (map.camera.width() - 1) / stride + 1;
  grid.h = (map.camera.height() - 1) / stride + 1;
  const Rigid3d t_from_r = target.cam_from_world() * map.camera.cam_from_world().Inverse();
  const Eigen::Matrix3d k_t = target.intrinsics().K();
  const Eigen::Matrix3d a =
      k_t * t_from_r.rotation.toRotationMatrix() * map.camera.intrinsics().K().inverse();
  const Eigen::Vector3d b = k_t * t_from_r.translation;
  const Eigen::Vector3d step = stride * a.col(0);
  grid.vertices.resize(static_cast<size_t>(grid.w) * grid.h);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < grid.h; ++r) {
    const int row = r * stride;
    const float* depth = map.depth.ptr<float>(row);
    const float* confidence = map.confidence.empty() ? nullptr : map.confidence.ptr<float>(row);
    Eigen::Vector3d ray = a * Eigen::Vector3d(0.5, row + 0.5, 1.0);
    for (int c = 0; c < grid.w; ++c, ray += step) {
      const float z = depth[c * stride];
      if (!(z > 0) || (confidence != nullptr && !(confidence[c * stride] >= min_confidence))) {
        continue;
      }
      const Eigen::Vector3d q = z * ray + b;
      if (!(q.z() > 1e-9)) continue;  // behind the target
      Vertex& v = grid.vertices[static_cast<size_t>(r) * grid.w + c];
      v.x = static_cast<float>(q.x() / q.z());
      v.y = static_cast<float>(q.y() / q.z());
      v.inverse = static_cast<float>(1.0 / q.z());
      v.depth = z;
    }
  }
  return grid;
}

}  // namespace

cv::Mat RasteriseDepthMaps(const Camera& target, const std::vector<DepthMapView>& maps,
                           const DepthWarpOptions& options) {
  cv::Mat depth = cv::Mat::zeros(target.height(), target.width(), CV_32FC1);
  RasteriseIntoHoles(target, maps, options, depth);
  return depth;
}

void RasteriseIntoHoles(const Camera& target, const std::vector<DepthMapView>& maps,
                        const DepthWarpOptions& options, cv::Mat& depth) {
  const cv::Size size(target.width(), target.height());
  CHECK(depth.type() == CV_32FC1 && depth.size() == size);
  const cv::Mat holes = depth == 0;
  // Tiles of kTile x kTile target pixels that hold a hole: a triangle over
  // none of them is skipped before it is drawn (most, when few holes are left).
  constexpr int kTile = 8;
  const int tiles_x = (size.width + kTile - 1) / kTile, tiles_y = (size.height + kTile - 1) / kTile;
  cv::Mat tile_has_hole;
  {
    cv::Mat padded = cv::Mat::zeros(tiles_y * kTile, tiles_x * kTile, CV_8UC1);
    holes.copyTo(padded(cv::Rect(0, 0, size.width, size.height)));
    cv::Mat pooled(tiles_y, tiles_x, CV_8UC1);
    for (int ty = 0; ty < tiles_y; ++ty) {
      for (int tx = 0; tx < tiles_x; ++tx) {
        pooled.at<uint8_t>(ty, tx) =
            cv::countNonZero(padded(cv::Rect(tx * kTile, ty * kTile, kTile, kTile))) > 0;
      }
    }
    tile_has_hole = pooled;
  }
  const bool all_holes = cv::countNonZero(holes) == static_cast<int>(holes.total());
  if (cv::countNonZero(holes) == 0) return;
  // Whether a triangle's box meets a tile with a hole.
  auto needed = [&](const Vertex& a, const Vertex& b, const Vertex& c) {
    if (all_holes) return true;
    const float lo_x = std::min({a.x, b.x, c.x}), hi_x = std::max({a.x, b.x, c.x});
    const float lo_y = std::min({a.y, b.y, c.y}), hi_y = std::max({a.y, b.y, c.y});
    if (!(hi_x >= 0 && hi_y >= 0 && lo_x < size.width && lo_y < size.height)) return false;
    const int x0 = std::max(0, static_cast<int>(lo_x) / kTile);
    const int x1 =
        std::min(tiles_x - 1, static_cast<int>(std::min(hi_x, size.width - 1.0f)) / kTile);
    const int y0 = std::max(0, static_cast<int>(lo_y) / kTile);
    const int y1 =
        std::min(tiles_y - 1, static_cast<int>(std::min(hi_y, size.height - 1.0f)) / kTile);
    for (int ty = y0; ty <= y1; ++ty) {
      for (int tx = x0; tx <= x1; ++tx) {
        if (tile_has_hole.at<uint8_t>(ty, tx)) return true;
      }
    }
    return false;
  };
  // Each thread draws into its own buffer of inverse depths; the nearest of
  // all wins at the end.
  std::vector<cv::Mat> nearest(static_cast<size_t>(omp_get_max_threads()));
  for (cv::Mat& m : nearest) m = cv::Mat::zeros(size, CV_32FC1);
  const auto max_ratio = static_cast<float>(options.max_depth_ratio);
  for (const DepthMapView& map : maps) {
    CHECK_EQ(map.depth.type(), CV_32FC1);
    CHECK(map.depth.rows == map.camera.height() && map.depth.cols == map.camera.width());
    CHECK(map.confidence.empty() ||
          (map.confidence.type() == CV_32FC1 && map.confidence.size() == map.depth.size()));
    const VertexGrid grid =
        ProjectVertices(target, map, options.min_confidence, MeshStride(map.camera, target));
#pragma omp parallel for schedule(dynamic, 8)
    for (int r = 0; r < grid.h - 1; ++r) {
      cv::Mat& mine = nearest[static_cast<size_t>(omp_get_thread_num())];
      for (int c = 0; c < grid.w - 1; ++c) {
        const Vertex& v00 = grid.at(r, c);
        const Vertex& v01 = grid.at(r, c + 1);
        const Vertex& v10 = grid.at(r + 1, c);
        const Vertex& v11 = grid.at(r + 1, c + 1);
        if (Spans(v00, v01, v10, max_ratio) && needed(v00, v01, v10)) {
          DrawTriangle(v00, v01, v10, mine, nullptr);
        }
        if (Spans(v01, v11, v10, max_ratio) && needed(v01, v11, v10)) {
          DrawTriangle(v01, v11, v10, mine, nullptr);
        }
      }
    }
  }
  for (size_t i = 1; i < nearest.size(); ++i) cv::max(nearest[0], nearest[i], nearest[0]);
  cv::Mat drawn;
  cv::divide(1.0, nearest[0], drawn);
  drawn.setTo(0.0f, nearest[0] == 0);
  drawn.copyTo(depth, holes);
}

namespace {

// Along each row of `depth` (0: none), the runs of at most `max_gap` zeros
// whose ends agree to within `max_ratio`: into `sum` their inverse-depth
// interpolation, and 1 into `count`.
void CloseAlongRows(const cv::Mat& depth, const HoleClosing& closing, cv::Mat& sum,
                    cv::Mat& count) {
#pragma omp parallel for schedule(static)
  for (int r = 0; r < depth.rows; ++r) {
    const float* in = depth.ptr<float>(r);
    float* s = sum.ptr<float>(r);
    float* n = count.ptr<float>(r);
    int last = -1;  // the last column with depth
    for (int c = 0; c < depth.cols; ++c) {
      if (!(in[c] > 0)) continue;
      const int gap = c - last - 1;
      if (last >= 0 && gap > 0 && gap <= closing.max_gap &&
          std::max(in[c], in[last]) <= closing.max_ratio * std::min(in[c], in[last])) {
        const float from = 1 / in[last], to = 1 / in[c];
        for (int k = last + 1; k < c; ++k) {
          const float t = static_cast<float>(k - last) / static_cast<float>(gap + 1);
          s[k] += 1 / (from + t * (to - from));
          n[k] += 1;
        }
      }
      last = c;
    }
  }
}

}  // namespace

cv::Mat MeshDepth(const DepthMapView& map, float min_confidence, const HoleClosing& closing) {
  CHECK_EQ(map.depth.type(), CV_32FC1);
  cv::Mat depth = map.depth.clone();
  if (!map.confidence.empty()) depth.setTo(0.0f, map.confidence < min_confidence);
  if (closing.max_gap < 1) return depth;
  cv::Mat sum = cv::Mat::zeros(depth.size(), CV_32FC1), count = sum.clone();
  CloseAlongRows(depth, closing, sum, count);
  // The columns as the rows of the transposed maps.
  cv::Mat depth_t, sum_t, count_t;
  cv::transpose(depth, depth_t);
  cv::transpose(sum, sum_t);
  cv::transpose(count, count_t);
  CloseAlongRows(depth_t, closing, sum_t, count_t);
  cv::transpose(sum_t, sum);
  cv::transpose(count_t, count);
  cv::Mat closed;
  cv::divide(sum, count, closed);
  closed.copyTo(depth, count > 0);
  return depth;
}

void FillDepthHoles(cv::Mat& depth, float far) {
  CHECK_EQ(depth.type(), CV_32FC1);
  if (cv::countNonZero(depth) == static_cast<int>(depth.total())) return;
  const int w = depth.cols, h = depth.rows;
  // The nearest depth met going left, right, up and down from each hole;
  // the largest of them fills it. Every pass walks the rows in memory order
  // (the vertical ones keep the last depth met in each column), each thread
  // its own rows or columns.
  cv::Mat fill = cv::Mat::zeros(depth.size(), CV_32FC1);
#pragma omp parallel for schedule(static)
  for (int r = 0; r < h; ++r) {
    const float* in = depth.ptr<float>(r);
    float* out = fill.ptr<float>(r);
    float seen = 0;
    for (int c = 0; c < w; ++c) {
      if (in[c] > 0) {
        seen = in[c];
      } else {
        out[c] = seen;
      }
    }
    seen = 0;
    for (int c = w - 1; c >= 0; --c) {
      if (in[c] > 0) {
        seen = in[c];
      } else {
        out[c] = std::max(out[c], seen);
      }
    }
  }
  constexpr int kColumns = 64;  // per task: whole cache lines of every row
#pragma omp parallel for schedule(static)
  for (int from = 0; from < w; from += kColumns) {
    const int to = std::min(w, from + kColumns);
    float seen[kColumns];
    for (const bool down : {true, false}) {
      std::fill(seen, seen + kColumns, 0.0f);
      for (int i = 0; i < h; ++i) {
        const int r = down ? i : h - 1 - i;
        const float* in = depth.ptr<float>(r);
        float* out = fill.ptr<float>(r);
        for (int c = from; c < to; ++c) {
          float& last = seen[c - from];
          if (in[c] > 0) {
            last = in[c];
          } else {
            out[c] = std::max(out[c], last);
          }
        }
      }
    }
  }
  fill.setTo(far, fill == 0);
  fill.copyTo(depth, depth == 0);
}

}  // namespace ibr
