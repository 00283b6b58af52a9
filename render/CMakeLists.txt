# The renderer: epipolar geometry, the epipolar mesh, plane sweep, blending,
# metrics. No proto, no gRPC, no file formats.
add_library(ibr_render
  depth_warp.cc depth_warp.h
  epipolar.cc epipolar.h
  internal/epipolar_mesh.h epipolar_mesh.cc
  internal/sampling.h
  metrics.cc metrics.h
  reference_depth.cc reference_depth.h
  renderer.cc renderer.h
)
add_library(ibr::render ALIAS ibr_render)
target_link_libraries(ibr_render
  PUBLIC ibr_scene Eigen3::Eigen opencv_core absl::status absl::statusor
  PRIVATE ibr_warnings opencv_imgproc OpenMP::OpenMP_CXX absl::strings absl::str_format)
