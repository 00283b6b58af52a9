#ifndef IBR_RENDER_METRICS_H_
#define IBR_RENDER_METRICS_H_

#include <opencv2/core/mat.hpp>

namespace ibr {

// Image quality against ground truth. Both images are CV_8UC3 of one size.

// Peak signal-to-noise ratio over all channels, dB (peak 255), over the pixels
// set in `mask` (CV_8UC1; empty: all pixels). Identical images give +infinity;
// an empty mask gives 0.
double Psnr(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask = cv::Mat());

// Structural similarity in the standard form of Wang et al. (2004): an 11x11
// Gaussian window of sigma 1.5, K1 = 0.01, K2 = 0.03, dynamic range 255,
// computed per channel and averaged, over the window positions that fit (and,
// with a mask, whose centre pixel is set in it).
double Ssim(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask = cv::Mat());

// The share of pixels set in a CV_8UC1 mask (which pixels some reference sees).
double Coverage(const cv::Mat& mask);

// A render scored against its ground truth: PSNR and SSIM over the whole
// image, and the same over the pixels set in `covered` (those some reference
// sees), with their share. One SSIM map serves both.
struct ImageQuality {
  double psnr = 0, psnr_covered = 0;
  double ssim = 0, ssim_covered = 0;
  double coverage = 0;
};
ImageQuality Score(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& covered);

}  // namespace ibr

#endif  // IBR_RENDER_METRICS_H_
