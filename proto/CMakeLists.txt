# Generated code goes to the build tree and is wrapped, with rpc.{h,cc} (the
# settings every channel and server shares), as one library: ibr_proto.
# Every .proto here gets both the message code and the gRPC service stubs.
set(IBR_PROTOS ibr/v1/scene.proto ibr/v1/tracker.proto ibr/v1/peer.proto ibr/v1/tracker_state.proto
  grpc/health/v1/health.proto)

set(_gen_dir ${CMAKE_CURRENT_BINARY_DIR})
set(_gen_srcs)
foreach(_proto ${IBR_PROTOS})
  string(REGEX REPLACE "\\.proto$" "" _stem ${_proto})
  set(_outs ${_gen_dir}/${_stem}.pb.cc ${_gen_dir}/${_stem}.pb.h
            ${_gen_dir}/${_stem}.grpc.pb.cc ${_gen_dir}/${_stem}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${_outs}
    COMMAND protobuf::protoc
      --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
      --cpp_out=${_gen_dir}
      --grpc_out=${_gen_dir}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${CMAKE_CURRENT_SOURCE_DIR}/${_proto}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${_proto}
    COMMENT "protoc ${_proto}")
  list(APPEND _gen_srcs ${_outs})
endforeach()

# The generated code, compiled without our warnings.
add_library(ibr_proto_generated STATIC ${_gen_srcs})
target_include_directories(ibr_proto_generated PUBLIC ${_gen_dir})
target_link_libraries(ibr_proto_generated PUBLIC protobuf::libprotobuf gRPC::grpc++)

add_library(ibr_proto rpc.cc rpc.h rpc_server.cc rpc_server.h)
add_library(ibr::proto ALIAS ibr_proto)
target_link_libraries(ibr_proto
  PUBLIC ibr_proto_generated ibr_common gRPC::grpc++ absl::status absl::statusor
    absl::synchronization absl::time
  PRIVATE ibr_warnings gRPC::grpc++_reflection absl::strings)
