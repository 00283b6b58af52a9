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
class TrackerService final : public v1::Tracker::CallbackService {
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

  // The callback API's entry points: each answers with the function above.
  grpc::ServerUnaryReactor* PublishScene(grpc::CallbackServerContext* context,
                                         const v1::PublishSceneRequest* request,
                                         v1::PublishSceneResponse* response) override;
  grpc::ServerUnaryReactor* GetScene(grpc::CallbackServerContext* context,
                                     const v1::GetSceneRequest* request,
                                     v1::GetSceneResponse* response) override;
  grpc::ServerUnaryReactor* Announce(grpc::CallbackServerContext* context,
                                     const v1::AnnounceRequest* request,
                                     v1::AnnounceResponse* response) override;
  grpc::ServerUnaryReactor* Leave(grpc::CallbackServerContext* context,
                                  const v1::LeaveRequest* request,
                                  v1::LeaveResponse* response) override;
  grpc::ServerUnaryReactor* ListScenes(grpc::CallbackServerContext* context,
                                       const v1::ListScenesRequest* request,
                                       v1::ListScenesResponse* response) override;
  grpc::ServerUnaryReactor* Locate(grpc::CallbackServerContext* context,
                                   const v1::LocateRequest* request,
                                   v1::LocateResponse* response) override;

 private:
  Directory& directory_;
};

v1::Role ToProto(PeerRole role);
PeerRole FromProto(v1::Role role);

}  // namespace ibr

#endif  // IBR_TRACKER_TRACKER_SERVICE_H_
