add_library(ibr_common
  ids.h
  sha256.cc sha256.h
  status.cc status.h
  fs.cc fs.h
  grpc_util.cc grpc_util.h
  process.cc process.h
)
add_library(ibr::common ALIAS ibr_common)
target_include_directories(ibr_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ibr_common
  PUBLIC absl::status absl::statusor absl::strings
         glog::glog gRPC::grpc++
  PRIVATE ibr_warnings OpenSSL::Crypto gRPC::grpc++_reflection)
