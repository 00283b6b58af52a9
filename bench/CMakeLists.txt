# The benchmarks behind `ibr bench`: each runs its experiment and writes a
# report (tables as markdown and CSV, charts) into a directory; the swarm
# benchmarks start `ibr` servers as child processes. Above the viewer, below
# the command line.
add_library(ibr_bench STATIC
  cache_bench.cc cache_bench.h
  plot.cc plot.h
  render_bench.cc render_bench.h
  soak_bench.cc soak_bench.h
  tracker_bench.cc tracker_bench.h
  transport_bench.cc transport_bench.h
)
add_library(ibr::bench ALIAS ibr_bench)
target_link_libraries(ibr_bench
  PUBLIC ibr_common absl::status
  PRIVATE ibr_warnings ibr_peer ibr_buffer ibr_render ibr_scene_io ibr_scene ibr_proto
          opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json glog::glog
          absl::strings absl::str_format)

# Google Benchmark micro-benchmarks of the inner loops (see microbench.cc).
add_executable(ibr_microbench microbench.cc)
target_link_libraries(ibr_microbench PRIVATE ibr_warnings ibr_render ibr_scene_io
  benchmark::benchmark absl::strings)
