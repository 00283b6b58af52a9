# The scene model: cameras, ranking, the manifest (types, validation, id),
# scene directories checked without decoding, walks. No OpenCV: the daemons
# (ibrd) link this. Protobuf is private: only manifest_proto.{h,cc} knows it.
# zlib (private) inflates PNG image data to check a file's structure.
add_library(ibr_scene
  camera.cc camera.h
  image_header.cc image_header.h
  manifest.cc manifest.h
  manifest_proto.cc manifest_proto.h
  ranking.cc ranking.h
  scene.cc scene.h
  walk.cc walk.h
)
add_library(ibr::scene ALIAS ibr_scene)
target_link_libraries(ibr_scene
  PUBLIC ibr_common Eigen3::Eigen absl::status absl::statusor absl::strings
  PRIVATE ibr_warnings ibr_proto absl::str_format ZLIB::ZLIB)

add_subdirectory(io)
