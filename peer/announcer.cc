#include "peer/announcer.h"

#include <glog/logging.h>

#include <chrono>

#include "absl/strings/str_cat.h"
#include "common/status.h"
#include "proto/rpc.h"
#include "scene/manifest_proto.h"

namespace ibr {
namespace {

constexpr absl::Duration kCallDeadline = absl::Seconds(2);
constexpr absl::Duration kRetryInterval = absl::Milliseconds(500);

}  // namespace

Announcer::Announcer(AnnouncerOptions options)
    : options_(std::move(options)), scene_id_(SceneIdOf(options_.manifest)) {}

absl::StatusOr<std::unique_ptr<Announcer>> Announcer::Start(AnnouncerOptions options) {
  std::unique_ptr<Announcer> announcer(new Announcer(std::move(options)));
  const AnnouncerOptions& o = announcer->options_;
  IBR_ASSIGN_OR_RETURN(announcer->trackers_, TrackerSet::Create(o.tracker));
  if (!announcer->trackers_->WaitForAny(o.connect_timeout)) {
    return absl::UnavailableError(absl::StrCat("cannot reach the tracker at ", o.tracker,
                                               " within ",
                                               absl::FormatDuration(o.connect_timeout)));
  }
  // A peer started before its origin finds the scene unknown and may not
  // publish it itself: it waits for the origin, as long as for the tracker.
  // So does one whose identity is over its announce rate (other processes of
  // the same identity announcing at once): the rate lets it in shortly.
  const absl::Time give_up = absl::Now() + o.connect_timeout;
  for (bool said = false;; said = true) {
    absl::Status status = announcer->AnnounceOnce();
    if (status.ok()) break;
    const bool transient = absl::IsFailedPrecondition(status) || absl::IsResourceExhausted(status);
    if (!transient || absl::Now() + kRetryInterval > give_up) {
      return Annotate(status, absl::StrCat("tracker ", o.tracker));
    }
    LOG_IF(INFO, !said) << status.message() << "; waiting up to "
                        << absl::FormatDuration(o.connect_timeout) << " for it";
    absl::SleepFor(kRetryInterval);
  }
  LOG(INFO) << "announced to the tracker at " << announcer->trackers_->current() << " as '"
            << o.peer_id << "' (" << v1::Role_Name(o.role) << ") at " << o.address
            << "; renewing every " << absl::FormatDuration(announcer->interval_);
  announcer->thread_ = std::thread([a = announcer.get()] { a->Run(); });
  return announcer;
}

Announcer::~Announcer() { Stop(); }

absl::Status Announcer::AnnounceOnce() {
  v1::AnnounceRequest request;
  request.set_scene_id(scene_id_);
  request.set_peer_id(options_.peer_id);
  request.set_address(options_.address);
  request.set_role(options_.role);
  for (ImageId id : options_.held()) request.add_held_image_ids(id.value());
  request.set_load(options_.load ? options_.load() : 0);
  for (int attempt = 0; attempt < 2; ++attempt) {
    v1::AnnounceResponse response;
    std::string tracker;
    const grpc::Status status =
        trackers_->Call(&v1::Tracker::Stub::Announce, kCallDeadline, request, &response, &tracker);
    VLOG(1) << "announced " << request.held_image_ids_size() << " images, load " << request.load()
            << ", to " << tracker << ": " << FromGrpc(status);
    if (status.ok()) {
      interval_ = absl::Milliseconds(std::max<uint32_t>(response.announce_interval_ms(), 100));
      return absl::OkStatus();
    }
    if (status.error_code() != grpc::StatusCode::NOT_FOUND || attempt > 0) {
      return FromGrpc(status);
    }
    // The tracker does not know the scene: publish it, then announce again.
    v1::PublishSceneRequest publish;
    *publish.mutable_manifest() = ManifestToProto(options_.manifest);
    publish.set_scene_id(scene_id_);
    v1::PublishSceneResponse published;
    if (grpc::Status s =
            trackers_->Call(&v1::Tracker::Stub::PublishScene, kCallDeadline, publish, &published);
        !s.ok()) {
      if (s.error_code() == grpc::StatusCode::PERMISSION_DENIED &&
          options_.role != v1::ROLE_ORIGIN) {
        return absl::FailedPreconditionError(absl::StrCat(
            "the tracker does not know scene ", scene_id_, " ('", options_.manifest.name,
            "') and only its origin may publish it (", s.error_message(), ")"));
      }
      return Annotate(FromGrpc(s), "PublishScene");
    }
    LOG(INFO) << "published scene " << scene_id_ << " ('" << options_.manifest.name << "')";
  }
  return absl::OkStatus();
}

void Announcer::Run() {
  absl::Duration wait = interval_;
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    wake_.wait_for(lock, absl::ToChronoMilliseconds(wait), [&] { return stopping_ || notified_; });
    if (stopping_) break;
    notified_ = false;
    lock.unlock();
    const absl::Status status = AnnounceOnce();
    if (!status.ok()) {
      LOG(WARNING) << "announce to " << options_.tracker << " failed (retrying in "
                   << absl::FormatDuration(kRetryInterval) << "): " << status;
    }
    wait = status.ok() ? interval_ : kRetryInterval;
    lock.lock();
  }
}

void Announcer::Notify() {
  std::lock_guard lock(mutex_);
  notified_ = true;
  wake_.notify_all();
}

void Announcer::Stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    wake_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  if (trackers_ == nullptr) return;
  v1::LeaveRequest request;
  request.set_scene_id(scene_id_);
  request.set_peer_id(options_.peer_id);
  v1::LeaveResponse response;
  std::string tracker;
  if (grpc::Status status = trackers_->Call(&v1::Tracker::Stub::Leave, absl::Seconds(1), request,
                                            &response, &tracker);
      !status.ok()) {
    LOG(WARNING) << "leave at " << options_.tracker << " failed: " << status.error_message();
    return;
  }
  LOG(INFO) << "left the tracker at " << tracker;
}

}  // namespace ibr
