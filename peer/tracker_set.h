#ifndef IBR_PEER_TRACKER_SET_H_
#define IBR_PEER_TRACKER_SET_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "ibr/v1/tracker.grpc.pb.h"

namespace ibr {

// The trackers a client may ask: `--tracker A,B,...`, trackers that share one
// directory (one Redis) and so give the same answers. A call goes to the
// tracker that answered last; when it fails UNAVAILABLE or DEADLINE_EXCEEDED
// (the tracker is down, unreachable or hung) it is made again on the next,
// each tracker at most once per call, so a client rides out the loss of all
// but one. Trackers whose channel is in TRANSIENT_FAILURE (gRPC's own
// connectivity check: a refused or reset connection) are tried last.
// Thread-safe.
class TrackerSet {
 public:
  // `list`: one or more host:port, comma-separated; INVALID_ARGUMENT names a
  // bad or repeated entry.
  static absl::StatusOr<std::unique_ptr<TrackerSet>> Create(const std::string& list);

  // Makes the rpc `method` of the stub, e.g.
  //   trackers.Call(&v1::Tracker::Stub::Locate, timeout, request, &response),
  // with a fresh context per attempt, each with a deadline `timeout` ahead.
  // The status is the last attempt's; `*answered`, if given, is set to the
  // address that gave it.
  template <typename Request, typename Response>
  grpc::Status Call(grpc::Status (v1::Tracker::Stub::*method)(grpc::ClientContext*, const Request&,
                                                              Response*),
                    absl::Duration timeout, const Request& request, Response* response,
                    std::string* answered = nullptr) {
    return Invoke(
        timeout,
        [&](v1::Tracker::Stub& stub, grpc::ClientContext& context) {
          return (stub.*method)(&context, request, response);
        },
        answered);
  }

  // Waits until some tracker's channel is connected; false after `timeout`.
  bool WaitForAny(absl::Duration timeout);

  const std::string& list() const { return list_; }  // as given, for messages
  std::string current() const;                       // the address asked first
  size_t size() const { return trackers_.size(); }

 private:
  struct Tracker {
    std::string address;
    std::shared_ptr<grpc::Channel> channel;
    std::unique_ptr<v1::Tracker::Stub> stub;
  };
  explicit TrackerSet(std::string list) : list_(std::move(list)) {}
  using Attempt = std::function<grpc::Status(v1::Tracker::Stub&, grpc::ClientContext&)>;
  grpc::Status Invoke(absl::Duration timeout, const Attempt& attempt, std::string* answered);

  const std::string list_;
  std::vector<Tracker> trackers_;
  std::atomic<size_t> current_{0};
};

// Whether a failed call is worth making at another tracker: the tracker
// could not answer, as opposed to an answer (NOT_FOUND, PERMISSION_DENIED...).
bool IsTrackerDown(grpc::StatusCode code);

}  // namespace ibr

#endif  // IBR_PEER_TRACKER_SET_H_
