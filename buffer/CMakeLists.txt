# The two-level buffer of thesis ch. 4, its replacement policies, the manager,
# its service thread and the simulator of ch. 3. No network.
add_library(ibr_buffer
  buffer_manager.cc buffer_manager.h
  buffer_service.cc buffer_service.h
  cache_simulation.cc cache_simulation.h
  replacement_policy.cc replacement_policy.h
  two_level_buffer.cc two_level_buffer.h
)
add_library(ibr::buffer ALIAS ibr_buffer)
target_link_libraries(ibr_buffer
  PUBLIC ibr_scene Threads::Threads absl::status absl::statusor
  PRIVATE ibr_warnings absl::strings absl::str_format)
