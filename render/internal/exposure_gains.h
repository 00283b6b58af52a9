#ifndef IBR_RENDER_INTERNAL_EXPOSURE_GAINS_H_
#define IBR_RENDER_INTERNAL_EXPOSURE_GAINS_H_

// Exposure compensation of the blend (RenderOptions::compensate_exposure),
// internal to render/.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/internal/row_projection.h"

namespace ibr {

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
                                 const Eigen::Matrix3d& k_inv, const cv::Mat& depth);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_EXPOSURE_GAINS_H_
