#include "render/internal/sweep_volume.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

namespace ibr {
namespace {

constexpr int kPaths = 8;
// What a pixel without texture costs at every depth: no information, so that
// the aggregation carries its neighbours' depth into it.
constexpr float kNoInformation = 0.5f;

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
      // value >= 0: adding a half and truncating rounds half up, as the volume is defined.
      out[static_cast<size_t>(r) * width + c] =
          static_cast<uint16_t>(value * kCostScale + 0.5f);  // NOLINT(bugprone-incorrect-roundings)
    }
  }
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
      const uint16_t side = static_cast<uint16_t>(std::min(previous[i], previous[i + 2]) + p1);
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

}  // namespace

CostVolume BuildCostVolume(const std::vector<DepthView>& views, int index,
                           const std::vector<int>& neighbours, const std::vector<double>& s,
                           const WindowStats& stats, const cv::Mat& textured,
                           const ReferenceDepthOptions& options) {
  const DepthView& ref = views[index];
  CostVolume volume{ref.camera.width(), ref.camera.height(), static_cast<int>(s.size()), {}};
  volume.cost.resize(static_cast<size_t>(volume.width) * volume.height * volume.planes);
  std::vector<PlaneHomographies> homographies;
  for (int n : neighbours) homographies.emplace_back(ref.camera, views[n].camera);
  const std::vector<cv::Mat> centred = CentredGreys(views, neighbours);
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
          NeighbourCost(stats, centred[j], homographies[j].At(1.0 / s[first + i]), options.window,
                        buffers[j]);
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

std::vector<uint16_t> AggregateSemiGlobally(const CostVolume& volume, double p1, double p2) {
  std::vector<uint16_t> sum(volume.cost.size(), 0);
  const auto p1_scaled = static_cast<uint16_t>(std::lround(p1 * kCostScale));
  const auto p2_scaled = static_cast<uint16_t>(std::lround(p2 * kCostScale));
  constexpr int kDirections[kPaths][2] = {{1, 0}, {-1, 0}, {0, 1},  {0, -1},
                                          {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};
  for (const auto& [dx, dy] : kDirections) {
    AggregatePath(volume, dx, dy, p1_scaled, p2_scaled, sum);
  }
  return sum;
}

}  // namespace ibr
