#ifndef IBR_TRACKER_TRACKER_SERVICE_H_
#define IBR_TRACKER_TRACKER_SERVICE_H_

#include "ibr/v1/tracker.grpc.pb.h"
#include "tracker/directory.h"

namespace ibr {

// The ibr.v1.Tracker gRPC service over a Directory (which does the checks
// and keeps the state): this class only converts messages.
class TrackerService final : public v1::Tracker::Service {
 public:
  explicit TrackerService(Directory* directory);

  grpc::Status PublishScene(grpc::ServerContext*, const v1::PublishSceneRequest* request,
                            v1::PublishSceneResponse* response) override;
  grpc::Status GetScene(grpc::ServerContext*, const v1::GetSceneRequest* request,
                        v1::GetSceneResponse* response) override;
  grpc::Status Announce(grpc::ServerContext*, const v1::AnnounceRequest* request,
                        v1::AnnounceResponse* response) override;
  grpc::Status Leave(grpc::ServerContext*, const v1::LeaveRequest* request,
                     v1::LeaveResponse* response) override;
  grpc::Status ListScenes(grpc::ServerContext*, const v1::ListScenesRequest* request,
                          v1::ListScenesResponse* response) override;
  grpc::Status Locate(grpc::ServerContext*, const v1::LocateRequest* request,
                      v1::LocateResponse* response) override;

 private:
  Directory& directory_;
};

v1::Role ToProto(PeerRole role);
PeerRole FromProto(v1::Role role);

}  // namespace ibr

#endif  // IBR_TRACKER_TRACKER_SERVICE_H_
