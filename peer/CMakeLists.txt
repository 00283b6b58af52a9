add_library(ibr_peer
  announcer.cc announcer.h
  buffer_manager.cc buffer_manager.h
  buffer_service.cc buffer_service.h
  cache_simulation.cc cache_simulation.h
  grpc_fetcher.cc grpc_fetcher.h
  image_store.cc image_store.h
  peer_service.cc peer_service.h
  replacement_policy.cc replacement_policy.h
  shard.cc shard.h
  tracker_client.cc tracker_client.h
  two_level_buffer.cc two_level_buffer.h
  viewer.cc viewer.h
)
add_library(ibr::peer ALIAS ibr_peer)
target_link_libraries(ibr_peer
  PUBLIC ibr_render ibr_proto ibr_common Eigen3::Eigen Threads::Threads absl::synchronization
         absl::time
  PRIVATE ibr_warnings absl::strings absl::str_format)
