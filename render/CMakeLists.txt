# The renderer: epipolar geometry, the epipolar mesh, plane sweep, blending,
# metrics, the references' own depth; and `ibr scene depth`'s driver
# (scene_depth) and the offline renderer of a scene's targets
# (target_renderer), which read scenes through scene/io. No proto, no gRPC, no
# file format of its own.
add_library(ibr_render
  blend.cc blend.h
  internal/blend_avx2.h
  depth_fusion.cc depth_fusion.h
  depth_warp.cc depth_warp.h
  epipolar.cc epipolar.h
  foreground_mask.cc foreground_mask.h
  exposure_gains.cc internal/exposure_gains.h
  internal/cpu_dispatch.h
  internal/epipolar_mesh.h epipolar_mesh.cc
  internal/mesh_raster.h
  internal/reference_choice.h
  internal/row_projection.h
  internal/sampling.h
  internal/depth_views.h
  known_background.cc known_background.h
  metrics.cc metrics.h
  patch_match.cc patch_match.h patch_match_options.h
  patch_match_solver.cc internal/patch_match_cost.h internal/patch_match_solver.h
  plane_sweep.cc internal/plane_sweep.h
  rasterise_in_turn.cc
  reference_depth.cc reference_depth.h
  reference_view.cc reference_view.h
  render_options.cc render_options.h
  renderer.cc renderer.h
  scene_depth.cc scene_depth.h
  sweep_volume.cc internal/sweep_volume.h
  zncc_cost.cc internal/zncc_cost.h
  target_renderer.cc target_renderer.h
)
add_library(ibr::render ALIAS ibr_render)
target_link_libraries(ibr_render
  PUBLIC ibr_scene ibr_scene_io Eigen3::Eigen opencv_core absl::status absl::statusor
  PRIVATE ibr_warnings opencv_imgproc OpenMP::OpenMP_CXX absl::strings absl::str_format)
# Math functions need not set errno and floating-point operations need not
# keep their traps (nothing here reads either; no result changes, unlike
# -ffast-math): GCC then vectorises the blend's per-row loop, its square roots
# (sqrtps instead of a call per element) and selects (both sides computed).
target_compile_options(ibr_render PRIVATE -fno-math-errno -fno-trapping-math)
