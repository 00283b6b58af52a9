# The command line. ibr_cli holds what `ibr` and `ibrd` share (set-up,
# parsing, the daemon commands) and links no OpenCV.
add_library(ibr_cli STATIC
  cli.cc cli.h
  commands.h
  network_commands.cc
)
# `ibr --version`: the project's version and the commit it was configured at.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  OUTPUT_VARIABLE IBR_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT IBR_GIT_COMMIT)
  set(IBR_GIT_COMMIT unknown)
endif()
# A commit or checkout moves HEAD and appends to its log: CMake then configures
# again, so the commit printed is the one built, not the one first configured.
execute_process(COMMAND git rev-parse --absolute-git-dir WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  OUTPUT_VARIABLE IBR_GIT_DIR OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(IBR_GIT_DIR AND EXISTS "${IBR_GIT_DIR}/logs/HEAD")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${IBR_GIT_DIR}/logs/HEAD")
endif()
set_source_files_properties(cli.cc PROPERTIES COMPILE_DEFINITIONS
  "IBR_VERSION=\"${PROJECT_VERSION}\";IBR_GIT_COMMIT=\"${IBR_GIT_COMMIT}\"")
target_link_libraries(ibr_cli
  PUBLIC ibr_common CLI11::CLI11 absl::status
  PRIVATE ibr_warnings ibr_tracker ibr_peer ibr_scene ibr_proto ibr_common glog::glog
          absl::strings absl::str_format absl::synchronization)

# `ibrd`: tracker, peer, fetch, health.
add_executable(ibrd ibrd_main.cc)
target_link_libraries(ibrd PRIVATE ibr_warnings ibr_cli)

# `ibr`: every command.
add_executable(ibr
  bench_commands.cc
  eval_command.cc
  main.cc
  path_command.cc
  render_command.cc
  scene_commands.cc
  view_command.cc
)
target_link_libraries(ibr PRIVATE ibr_warnings ibr_cli ibr_bench ibr_viewer ibr_tracker ibr_peer
  ibr_buffer ibr_render ibr_scene_io ibr_scene ibr_proto ibr_common CLI11::CLI11
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
  nlohmann_json::nlohmann_json glog::glog absl::strings absl::str_format)

# `cmake --install build [--prefix DIR]` (or `make install`): the two binaries
# into DIR/bin (default /usr/local/bin), on the PATH.
include(GNUInstallDirs)
install(TARGETS ibr ibrd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
