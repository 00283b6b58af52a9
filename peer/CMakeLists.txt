# A node of the swarm: the image store, the Peer service, the fetcher, the
# announcer, the tracker client. No OpenCV.
add_library(ibr_peer
  announcer.cc announcer.h
  grpc_fetcher.cc grpc_fetcher.h
  image_store.cc image_store.h
  internal/source_choice.cc internal/source_choice.h
  peer_node.cc peer_node.h
  peer_service.cc peer_service.h
  tracker_client.cc tracker_client.h
  tracker_set.cc tracker_set.h
)
add_library(ibr::peer ALIAS ibr_peer)
target_link_libraries(ibr_peer
  PUBLIC ibr_buffer ibr_scene ibr_proto Threads::Threads absl::synchronization absl::time
  PRIVATE ibr_warnings absl::flat_hash_set absl::strings absl::str_format)
