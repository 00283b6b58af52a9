add_library(ibr_peer
  shard.cc shard.h
)
add_library(ibr::peer ALIAS ibr_peer)
target_link_libraries(ibr_peer
  PUBLIC ibr_render ibr_common
  PRIVATE ibr_warnings absl::strings absl::str_format)
