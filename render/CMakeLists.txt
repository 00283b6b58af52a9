add_library(ibr_render
  camera.cc camera.h
  colmap.cc colmap.h
  epipolar.cc epipolar.h
  epipolar_mesh.cc epipolar_mesh.h
  metrics.cc metrics.h
  ranking.cc ranking.h
  renderer.cc renderer.h
  sampling.h
  scene.cc scene.h
  synth.cc synth.h
)
add_library(ibr::render ALIAS ibr_render)
target_link_libraries(ibr_render
  PUBLIC ibr_common Eigen3::Eigen opencv_core absl::status absl::statusor
  PRIVATE ibr_warnings ibr_proto opencv_imgproc opencv_imgcodecs opencv_calib3d
          OpenMP::OpenMP_CXX absl::strings absl::str_format)
