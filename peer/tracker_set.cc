#include "peer/tracker_set.h"

#include <glog/logging.h>

#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/address.h"
#include "common/status.h"
#include "proto/rpc.h"

namespace ibr {

bool IsTrackerDown(grpc::StatusCode code) {
  return code == grpc::StatusCode::UNAVAILABLE || code == grpc::StatusCode::DEADLINE_EXCEEDED;
}

absl::StatusOr<std::unique_ptr<TrackerSet>> TrackerSet::Create(const std::string& list) {
  std::unique_ptr<TrackerSet> set(new TrackerSet(list));
  std::set<std::string> seen;
  for (absl::string_view entry : absl::StrSplit(list, ',')) {
    const std::string address(absl::StripAsciiWhitespace(entry));
    if (absl::Status status = ValidateHostPort(address); !status.ok()) {
      return Annotate(status, absl::StrCat("tracker list '", ClipForMessage(list, 200), "'"));
    }
    if (!seen.insert(address).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("tracker list '", ClipForMessage(list, 200), "' names ", address, " twice"));
    }
    Tracker tracker{address, MakeChannel(address), nullptr};
    tracker.stub = v1::Tracker::NewStub(tracker.channel);
    set->trackers_.push_back(std::move(tracker));
  }
  return set;
}

std::string TrackerSet::current() const { return trackers_[current_.load()].address; }

grpc::Status TrackerSet::Invoke(absl::Duration timeout, const Attempt& attempt,
                                std::string* answered) {
  const size_t n = trackers_.size();
  const size_t first = current_.load();
  // The last one that answered first, then the others in order, those whose
  // connection is known to be failing after the rest.
  std::vector<size_t> order;
  std::vector<size_t> failing;
  for (size_t k = 0; k < n; ++k) {
    const size_t i = (first + k) % n;
    const bool down = k > 0 && trackers_[i].channel->GetState(/*try_to_connect=*/true) ==
                                   GRPC_CHANNEL_TRANSIENT_FAILURE;
    (down ? failing : order).push_back(i);
  }
  order.insert(order.end(), failing.begin(), failing.end());

  grpc::Status status;
  for (size_t k = 0; k < order.size(); ++k) {
    Tracker& tracker = trackers_[order[k]];
    grpc::ClientContext context;
    context.set_deadline(absl::ToChronoTime(absl::Now() + timeout));
    status = attempt(*tracker.stub, context);
    if (answered != nullptr) *answered = tracker.address;
    // Under TLS every swarm certificate is valid for the handshake; only a
    // tracker's may answer as the tracker. Its answer is dropped, and the
    // next tracker asked.
    const std::optional<CallerIdentity> server = ServerOf(context);
    if (server.has_value() && server->revoked) {
      status = RevokedStatus(*server, absl::StrCat("tracker ", tracker.address));
      LOG(WARNING) << status.error_message() << ": its answer is ignored";
      continue;
    }
    if (server.has_value() && server->role != "tracker") {
      status = grpc::Status(
          grpc::StatusCode::UNAUTHENTICATED,
          absl::StrCat("tracker ", tracker.address, " presented the certificate of '",
                       ClipForMessage(server->name, 64), "', a ", ClipForMessage(server->role, 16),
                       ", not a tracker's: its answer is ignored"));
      LOG(WARNING) << status.error_message();
      continue;
    }
    if (!IsTrackerDown(status.error_code())) {
      if (order[k] != first) {
        size_t expected = first;
        if (current_.compare_exchange_strong(expected, order[k])) {
          LOG(WARNING) << "tracker " << trackers_[first].address << " did not answer; using "
                       << tracker.address;
        }
      }
      return status;
    }
    VLOG(1) << "tracker " << tracker.address << ": " << status.error_message();
  }
  return status;
}

bool TrackerSet::WaitForAny(absl::Duration timeout) {
  const absl::Time give_up = absl::Now() + timeout;
  while (true) {
    for (size_t i = 0; i < trackers_.size(); ++i) {
      if (trackers_[i].channel->GetState(/*try_to_connect=*/true) == GRPC_CHANNEL_READY) {
        current_ = i;
        return true;
      }
    }
    if (absl::Now() >= give_up) return false;
    // Wake on the first one's change, or poll the others every 50 ms.
    trackers_.front().channel->WaitForStateChange(
        trackers_.front().channel->GetState(false),
        absl::ToChronoTime(std::min(give_up, absl::Now() + absl::Milliseconds(50))));
  }
}

}  // namespace ibr
