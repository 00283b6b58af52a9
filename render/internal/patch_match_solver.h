#ifndef IBR_RENDER_INTERNAL_PATCH_MATCH_SOLVER_H_
#define IBR_RENDER_INTERNAL_PATCH_MATCH_SOLVER_H_

// The PatchMatch estimator's iterations at one scale (render/patch_match.h),
// internal to render/: the red-black propagation with multi-hypothesis
// sampling, per-pixel view selection and the random refinement, over one
// reference's plane field.

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "render/internal/patch_match_cost.h"
#include "render/patch_match_options.h"
#include "render/reference_depth.h"

namespace ibr::patch_match {

// One reference at one scale: its grey image and intrinsics, the depth range
// searched, and its neighbours (their depth maps set where the geometric
// term applies).
struct Problem {
  cv::Mat grey;  // CV_32FC1
  Eigen::Matrix3f k, k_inv;
  float near = 0, far = 0;
  std::vector<Neighbour> neighbours;
  float geometric_weight = 0;  // 0: photometric only
  float geometric_clip = 0;    // pixels
  int scale = 0;               // 0 the full size; seeds the random numbers
};

// `other` as a neighbour of `reference` (no grey image, no depth map).
Neighbour NeighbourOf(const Camera& reference, const Camera& other);

// The problem of `views[index]` against `neighbours` at `width` x `height`
// (grey images resized by area), with `depths` (one per neighbour, or empty)
// as the neighbours' maps for the geometric term.
Problem MakeProblem(const std::vector<DepthView>& views, int index,
                    const std::vector<int>& neighbours, int width, int height, int scale,
                    const std::vector<cv::Mat>& depths);

// A plane per pixel, row-major, and the cost of each under its own pixel's
// view weights.
struct Field {
  int width = 0, height = 0;
  std::vector<Plane> planes;
  std::vector<float> cost;
};

// Random planes: depth uniform in inverse depth over the range, normal
// uniform over the directions facing the camera within 60 degrees of its ray.
Field RandomField(const Problem& problem, unsigned seed);

// `coarse` carried to `width` x `height`: each pixel takes its parent's plane,
// at the depth where its own ray meets it. Costs are left to Evaluate.
Field Upsample(const Problem& problem, const Problem& coarse_problem, const Field& coarse);

// The planes of a depth map: normals from the depths across each pixel's
// neighbours (the side whose depth differs less), fronto-parallel where
// undefined.
Field FieldOfDepth(const Problem& problem, const cv::Mat& depth);

// Every pixel's cost of its own plane (the best 2 neighbours' mean, no view
// weights yet).
void Evaluate(const Problem& problem, const PatchMatchOptions& options, Field& field);

// `iterations` red-black iterations; `first` counts those run before (it
// sets the refinement's perturbation, which halves per iteration, and the
// seeds). Deterministic: a pixel reads only the other colour's planes.
void Iterate(const Problem& problem, const PatchMatchOptions& options, int iterations, int first,
             Field& field);

// The field as a reference's map: depth, and confidence from texture and
// cost (PatchMatchOptions::min_texture, max_cost).
ReferenceDepth MapOf(const Problem& problem, const PatchMatchOptions& options, const Field& field,
                     const std::vector<int>& neighbours);

}  // namespace ibr::patch_match

#endif  // IBR_RENDER_INTERNAL_PATCH_MATCH_SOLVER_H_
