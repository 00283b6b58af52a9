# The bottom layer: no gRPC, no OpenCV, no protobuf.
add_library(ibr_common
  address.cc address.h
  identity.cc identity.h
  fs.cc fs.h
  output_dir.cc output_dir.h
  ids.h
  process.cc process.h
  progress.cc progress.h
  sha256.cc sha256.h
  stats.cc stats.h
  status.cc status.h
  wait_policy.cc wait_policy.h
)
add_library(ibr::common ALIAS ibr_common)
target_include_directories(ibr_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ibr_common
  PUBLIC absl::status absl::statusor absl::strings glog::glog
  PRIVATE ibr_warnings OpenSSL::Crypto)
