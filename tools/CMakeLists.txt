add_executable(ibr
  main.cc
  commands.h
  progress.cc progress.h
  scene_commands.cc
)
target_link_libraries(ibr PRIVATE ibr_warnings ibr_peer ibr_render ibr_common CLI11::CLI11
  glog::glog absl::strings absl::str_format)
