#ifndef IBR_RENDER_INTERNAL_ZNCC_COST_H_
#define IBR_RENDER_INTERNAL_ZNCC_COST_H_

// The matching cost of the references' depth search (render/reference_depth.h,
// step 2), internal to render/: (1 - ZNCC) / 2 of the reference's windows
// against a neighbour warped by a plane or by a per-pixel depth.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/reference_depth.h"
#include "scene/camera.h"

namespace ibr {

// A neighbour that does not see a pixel at a depth counts this (the worst).
constexpr float kUnseen = 1.0f;

// neighbour_from_reference, and the homography of the reference's plane z = d
// (its optical axis) into the neighbour: K_n (R + t e3^T / d) K_r^-1.
struct PlaneHomographies {
  PlaneHomographies(const Camera& reference, const Camera& neighbour) {
    const Rigid3d n_from_r = neighbour.cam_from_world() * reference.cam_from_world().Inverse();
    rotation = n_from_r.rotation.toRotationMatrix();
    translation = n_from_r.translation;
    k_n = neighbour.intrinsics().K();
    k_r_inv = reference.intrinsics().K().inverse();
  }
  Eigen::Matrix3d At(double depth) const {
    Eigen::Matrix3d m = rotation;
    m.col(2) += translation / depth;
    return k_n * m * k_r_inv;
  }
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  Eigen::Matrix3d k_n, k_r_inv;
};

// Window means of the reference's grey image and its variance, the parts of
// ZNCC that do not depend on the hypothesis. Grey is centred on 128 first so
// that E[x^2] - E[x]^2 keeps its precision in float.
struct WindowStats {
  cv::Mat centred, mean, variance;
};
WindowStats StatsOf(const cv::Mat& grey, int window);

// The grey images of `views[indices]`, centred on 128 as WindowStats centres
// the reference's.
std::vector<cv::Mat> CentredGreys(const std::vector<DepthView>& views,
                                  const std::vector<int>& indices);

// The images one neighbour's cost goes through, kept from plane to plane so
// that the sweep allocates nothing.
struct NeighbourBuffers {
  cv::Mat warped, product, mean, square, cross, cost;
};

// (1 - ZNCC) / 2 of the reference's windows against one warped neighbour,
// kUnseen where the neighbour does not see the pixel's point at this depth
// (behind it, or its window outside the neighbour's image). Leaves it in
// buffers.cost.
void NeighbourCost(const WindowStats& ref, const cv::Mat& grey, const Eigen::Matrix3d& h,
                   int window, NeighbourBuffers& buffers);

// (1 - ZNCC) / 2 of the reference's windows against one neighbour warped by
// a per-pixel inverse depth `s` (each pixel's sample taken where its own
// hypothesis puts it, so a window over a slanted surface matches without the
// fronto-parallel assumption); kUnseen where the neighbour does not see it.
// Leaves it in buffers.cost.
void PerPixelNeighbourCost(const WindowStats& ref, const cv::Mat& grey, const Camera& reference,
                           const Camera& neighbour, const cv::Mat& s, int window,
                           NeighbourBuffers& buffers, cv::Mat& map_x, cv::Mat& map_y);

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_ZNCC_COST_H_
