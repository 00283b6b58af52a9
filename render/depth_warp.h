#ifndef IBR_RENDER_DEPTH_WARP_H_
#define IBR_RENDER_DEPTH_WARP_H_

#include <opencv2/core/mat.hpp>
#include <vector>

#include "scene/camera.h"

namespace ibr {

// The novel view's depth from the references' own depth maps (computed once
// per scene, render/reference_depth.h), with no search: each reference's map
// is a mesh over its pixel grid, a vertex per pixel centre, broken where depth
// jumps; its triangles are projected into the target and rasterised with a
// z-buffer, the front-most surface of all references winning each pixel.

struct DepthMapView {
  Camera camera;
  cv::Mat depth;       // CV_32FC1 along the camera's optical axis; 0: none
  cv::Mat confidence;  // CV_32FC1 in [0, 1]; empty: 1 wherever there is depth
};

struct DepthWarpOptions {
  // A pixel of a reference's map takes part only at this confidence or more.
  float min_confidence = 0.05f;
  // A triangle whose vertices' depths differ by more than this ratio spans a
  // depth jump (an occluding edge), not a surface, and is not drawn.
  double max_depth_ratio = 1.05;
  // RasteriseInTurn only: a square of the mesh's cells (16 x 16 down to 2 x 2)
  // whose vertices' inverse depths are affine over the reference's pixel grid
  // (one plane) to within this share of themselves is drawn as two triangles,
  // not two per cell: exact for a plane, and off a plane by at most this
  // share of the inverse depth. 0: every cell drawn as its own.
  float planar_tolerance = 1e-3f;
  // RasteriseInTurn only: the pixels between the vertices of the mesh of a
  // map after the first, at least (MeshStride may ask for more). Such a map
  // only fills what the ones before it leave, mostly small holes: at 2, a
  // quarter of the vertices and triangles to project and set up.
  int later_stride = 1;
};

// The target's depth along its optical axis (CV_32FC1), 0 where no
// reference's mesh covers the pixel.
cv::Mat RasteriseDepthMaps(const Camera& target, const std::vector<DepthMapView>& maps,
                           const DepthWarpOptions& options);

// The same into the pixels of `depth` (CV_32FC1, the target's size) at 0
// only, the rest kept: what a first reference's map leaves uncovered, from
// the next ones. Triangles over no hole are skipped unseen, so that filling a
// few holes costs little more than projecting the maps' vertices.
void RasteriseIntoHoles(const Camera& target, const std::vector<DepthMapView>& maps,
                        const DepthWarpOptions& options, cv::Mat& depth);

// The maps in turn into the pixels of `depth` at 0 (CV_32FC1, the target's
// size), each only into what the ones before it leave: the first (best
// aligned) map wins wherever it has a surface, the next ones fill its holes.
// The same result as RasteriseIntoHoles called once per map, at a fraction of
// the cost: one set of buffers for all maps, and a later map's vertices are
// projected only in the blocks of its grid whose depths can land on a hole
// (a block's pixels between its least and largest depth project inside the
// hull of its 8 corners), and its triangles set up only where their pixel
// centres hold a hole; and where the map is planar
// (DepthWarpOptions::planar_tolerance) a square of cells is drawn as two
// triangles. With the maps a scene ships, even with their small holes closed
// (MeshDepth), a later map still has holes near many of its blocks, so a
// square of 3-4 of its cells is culled by the box of its vertices too. Every
// cull asks a bitmap of the holes, which the pass that merges a map's
// triangles into the view sets.
void RasteriseInTurn(const Camera& target, const std::vector<DepthMapView>& maps,
                     const DepthWarpOptions& options, cv::Mat& depth);

// RasteriseInTurn as compiled for any x86-64 (SSE2), whatever the CPU has.
// RasteriseInTurn takes an AVX2 build where the CPU has it, for the same
// depth to the bit (the tests compare them).
void RasteriseInTurnPortable(const Camera& target, const std::vector<DepthMapView>& maps,
                             const DepthWarpOptions& options, cv::Mat& depth);

// What a reference's map gives the mesh the rasteriser draws (CV_32FC1, 0
// where none): its depth where it is confident (DepthWarpOptions::
// min_confidence), and across the small holes between such pixels that
// agree. A map estimated from the reference's pixels is unconfident at
// scattered pixels of a weakly textured surface: left open, every later map
// is drawn over nearly the whole view to fill them. A run of at most
// `max_gap` pixels without
// depth, along a row or a column, whose ends' depths differ by at most
// `max_ratio`, takes the inverse depth linear between them; a pixel closed
// along both, their mean. A depth jump (the ends disagree) and a wide
// textureless area stay open. Computed once per reference, where it is
// loaded (ReferenceView::mesh_depth).
struct HoleClosing {
  int max_gap = 15;
  float max_ratio = 1.02f;
};
cv::Mat MeshDepth(const DepthMapView& map, float min_confidence, const HoleClosing& closing);

// Fills the pixels at 0 of a depth map from around them, preferring the far
// side (a hole the references do not cover is mostly a disocclusion, whose
// surface lies behind what is next to it): each takes the largest of the
// nearest depths met going left, right, up and down; where none is met, `far`.
void FillDepthHoles(cv::Mat& depth, float far);

}  // namespace ibr

#endif  // IBR_RENDER_DEPTH_WARP_H_
