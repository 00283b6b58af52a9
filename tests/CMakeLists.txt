include(GoogleTest)

# One test executable per source file, registered as <folder>/<name> so that
# `ctest -R render/` runs one folder.
function(ibr_test folder name)
  string(REPLACE "/" "_" target "${folder}_${name}")
  add_executable(${target} ${folder}/${name}.cc)
  target_link_libraries(${target} PRIVATE ibr_warnings ibr_test_support GTest::gtest_main
    GTest::gmock ${ARGN})
  add_test(NAME ${folder}/${name} COMMAND ${target})
  set_tests_properties(${folder}/${name} PROPERTIES
    ENVIRONMENT "IBR_BINARY=$<TARGET_FILE:ibr>;IBR_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()

# What every test links: no image codec, so that the tracker's tests link no
# OpenCV, as the tracker does not.
add_library(ibr_test_support STATIC support/test_support.cc support/test_support.h
  support/ibr_commands.cc support/ibr_commands.h)
target_link_libraries(ibr_test_support PUBLIC ibr_scene ibr_common GTest::gtest GTest::gmock
  PRIVATE ibr_warnings absl::strings)
# A tiny scene written to disk, for the tests of layers that read images.
add_library(ibr_tiny_scene STATIC support/tiny_scene.cc support/tiny_scene.h)
target_link_libraries(ibr_tiny_scene PUBLIC ibr_test_support ibr_scene_io PRIVATE ibr_warnings)
# The Directory's stores for its tests (memory; Redis behind a redis-server the test starts).
add_library(ibr_directory_stores STATIC support/directory_stores.cc support/directory_stores.h)
target_link_libraries(ibr_directory_stores PUBLIC ibr_test_support ibr_tracker PRIVATE ibr_warnings)

ibr_test(common sha256_test ibr_common)
ibr_test(common fs_test ibr_common)
ibr_test(common output_dir_test ibr_common)
ibr_test(common address_test ibr_common)
ibr_test(common process_test ibr_common)
ibr_test(common wait_policy_test ibr_common)
ibr_test(scene camera_test ibr_scene)
ibr_test(scene ranking_test ibr_scene)
ibr_test(scene scene_test ibr_scene_io ibr_tiny_scene)
ibr_test(scene image_header_test ibr_scene_io opencv_imgcodecs)
ibr_test(scene walk_test ibr_scene ibr_tiny_scene)
ibr_test(scene/io camera_path_test ibr_scene_io)
ibr_test(scene/io dataset_test ibr_scene_io)
ibr_test(scene/io depth_io_test ibr_scene_io opencv_imgcodecs)
# The small COLMAP reconstruction the colmap tests share.
add_library(ibr_colmap_fixture STATIC scene/io/colmap_fixture.cc scene/io/colmap_fixture.h)
target_link_libraries(ibr_colmap_fixture PUBLIC ibr_scene_io GTest::gtest PRIVATE ibr_warnings)
ibr_test(scene/io colmap_test ibr_colmap_fixture ibr_scene_io opencv_imgproc)
ibr_test(scene/io colmap_binary_test ibr_colmap_fixture ibr_scene_io)
ibr_test(scene/io colmap_model_test ibr_scene_io)
ibr_test(scene/io colmap_text_test ibr_colmap_fixture ibr_scene_io)
ibr_test(scene/io export_test ibr_scene_io)
ibr_test(scene/io ground_truth_test ibr_scene_io opencv_imgcodecs)
ibr_test(scene/io llff_test ibr_scene_io opencv_imgcodecs)
ibr_test(scene/io nerf_test ibr_scene_io opencv_imgcodecs nlohmann_json::nlohmann_json)
ibr_test(scene/io ray_tracer_test ibr_scene_io)
ibr_test(scene/io shard_test ibr_scene_io ibr_tiny_scene)
ibr_test(scene/io synth_test ibr_scene_io)
# The scenes the render tests share (tests/render/scenes.h).
add_library(ibr_render_test_scenes STATIC render/scenes.cc render/scenes.h)
target_link_libraries(ibr_render_test_scenes PUBLIC ibr_render ibr_scene_io GTest::gtest
  PRIVATE ibr_warnings)
ibr_test(render epipolar_test ibr_render ibr_scene_io)
ibr_test(render metrics_test ibr_render opencv_imgproc)
ibr_test(render target_renderer_test ibr_render ibr_tiny_scene)
ibr_test(render depth_fusion_test ibr_render_test_scenes opencv_imgproc)
ibr_test(render depth_warp_test ibr_render_test_scenes)
ibr_test(render rasterise_in_turn_test ibr_render_test_scenes)
ibr_test(render reference_depth_test ibr_render opencv_imgproc)
ibr_test(render patch_match_test ibr_render_test_scenes opencv_imgproc)
ibr_test(render render_options_test ibr_render)
ibr_test(render blend_test ibr_render_test_scenes)
ibr_test(render exposure_gains_test ibr_render_test_scenes)
ibr_test(render renderer_test ibr_render_test_scenes opencv_imgproc)
ibr_test(render epipolar_mesh_test ibr_render)
ibr_test(render scene_depth_test ibr_render ibr_scene_io)
ibr_test(render known_background_test ibr_render ibr_scene_io opencv_imgproc)
ibr_test(render foreground_mask_test ibr_render ibr_scene_io)
ibr_test(buffer buffer_manager_test ibr_buffer)
ibr_test(buffer buffer_service_test ibr_buffer)
ibr_test(buffer cache_simulation_test ibr_buffer)
ibr_test(buffer replacement_policy_test ibr_buffer)
ibr_test(buffer two_level_buffer_test ibr_buffer)
ibr_test(tracker directory_test ibr_directory_stores)
ibr_test(tracker tracker_service_test ibr_directory_stores)
ibr_test(peer grpc_fetcher_test ibr_peer ibr_tracker ibr_tiny_scene)
ibr_test(peer image_store_test ibr_peer ibr_tiny_scene)
ibr_test(peer peer_service_test ibr_peer ibr_tiny_scene)
ibr_test(viewer flight_test ibr_viewer)
ibr_test(viewer recorder_test ibr_viewer)
ibr_test(viewer viewer_test ibr_viewer)
ibr_test(viewer disk_fetcher_test ibr_viewer ibr_tiny_scene)
# The window under Xvfb, driven by xdotool; skipped where either or OpenGL is missing.
ibr_test(viewer window_test ibr_scene_io ibr_common)
add_dependencies(viewer_window_test ibr)
set_tests_properties(viewer/window_test PROPERTIES TIMEOUT 180
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
# The `ibr` binary run as a user runs it: the command line, `ibr scene`,
# `ibr render` and `ibr eval`, and each bench's --quick smoke test.
foreach(name cli_test main_test scene_commands_test render_command_test bench_commands_test)
  ibr_test(tools ${name} ibr_scene_io)
  add_dependencies(tools_${name} ibr)
endforeach()
ibr_test(tools demo_test ibr_common)
add_dependencies(tools_demo_test ibr)
set_tests_properties(tools/demo_test PROPERTIES TIMEOUT 300)
# `cmake --install` into a temporary prefix: ibr and ibrd, and nothing else.
add_test(NAME tools/install_test
  COMMAND ${PROJECT_SOURCE_DIR}/tests/tools/install_test.sh ${CMAKE_BINARY_DIR})

# The charts' axes and drawing of the benchmark reports.
ibr_test(bench plot_test ibr_bench opencv_imgcodecs opencv_imgproc absl::str_format)
# Every micro-benchmark once, so that none rots unnoticed.
add_test(NAME bench/microbench_smoke COMMAND ibr_microbench --benchmark_min_time=0)

# The swarm on loopback: real tracker and peer processes (the `ibr` binary).
ibr_test(net swarm_test ibr_peer ibr_directory_stores)
ibr_test(net rpc_server_test ibr_proto)
add_dependencies(net_swarm_test ibr)
set_tests_properties(net/swarm_test PROPERTIES TIMEOUT 300)

# grpcurl against a real tracker and origin peer (reflection, health, Fetch).
# Skipped (77) where grpcurl is not installed: tools/install-grpcurl.sh.
add_test(NAME net/grpcurl_test COMMAND ${PROJECT_SOURCE_DIR}/tests/net/grpcurl_test.sh)
set_tests_properties(net/grpcurl_test PROPERTIES
  ENVIRONMENT "IBR_BINARY=$<TARGET_FILE:ibr>"
  SKIP_RETURN_CODE 77
  TIMEOUT 120)

# docker-compose end to end (label docker: `make test-docker`, run by .ci/run
# where a Docker engine answers; it skips itself, 77, where none does).
add_test(NAME deploy/compose_smoke COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/compose_smoke.sh)
set_tests_properties(deploy/compose_smoke PROPERTIES
  LABELS docker
  SKIP_RETURN_CODE 77
  TIMEOUT 2400)

# The Docker Swarm stack (deploy/stack.yml) on a single-node swarm; after compose_smoke,
# whose images it reuses.
add_test(NAME deploy/stack_smoke COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/stack_smoke.sh)
set_tests_properties(deploy/stack_smoke PROPERTIES
  LABELS docker
  SKIP_RETURN_CODE 77
  DEPENDS deploy/compose_smoke
  TIMEOUT 2400)

# The layering (docs/architecture.md): includes point down only, and ibrd
# and the tracker library link no OpenCV or OpenMP (checked with ldd).
add_executable(layering_tracker_probe layering/tracker_probe.cc)
target_link_libraries(layering_tracker_probe PRIVATE ibr_warnings ibr_tracker)
add_test(NAME layering/layering_test
  COMMAND ${PROJECT_SOURCE_DIR}/tests/layering/layering_test.sh ${PROJECT_SOURCE_DIR}
          $<TARGET_FILE:ibrd> $<TARGET_FILE:layering_tracker_probe>)

# Attacks on the swarm's identities over TLS (a real tracker and peers with
# certificates of one swarm CA) and on the tracker's state (`ctest -L security`).
ibr_test(security tls_attacks_test ibr_peer ibr_tracker)
add_dependencies(security_tls_attacks_test ibr)
set_tests_properties(security/tls_attacks_test PROPERTIES LABELS security TIMEOUT 300)
ibr_test(security tracker_state_test ibr_directory_stores)
set_tests_properties(security/tracker_state_test PROPERTIES LABELS security)
ibr_test(security tls_identity_test ibr_common)
set_tests_properties(security/tls_identity_test PROPERTIES LABELS security)
ibr_test(security descriptor_exhaustion_test ibr_common)
add_dependencies(security_descriptor_exhaustion_test ibr)
set_tests_properties(security/descriptor_exhaustion_test PROPERTIES LABELS security TIMEOUT 180)
ibr_test(security request_memory_test ibr_proto)
add_dependencies(security_request_memory_test ibr)
set_tests_properties(security/request_memory_test PROPERTIES LABELS security TIMEOUT 300)

# Attacks on inputs and limits (image bombs, path escapes, oversized requests,
# damaged images, stale staging directories, a full disk): each test asserts
# that the attack fails and the honest path still works.
foreach(name image_bomb_test path_escape_test oversized_request_test truncated_image_test
             stale_staging_test full_disk_test)
  ibr_test(security ${name} ibr_peer ibr_tracker ibr_tiny_scene opencv_imgcodecs ZLIB::ZLIB)
  add_dependencies(security_${name} ibr)
  set_tests_properties(security/${name} PROPERTIES LABELS security)
endforeach()

# The docs against the tree and the binary: every relative link resolves, every `ibr`
# command line in a code block parses, the README stays short, no comment is dated.
add_test(NAME docs/docs_check
  COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/docs/docs_check.py ${PROJECT_SOURCE_DIR}
          $<TARGET_FILE:ibr>)
