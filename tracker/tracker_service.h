#ifndef IBR_TRACKER_TRACKER_SERVICE_H_
#define IBR_TRACKER_TRACKER_SERVICE_H_

#include "ibr/v1/tracker.grpc.pb.h"
#include "tracker/directory.h"

namespace ibr {

// The ibr.v1.Tracker gRPC service over a Directory (which does the checks
// and keeps the state): this class only converts messages. It is served on
// gRPC's callback API: a call is answered on the thread that read it, with no
// hand-off to a pool of synchronous-server threads (whose futex wake-ups
// dominate a loaded tracker's time). Each rpc is
// also a plain function of (context, request, response), which the tests and
// the fuzzer call directly.
// Every rpc on the callback API, each taking its request as bytes.
using RawTrackerService = v1::Tracker::WithRawCallbackMethod_PublishScene<
    v1::Tracker::WithRawCallbackMethod_GetScene<v1::Tracker::WithRawCallbackMethod_Announce<
        v1::Tracker::WithRawCallbackMethod_Leave<v1::Tracker::WithRawCallbackMethod_ListScenes<
            v1::Tracker::WithRawCallbackMethod_Locate<v1::Tracker::Service>>>>>>;

class TrackerService final : public RawTrackerService {
 public:
  explicit TrackerService(Directory* directory);

  grpc::Status PublishScene(grpc::ServerContextBase* context,
                            const v1::PublishSceneRequest* request,
                            v1::PublishSceneResponse* response);
  grpc::Status GetScene(grpc::ServerContextBase* context, const v1::GetSceneRequest* request,
                        v1::GetSceneResponse* response);
  grpc::Status Announce(grpc::ServerContextBase* context, const v1::AnnounceRequest* request,
                        v1::AnnounceResponse* response);
  grpc::Status Leave(grpc::ServerContextBase* context, const v1::LeaveRequest* request,
                     v1::LeaveResponse* response);
  grpc::Status ListScenes(grpc::ServerContextBase* context, const v1::ListScenesRequest* request,
                          v1::ListScenesResponse* response);
  grpc::Status Locate(grpc::ServerContextBase* context, const v1::LocateRequest* request,
                      v1::LocateResponse* response);

  // The callback API's entry points, raw: each parses its request itself
  // (INVALID_ARGUMENT, naming the message, for bytes that are not one; gRPC
  // would answer UNIMPLEMENTED with no message) and answers with the
  // function above.
  grpc::ServerUnaryReactor* PublishScene(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetScene(grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Announce(grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Leave(grpc::CallbackServerContext* context,
                                  const grpc::ByteBuffer* request,
                                  grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListScenes(grpc::CallbackServerContext* context,
                                       const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Locate(grpc::CallbackServerContext* context,
                                   const grpc::ByteBuffer* request,
                                   grpc::ByteBuffer* response) override;

 private:
  Directory& directory_;
};

v1::Role ToProto(PeerRole role);
PeerRole FromProto(v1::Role role);

}  // namespace ibr

#endif  // IBR_TRACKER_TRACKER_SERVICE_H_
