#include "render/internal/exposure_gains.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "render/internal/sampling.h"

namespace ibr {

std::vector<float> ExposureGains(const std::vector<BlendReference>& blend,
                                 const Eigen::Matrix3d& k_inv, const cv::Mat& depth) {
  const size_t k = blend.size();
  std::vector<float> gains(k, 1.0f);
  if (k < 2) return gains;
  // About kGainPixels pixels at any size: enough that an object on a plain
  // background keeps samples, few enough to cost little beside the blend.
  constexpr double kGainPixels = 1200;
  const int stride = std::max(1, static_cast<int>(std::sqrt(depth.total() / kGainPixels)));
  constexpr float kMinConfidence = 0.5f;
  constexpr float kDark = 8, kBright = 247;  // usable grey levels of a sample, all channels
  constexpr int kMinSamples = 32;
  // The samples of each grid row, grouped by pixel: log grey level and
  // reference, and where each pixel's end. Rows in parallel, joined in order.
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

}  // namespace ibr
