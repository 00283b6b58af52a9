#include "render/internal/plane_sweep.h"

#include <Eigen/Core>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "render/epipolar.h"
#include "render/internal/reference_choice.h"
#include "render/internal/sampling.h"

namespace ibr {

constexpr float kNoDepth = 0.0f;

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

}  // namespace ibr
