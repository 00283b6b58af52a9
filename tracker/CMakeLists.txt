# The directory and its gRPC service. No OpenCV.
add_library(ibr_tracker
  directory.cc directory.h
  directory_errors.cc directory_errors.h
  memory_directory.cc memory_directory.h
  redis_directory.cc redis_directory.h
  redis_tls.cc redis_tls.h
  tracker_node.cc tracker_node.h
  tracker_service.cc tracker_service.h
)
add_library(ibr::tracker ALIAS ibr_tracker)
target_link_libraries(ibr_tracker
  PUBLIC ibr_scene ibr_proto absl::status absl::statusor absl::synchronization absl::time
  PRIVATE ibr_warnings absl::strings absl::str_format hiredis::hiredis OpenSSL::SSL)
