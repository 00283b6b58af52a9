add_library(ibr_peer
  buffer_manager.cc buffer_manager.h
  buffer_service.cc buffer_service.h
  cache_simulation.cc cache_simulation.h
  replacement_policy.cc replacement_policy.h
  shard.cc shard.h
  two_level_buffer.cc two_level_buffer.h
)
add_library(ibr::peer ALIAS ibr_peer)
target_link_libraries(ibr_peer
  PUBLIC ibr_render ibr_common Eigen3::Eigen Threads::Threads
  PRIVATE ibr_warnings absl::strings absl::str_format)
