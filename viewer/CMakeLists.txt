# The viewer application: joins a scene, wires the buffer service, the fetcher
# and the renderer, runs the frame loop.
add_library(ibr_viewer
  viewer.cc viewer.h
)
add_library(ibr::viewer ALIAS ibr_viewer)
target_link_libraries(ibr_viewer
  PUBLIC ibr_peer ibr_render ibr_scene_io ibr_scene opencv_core
  PRIVATE ibr_warnings absl::strings absl::str_format)
