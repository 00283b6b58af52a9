# The viewer application: joins a scene, wires the buffer service, the fetcher
# and the renderer, runs the frame loop; its window (GLFW, OpenGL, Dear ImGui)
# with keyboard and mouse flight, and the recording of a session; the demo's
# scene and swarm of child processes; the sessions `ibr view` and `ibr demo` run.
add_library(ibr_viewer
  demo.cc demo.h
  demo_swarm.cc demo_swarm.h
  flight.cc flight.h
  flight_window.cc flight_window.h
  disk_fetcher.cc disk_fetcher.h
  recorder.cc recorder.h
  video_file.cc video_file.h
  view_session.cc view_session.h
  viewer.cc viewer.h
)
add_library(ibr::viewer ALIAS ibr_viewer)
target_link_libraries(ibr_viewer
  PUBLIC ibr_peer ibr_render ibr_scene_io ibr_scene opencv_core
  PRIVATE ibr_warnings absl::strings absl::str_format opencv_imgproc opencv_videoio
          imgui::imgui glfw OpenGL::GL)
