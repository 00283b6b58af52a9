#ifndef IBR_PROTO_RAW_UNARY_H_
#define IBR_PROTO_RAW_UNARY_H_

// Unary rpcs on gRPC's callback API that take their request as bytes
// (WithRawCallbackMethod_*), so that bytes that are not the request message
// get INVALID_ARGUMENT naming it: gRPC's own parse failure answers INTERNAL or
// UNIMPLEMENTED with no message.

#include <grpcpp/grpcpp.h>
#include <grpcpp/support/proto_buffer_reader.h>
#include <grpcpp/support/proto_buffer_writer.h>

#include <string>

#include "absl/strings/str_cat.h"

namespace ibr {

// `raw` parsed into `request`; INVALID_ARGUMENT "RPC: the request is not an
// ibr.v1.XRequest" where it is not one.
template <typename Request>
grpc::Status ParseRawRequest(const grpc::ByteBuffer* raw, const char* rpc, Request* request) {
  grpc::ByteBuffer bytes(*raw);
  if (!grpc::GenericDeserialize<grpc::ProtoBufferReader, Request>(&bytes, request).ok()) {
    return {grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat(rpc, ": the request is not an ", Request::descriptor()->full_name())};
  }
  return grpc::Status::OK;
}

// Finishes `reactor` with `status`, and `response` serialized into `out`
// where it is OK.
template <typename Response>
void FinishRaw(grpc::ServerUnaryReactor* reactor, grpc::Status status, const Response& response,
               grpc::ByteBuffer* out) {
  bool own_buffer = false;
  if (status.ok()) {
    status = grpc::GenericSerialize<grpc::ProtoBufferWriter, Response>(response, out, &own_buffer);
  }
  reactor->Finish(status);
}

// A raw unary call answered at once, on the thread that read it: the request
// parsed, `handle(request, response)` called, the answer sent.
template <typename Request, typename Response, typename Handle>
grpc::ServerUnaryReactor* AnswerRaw(grpc::CallbackServerContext* context,
                                    const grpc::ByteBuffer* raw, grpc::ByteBuffer* out,
                                    const char* rpc, Handle handle) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  Request request;
  Response response;
  grpc::Status status = ParseRawRequest(raw, rpc, &request);
  if (status.ok()) status = handle(&request, &response);
  FinishRaw(reactor, std::move(status), response, out);
  return reactor;
}

}  // namespace ibr

#endif  // IBR_PROTO_RAW_UNARY_H_
