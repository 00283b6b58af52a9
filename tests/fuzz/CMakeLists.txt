# libFuzzer targets (`make fuzz`, tests/fuzz/run.sh): a build of their own
# with clang, -DIBR_FUZZ=ON, where every library is compiled with coverage
# instrumentation, ASan and UBSan (the top-level CMakeLists.txt).
add_library(ibr_fuzz_support STATIC fuzz_support.cc fuzz_support.h)
target_link_libraries(ibr_fuzz_support PUBLIC ibr_scene_io ibr_scene ibr_common glog::glog
  PRIVATE opencv_core)

add_custom_target(fuzz_targets)

# <name>_fuzz from <name>_fuzz.cc, linked with libFuzzer's main.
function(ibr_fuzz_target name)
  add_executable(${name}_fuzz ${name}_fuzz.cc)
  target_link_libraries(${name}_fuzz PRIVATE ibr_fuzz_support ${ARGN})
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_targets ${name}_fuzz)
endfunction()

ibr_fuzz_target(colmap_text ibr_scene_io)
ibr_fuzz_target(colmap_binary ibr_scene_io)
ibr_fuzz_target(manifest ibr_scene ibr_proto)
ibr_fuzz_target(image_header ibr_scene)
ibr_fuzz_target(tracker_service ibr_tracker ibr_proto)
ibr_fuzz_target(peer_service ibr_peer ibr_proto)

# Writes each target's seed corpus (tiny, made from the tiny scene).
add_executable(fuzz_seeds fuzz_seeds.cc)
target_link_libraries(fuzz_seeds PRIVATE ibr_fuzz_support ibr_scene_io ibr_proto)
add_dependencies(fuzz_targets fuzz_seeds)
