add_executable(ibr
  bench_cache.cc bench_cache.h
  bench_render.cc bench_render.h
  bench_transport.cc bench_transport.h
  bench_commands.cc
  main.cc
  network_commands.cc
  plot.cc plot.h
  commands.h
  progress.cc progress.h
  render_command.cc
  scene_commands.cc
  view_command.cc
)
target_link_libraries(ibr PRIVATE ibr_warnings ibr_tracker ibr_peer ibr_render ibr_common CLI11::CLI11
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio opencv_highgui
  glog::glog absl::strings absl::str_format)

# Google Benchmark micro-benchmarks of the inner loops (see microbench.cc).
add_executable(ibr_microbench microbench.cc)
target_link_libraries(ibr_microbench PRIVATE ibr_warnings ibr_render benchmark::benchmark absl::strings)
