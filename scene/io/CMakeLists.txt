# Scenes in and out, with OpenCV: image encode/decode, dataset import (COLMAP, LLFF, NeRF) and export, the
# synthetic scenes (their ray tracer, presets and ground truth), sharding, camera path files.
add_library(ibr_scene_io
  camera_path.cc camera_path.h
  depth_io.cc depth_io.h
  colmap.cc colmap.h
  colmap_binary.cc colmap_binary.h
  colmap_model.cc colmap_model.h
  colmap_text.cc colmap_text.h
  dataset.cc dataset.h
  export.cc export.h
  export_sidecar.cc export_sidecar.h
  ground_truth.cc ground_truth.h
  llff.cc llff.h
  mask_io.cc mask_io.h
  nerf.cc nerf.h
  image_io.cc image_io.h
  npy.cc npy.h
  ray_tracer.cc ray_tracer.h
  shard.cc shard.h
  synth.cc synth.h
)
add_library(ibr::scene_io ALIAS ibr_scene_io)
target_link_libraries(ibr_scene_io
  PUBLIC ibr_scene opencv_core
  PRIVATE ibr_warnings opencv_imgproc opencv_imgcodecs opencv_calib3d nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX absl::strings
          absl::str_format)
