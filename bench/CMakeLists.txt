# The benchmarks behind `ibr bench`: each runs its experiment and writes a
# report (tables as markdown and CSV, charts) into a directory, on scenes made
# one way (bench_scene); the swarm benchmarks start `ibr` servers as child
# processes. Above the viewer, below the command line.
add_library(ibr_bench STATIC
  bench_scene.cc bench_scene.h
  depth_compare.cc depth_compare.h
  cache_bench.cc cache_bench.h
  plot.cc plot.h
  internal/render_bench_rows.h
  render_bench.cc render_bench.h
  render_bench_contention.cc
  render_bench_summary.cc
  report.cc report.h
  soak_adversary.cc soak_adversary.h
  soak_bench.cc soak_bench.h
  tracker_bench.cc tracker_bench.h
  transport_bench.cc transport_bench.h
  transport_clients.cc transport_clients.h
)
add_library(ibr::bench ALIAS ibr_bench)
target_link_libraries(ibr_bench
  PUBLIC ibr_render ibr_scene_io ibr_scene ibr_common opencv_core absl::status absl::statusor
  PRIVATE ibr_warnings ibr_peer ibr_buffer ibr_proto opencv_imgproc opencv_imgcodecs
          nlohmann_json::nlohmann_json glog::glog absl::strings absl::str_format)

# Google Benchmark micro-benchmarks of the inner loops (see microbench.cc).
add_executable(ibr_microbench microbench.cc)
target_link_libraries(ibr_microbench PRIVATE ibr_warnings ibr_bench ibr_render ibr_scene_io
  benchmark::benchmark absl::strings)

# The references' depth estimators side by side on the built-in scenes (see depth_compare.h).
add_executable(ibr_depth_compare depth_compare_main.cc)
target_link_libraries(ibr_depth_compare PRIVATE ibr_warnings ibr_bench)
