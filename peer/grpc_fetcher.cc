#include "peer/grpc_fetcher.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/sha256.h"
#include "common/status.h"
#include "peer/internal/source_choice.h"
#include "proto/rpc.h"

namespace ibr {
namespace {

constexpr absl::Duration kControlDeadline = absl::Seconds(2);  // Locate, Ping
constexpr double kSmoothing = 0.3;                             // of the EWMAs

double Smooth(double old_value, double sample) {
  return old_value <= 0 ? sample : (1 - kSmoothing) * old_value + kSmoothing * sample;
}

}  // namespace

absl::StatusOr<std::unique_ptr<GrpcFetcher>> GrpcFetcher::Create(GrpcFetcherOptions options) {
  if (options.tracker.empty()) return absl::InvalidArgumentError("fetcher: no tracker address");
  IBR_ASSIGN_OR_RETURN(std::unique_ptr<TrackerSet> trackers, TrackerSet::Create(options.tracker));
  if (options.max_in_flight < 1 || options.max_attempts < 1 ||
      options.max_attempts_per_second < 1) {
    return absl::InvalidArgumentError(
        "fetcher: max_in_flight, max_attempts and max_attempts_per_second must be >= 1");
  }
  if (options.failure_cooldown < absl::ZeroDuration() ||
      options.failure_cooldown_cap < options.failure_cooldown ||
      options.connect_timeout <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        "fetcher: failure_cooldown must be >= 0 and <= failure_cooldown_cap, connect_timeout > 0");
  }
  if (!options.make_payload) {
    options.make_payload = [](ImageId, FetchedImage fetched) {
      return ImagePayload(std::make_shared<const FetchedImage>(std::move(fetched)));
    };
  }
  return std::unique_ptr<GrpcFetcher>(new GrpcFetcher(std::move(options), std::move(trackers)));
}

GrpcFetcher::GrpcFetcher(GrpcFetcherOptions options, std::unique_ptr<TrackerSet> trackers)
    : options_(std::move(options)),
      scene_id_(SceneIdOf(options_.manifest)),
      trackers_(std::move(trackers)) {
  for (int i = 0; i < options_.max_in_flight; ++i) workers_.emplace_back([this] { Work(); });
}

GrpcFetcher::~GrpcFetcher() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    for (auto& [image, job] : jobs_) {
      job->cancelled = true;
      if (job->context != nullptr) job->context->TryCancel();
    }
  }
  wake_.notify_all();
  rested_.notify_all();
  for (std::thread& worker : workers_) worker.join();
}

void GrpcFetcher::Start(RefIndex image, std::shared_ptr<FetchSink> sink) {
  CHECK_LT(image.value(), options_.manifest.images.size()) << image;
  auto job = std::make_shared<Job>();
  job->image = image;
  job->progress = [sink, image](uint64_t received, uint64_t expected) {
    sink->OnProgress(image, received, expected);
  };
  const ImageId id = options_.manifest.images[image.value()].id;
  job->done = [this, sink, image, id](absl::StatusOr<FetchedImage> fetched) {
    if (fetched.ok()) {
      sink->OnArrived(image, options_.make_payload(id, *std::move(fetched)));
    } else {
      sink->OnFailed(image);
    }
  };
  Enqueue(std::move(job));
}

void GrpcFetcher::Enqueue(std::shared_ptr<Job> job) {
  {
    std::lock_guard lock(mutex_);
    ++stats_.images;
    jobs_[job->image] = job;
    queue_.push_back(std::move(job));
  }
  wake_.notify_one();
}

void GrpcFetcher::Cancel(RefIndex image) {
  std::lock_guard lock(mutex_);
  auto it = jobs_.find(image);
  if (it == jobs_.end()) return;
  std::shared_ptr<Job> job = it->second;
  job->cancelled = true;
  rested_.notify_all();  // a worker waiting out a rest for it
  if (job->context != nullptr) {
    job->context->TryCancel();  // the worker counts the cancel when the stream ends
    return;
  }
  auto queued = std::find(queue_.begin(), queue_.end(), job);
  if (queued != queue_.end()) {
    queue_.erase(queued);
    jobs_.erase(it);
    ++stats_.cancels;
  }
}

std::vector<absl::StatusOr<FetchedImage>> GrpcFetcher::FetchAll(const std::vector<int>& images) {
  struct Results {
    std::mutex mutex;
    std::condition_variable done;
    int left = 0;
    std::vector<absl::StatusOr<FetchedImage>> values;
  };
  auto results = std::make_shared<Results>();
  results->left = static_cast<int>(images.size());
  results->values.assign(images.size(), absl::UnknownError("not fetched"));
  for (size_t i = 0; i < images.size(); ++i) {
    auto job = std::make_shared<Job>();
    job->image = RefIndex(images[i]);
    job->progress = [](uint64_t, uint64_t) {};
    job->done = [results, i](absl::StatusOr<FetchedImage> fetched) {
      std::lock_guard lock(results->mutex);
      results->values[i] = std::move(fetched);
      if (--results->left == 0) results->done.notify_all();
    };
    Enqueue(std::move(job));
  }
  std::unique_lock lock(results->mutex);
  results->done.wait(lock, [&] { return results->left == 0; });
  return results->values;
}

void GrpcFetcher::Work() {
  std::unique_lock lock(mutex_);
  while (true) {
    wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
    if (stopping_) return;
    std::shared_ptr<Job> job = std::move(queue_.front());
    queue_.pop_front();
    lock.unlock();
    Transfer(*job);
    lock.lock();
    auto it = jobs_.find(job->image);
    if (it != jobs_.end() && it->second == job) jobs_.erase(it);
  }
}

std::vector<GrpcFetcher::Candidate> GrpcFetcher::Holders(ImageId id, bool refresh) {
  {
    std::lock_guard lock(mutex_);
    if (!refresh && absl::Now() - holders_time_ < options_.locate_ttl) return holders_[id];
  }
  // One Locate for the whole scene: a manifest is small, and every worker
  // then reads the same fresh list.
  v1::LocateRequest request;
  request.set_scene_id(scene_id_);
  for (const ReferenceImage& image : options_.manifest.images) {
    request.add_image_ids(image.id.value());
  }
  v1::LocateResponse response;
  std::string tracker;
  const grpc::Status status =
      trackers_->Call(&v1::Tracker::Stub::Locate, kControlDeadline, request, &response, &tracker);
  std::lock_guard lock(mutex_);
  if (!status.ok()) {
    LOG_EVERY_N(WARNING, 20) << "Locate at the tracker " << tracker
                             << " failed (using the last holder lists): " << status.error_message();
    return holders_[id];
  }
  holders_.clear();
  for (const v1::Location& location : response.locations()) {
    std::vector<Candidate>& list = holders_[ImageId(location.image_id())];
    for (const v1::Holder& holder : location.holders()) {
      if (holder.peer_id() == options_.self_peer_id) continue;
      // A source is a peer id at an address: its channel proves that name
      // under TLS, so a holder announcing an honest peer's address under a
      // name of its own gets a source of its own, which fails its handshake.
      const std::string key = absl::StrCat(holder.peer_id(), "@", holder.address());
      list.push_back({key, holder.peer_id(), holder.role() == v1::ROLE_ORIGIN, holder.load()});
      Source& source = sources_[key];
      if (source.stub == nullptr) {
        // Under TLS the holder must prove the name the tracker gave.
        source.channel = MakeChannelToPeer(holder.address(), holder.peer_id());
        source.stub = v1::Peer::NewStub(source.channel);
        source.stats.address = holder.address();
      }
      source.stats.peer_id = holder.peer_id();
      source.stats.origin = holder.role() == v1::ROLE_ORIGIN;
      source.load = holder.load();
    }
  }
  holders_time_ = absl::Now();
  VLOG(1) << "Locate at the tracker " << tracker << ": holders of " << response.locations_size()
          << " images";
  return holders_[id];
}

void GrpcFetcher::PingIfNew(const std::string& address) {
  v1::Peer::Stub* stub = nullptr;
  {
    std::lock_guard lock(mutex_);
    Source& source = sources_[address];
    // Only a source that is up: a ping of one that never answers would hold
    // the worker for the ping's whole deadline.
    if (source.pinged || source.stub == nullptr ||
        source.channel->GetState(false) != GRPC_CHANNEL_READY) {
      return;
    }
    source.pinged = true;
    stub = source.stub.get();  // sources are never erased: the pointer stays valid
  }
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + kControlDeadline));
  v1::PingResponse response;
  const absl::Time start = absl::Now();
  const grpc::Status status = stub->Ping(&context, v1::PingRequest(), &response);
  const double rtt_ms = absl::ToDoubleMilliseconds(absl::Now() - start);
  std::lock_guard lock(mutex_);
  Source& source = sources_[address];
  if (status.ok()) {
    source.stats.rtt_ms = Smooth(source.stats.rtt_ms, rtt_ms);
    source.load = response.load();
    VLOG(1) << "Ping of " << address << ": " << rtt_ms << " ms, load " << response.load();
  } else {
    ++source.stats.failures;
    const absl::Duration rest = FailSource(source, absl::Now());
    LOG(WARNING) << "Ping of " << address << " failed (it rests " << absl::FormatDuration(rest)
                 << "): " << status.error_message();
  }
}

absl::Duration GrpcFetcher::FailSource(Source& source, absl::Time now) {
  const absl::Duration rest = internal::RecordSourceFailure(
      source.health, now,
      {.first = options_.failure_cooldown, .cap = options_.failure_cooldown_cap});
  // A connect still pending counts again only a whole connect_timeout after the rest.
  source.connect_since = source.health.rest_until;
  return rest;
}

bool GrpcFetcher::CheckConnected(Source& source, absl::Time now) {
  const grpc_connectivity_state state = source.channel->GetState(/*try_to_connect=*/true);
  if (state == GRPC_CHANNEL_READY) {
    source.connect_since = absl::InfinitePast();
    return true;
  }
  if (internal::Resting(source.health, now)) return false;
  if (source.connect_since == absl::InfinitePast()) source.connect_since = now;
  const bool refused = state == GRPC_CHANNEL_TRANSIENT_FAILURE;
  if (refused || now - source.connect_since > options_.connect_timeout) {
    ++source.stats.failures;
    const absl::Duration rest = FailSource(source, now);
    LOG(WARNING) << "holder " << source.stats.address << " ("
                 << (source.stats.peer_id.empty() ? "?" : source.stats.peer_id) << ") "
                 << (refused ? "refused the connection"
                             : absl::StrCat("did not connect within ",
                                            absl::FormatDuration(options_.connect_timeout)))
                 << "; it rests " << absl::FormatDuration(rest);
  }
  return false;
}

bool GrpcFetcher::SleepUntil(std::unique_lock<std::mutex>& lock, Job& job, absl::Time until) {
  rested_.wait_until(lock, absl::ToChronoTime(until), [&] { return stopping_ || job.cancelled; });
  return !stopping_ && !job.cancelled;
}

std::string GrpcFetcher::PickSource(Job& job, ImageId id, uint64_t bytes_left,
                                    const std::set<std::string>& tried) {
  std::vector<Candidate> candidates = Holders(id, false);
  if (candidates.empty()) candidates = Holders(id, true);
  while (true) {
    for (const Candidate& c : candidates) PingIfNew(c.key);
    std::unique_lock lock(mutex_);
    const absl::Time now = absl::Now();
    std::vector<internal::SourceView> views;
    views.reserve(candidates.size());
    for (const Candidate& c : candidates) {
      Source& source = sources_[c.key];
      const bool connected = CheckConnected(source, now);
      views.push_back({.rtt_ms = source.stats.rtt_ms,
                       .in_flight = source.in_flight,
                       .load = std::max(source.load, c.load),
                       .origin = c.origin,
                       .banned = source.stats.banned,
                       .tried = tried.contains(c.key),
                       .cooling_down = internal::Resting(source.health, now),
                       .failed_recently = internal::FailedRecently(source.health),
                       .connected = connected});
    }
    const std::optional<size_t> best = internal::ChooseSource(
        views, bytes_left,
        {.bytes_per_second = bytes_per_second_, .origin_cost = options_.origin_cost});
    if (!best.has_value()) return "";
    const std::string& address = candidates[*best].key;
    // The best is still connecting: wait a little for its channel to change
    // (it comes up, or its connect_timeout makes it a failure and another
    // wins). Waiting on a channel polls gRPC's I/O, which is what moves every
    // pending connect on: a channel no call waits on is not polled.
    if (internal::ClassOf(views[*best]) == internal::SourceClass::kConnecting) {
      constexpr absl::Duration kConnectPoll = absl::Milliseconds(2);
      const std::shared_ptr<grpc::Channel> channel = sources_[address].channel;
      lock.unlock();
      channel->WaitForStateChange(channel->GetState(false), absl::ToChronoTime(now + kConnectPoll));
      lock.lock();
      if (stopping_ || job.cancelled) return "";
      continue;
    }
    // Nothing but resting holders: the rest is honoured.
    const absl::Time rest_until = sources_[address].health.rest_until;
    if (rest_until > now) {
      VLOG(1) << "image " << id << ": every holder failed recently; waiting "
              << absl::FormatDuration(rest_until - now) << " for " << address;
      if (!SleepUntil(lock, job, rest_until)) return "";
    }
    return address;
  }
}

void GrpcFetcher::AwaitHolders(ImageId id, int attempt) {
  const auto wait = std::chrono::milliseconds(50 << std::min(attempt, 4));
  VLOG(1) << "image " << id << ": no live holder known; looking again in " << wait.count() << " ms";
  std::this_thread::sleep_for(wait);
  Holders(id, true);
}

absl::Duration GrpcFetcher::Deadline(const std::string& address, uint64_t bytes_left) {
  std::lock_guard lock(mutex_);
  return internal::StreamDeadline(sources_[address].stats.rtt_ms, bytes_left, bytes_per_second_,
                                  options_.timeout_floor, options_.timeout_cap);
}

void GrpcFetcher::Transfer(Job& job) {
  const ReferenceImage& image = options_.manifest.images[job.image.value()];
  const std::string name = absl::StrFormat("image %d ('%s')", image.id.value(), image.name);
  const uint64_t total = image.byte_size + (image.depth ? image.depth->byte_size : 0);
  absl::StatusOr<std::shared_ptr<const std::string>> bytes = TransferAsset(
      job, {v1::ASSET_IMAGE, image.id, image.byte_size, image.sha256, name, 0, total});
  if (absl::IsCancelled(bytes.status())) return;
  if (!bytes.ok()) return job.done(bytes.status());
  FetchedImage fetched{*std::move(bytes), nullptr};
  if (image.depth.has_value()) {
    absl::StatusOr<std::shared_ptr<const std::string>> depth =
        TransferAsset(job, {v1::ASSET_DEPTH, image.id, image.depth->byte_size, image.depth->sha256,
                            "depth map of " + name, image.byte_size, total});
    if (absl::IsCancelled(depth.status())) return;
    std::lock_guard lock(mutex_);
    if (depth.ok()) {
      fetched.depth = *std::move(depth);
      ++stats_.depth_arrived;
    } else {
      ++stats_.depth_missed;
      LOG(WARNING) << depth.status().message() << "; the image is used without it (its depth is "
                   << "searched per frame)";
    }
  }
  job.done(std::move(fetched));
}

absl::StatusOr<std::shared_ptr<const std::string>> GrpcFetcher::TransferAsset(
    Job& job, const AssetSpec& asset) {
  Partial partial;
  partial.bytes->reserve(asset.byte_size);
  Outcome outcome = Outcome::kRetry;
  for (int attempt = 0; attempt < options_.max_attempts && outcome == Outcome::kRetry; ++attempt) {
    outcome = Attempt(job, asset, attempt, partial);
  }
  if (outcome == Outcome::kArrived)
    return std::shared_ptr<const std::string>(std::move(partial.bytes));
  if (outcome == Outcome::kCancelled) return absl::CancelledError(asset.label);
  return GiveUp(asset, partial);
}

GrpcFetcher::Outcome GrpcFetcher::Attempt(Job& job, const AssetSpec& asset, int attempt,
                                          Partial& partial) {
  if (CancelledNow(job)) return Outcome::kCancelled;
  {
    std::unique_lock lock(mutex_);
    const absl::Time next = internal::NextAttemptAt(partial.attempt_starts,
                                                    options_.max_attempts_per_second, absl::Now());
    if (!SleepUntil(lock, job, next)) {
      ++stats_.cancels;
      return Outcome::kCancelled;
    }
  }
  const uint64_t offset = partial.bytes->size();
  const std::string address = PickSource(job, asset.id, asset.byte_size - offset, partial.tried);
  if (CancelledNow(job)) return Outcome::kCancelled;
  if (address.empty()) {
    AwaitHolders(asset.id, attempt);
    return Outcome::kRetry;
  }
  partial.tried.insert(address);
  partial.attempt_starts.push_back(absl::Now());
  const absl::Duration deadline = Deadline(address, asset.byte_size - offset);
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + deadline));
  v1::Peer::Stub* stub = BeginStream(job, address, attempt > 0, &context);
  if (stub == nullptr) return Outcome::kCancelled;
  VLOG(1) << asset.label << ": attempt " << attempt + 1 << " from " << address << " at byte "
          << offset << ", deadline " << absl::FormatDuration(deadline);
  const StreamResult stream = ReceiveChunks(*stub, address, &context, job, asset, partial);
  return Settle(job, asset, stream, partial);
}

bool GrpcFetcher::CancelledNow(Job& job) {
  std::lock_guard lock(mutex_);
  if (job.cancelled) ++stats_.cancels;
  return job.cancelled;
}

v1::Peer::Stub* GrpcFetcher::BeginStream(Job& job, const std::string& address, bool retry,
                                         grpc::ClientContext* context) {
  std::lock_guard lock(mutex_);
  if (job.cancelled) {
    ++stats_.cancels;
    return nullptr;
  }
  Source& source = sources_[address];
  job.context = context;
  ++source.in_flight;
  ++source.stats.streams;
  ++stats_.requests;
  if (retry) ++stats_.retries;
  return source.stub.get();  // sources are never erased: the pointer stays valid
}

GrpcFetcher::StreamResult GrpcFetcher::ReceiveChunks(v1::Peer::Stub& stub,
                                                     const std::string& address,
                                                     grpc::ClientContext* context, Job& job,
                                                     const AssetSpec& asset, Partial& partial) {
  std::string& bytes = *partial.bytes;
  StreamResult result;
  result.address = address;
  result.offset = bytes.size();
  v1::FetchRequest request;
  request.set_scene_id(scene_id_);
  request.set_image_id(asset.id.value());
  request.set_offset(result.offset);
  request.set_asset(asset.asset);
  result.start = absl::Now();
  std::unique_ptr<grpc::ClientReader<v1::FetchChunk>> reader = stub.Fetch(context, request);
  v1::FetchChunk chunk;
  while (reader->Read(&chunk)) {
    if (result.first_chunk == absl::InfiniteFuture()) result.first_chunk = absl::Now();
    VLOG(2) << asset.label << ": chunk at byte " << chunk.offset() << ", " << chunk.data().size()
            << " bytes from " << address;
    if (chunk.offset() != bytes.size() || chunk.total_size() != asset.byte_size ||
        bytes.size() + chunk.data().size() > asset.byte_size) {
      result.misfit = true;
      context->TryCancel();
      break;
    }
    bytes.append(chunk.data());
    job.progress(asset.progress_base + bytes.size(), asset.progress_total);
  }
  result.status = reader->Finish();
  result.received = bytes.size() - result.offset;
  result.end = absl::Now();
  return result;
}

GrpcFetcher::Outcome GrpcFetcher::Settle(Job& job, const AssetSpec& asset,
                                         const StreamResult& stream, Partial& partial) {
  {
    std::lock_guard lock(mutex_);
    EndStream(job, stream, partial);
    if (job.cancelled) {
      ++stats_.cancels;
      VLOG(1) << asset.label << ": cancelled, " << stream.received << " bytes from "
              << stream.address;
      return Outcome::kCancelled;
    }
    if (stream.misfit) {
      RecordMisfit(asset, stream, partial);
      return Outcome::kRetry;
    }
    if (!stream.status.ok() || partial.bytes->size() != asset.byte_size) {
      RecordFailure(asset, stream, partial);
      return Outcome::kRetry;
    }
  }
  // Hashing a whole image takes milliseconds: not under the lock.
  const bool intact = Sha256Hex(*partial.bytes) == asset.sha256;
  std::lock_guard lock(mutex_);
  if (!intact) {
    RecordCorrupt(asset, partial);
    return Outcome::kRetry;
  }
  RecordArrival(asset, stream);
  return Outcome::kArrived;
}

void GrpcFetcher::EndStream(Job& job, const StreamResult& stream, Partial& partial) {
  job.context = nullptr;
  Source& source = sources_[stream.address];
  --source.in_flight;
  source.stats.bytes += stream.received;
  stats_.bytes += stream.received;
  if (stream.received > 0) partial.contributors.insert(stream.address);
  if (stream.first_chunk != absl::InfiniteFuture()) {
    source.stats.rtt_ms =
        Smooth(source.stats.rtt_ms, absl::ToDoubleMilliseconds(stream.first_chunk - stream.start));
  }
}

void GrpcFetcher::RecordMisfit(const AssetSpec& asset, const StreamResult& stream,
                               Partial& partial) {
  sources_[stream.address].stats.banned = true;
  partial.last_error = absl::StrCat(stream.address, " sent a chunk that does not fit the file");
  LOG(WARNING) << asset.label << ": " << partial.last_error
               << "; banned it, starting over elsewhere";
  partial.Discard();
}

void GrpcFetcher::RecordFailure(const AssetSpec& asset, const StreamResult& stream,
                                Partial& partial) {
  // An error, a deadline, or a stream that ended early: keep what arrived
  // (the next source resumes from there) and rest this one, unless it only
  // no longer holds the image (a stale holder list).
  Source& source = sources_[stream.address];
  ++source.stats.failures;
  absl::Duration rest = absl::ZeroDuration();
  if (stream.status.error_code() != grpc::StatusCode::NOT_FOUND) {
    rest = FailSource(source, stream.end);
  }
  partial.last_error = stream.status.ok()
                           ? absl::StrCat(stream.address, " ended the stream early")
                           : absl::StrCat(stream.address, ": ", stream.status.error_message());
  // A holder without the depth map is expected (a viewer whose copy failed):
  // not worth a warning each time.
  const bool absent = stream.status.error_code() == grpc::StatusCode::NOT_FOUND;
  LOG_IF(WARNING, !absent || asset.asset == v1::ASSET_IMAGE)
      << asset.label << ": " << partial.last_error << "; resuming at byte " << partial.bytes->size()
      << " elsewhere, " << stream.address << " rests " << absl::FormatDuration(rest);
}

void GrpcFetcher::RecordCorrupt(const AssetSpec& asset, Partial& partial) {
  // Only a source that sent every byte is known to be bad; bytes from
  // several are refetched from one, which then decides.
  // That source is the one contributor, which need not be this stream's: a
  // resume that found nothing left to send contributed no byte.
  if (partial.contributors.size() == 1) {
    Source& source = sources_[*partial.contributors.begin()];
    source.stats.banned = true;
    ++source.stats.corrupt;
  }
  partial.last_error = absl::StrCat("the bytes from ", absl::StrJoin(partial.contributors, ", "),
                                    " fail the manifest's SHA-256");
  LOG(WARNING) << asset.label << ": " << partial.last_error
               << (partial.contributors.size() == 1 ? "; banned it" : "")
               << ", starting over elsewhere";
  partial.Discard();
}

void GrpcFetcher::RecordArrival(const AssetSpec& asset, const StreamResult& stream) {
  const double seconds = absl::ToDoubleSeconds(stream.end - stream.start);
  if (stream.received > (64 << 10)) {
    bytes_per_second_ = Smooth(bytes_per_second_, stream.received / std::max(1e-6, seconds));
  }
  internal::RecordSourceSuccess(sources_[stream.address].health);
  if (asset.asset == v1::ASSET_IMAGE) ++stats_.arrived;
  VLOG(1) << asset.label << ": intact, " << stream.received << " bytes from " << stream.address
          << " in " << absl::FormatDuration(stream.end - stream.start);
}

absl::Status GrpcFetcher::GiveUp(const AssetSpec& asset, const Partial& partial) {
  if (asset.asset == v1::ASSET_IMAGE) {
    std::lock_guard lock(mutex_);
    ++stats_.failed;
  }
  // Not a warning: the caller gets the reason and reports it.
  VLOG(1) << asset.label << ": given up after " << options_.max_attempts << " attempts";
  return absl::UnavailableError(absl::StrFormat("%s: no intact copy after %d attempts; last: %s",
                                                asset.label, options_.max_attempts,
                                                partial.last_error));
}

FetcherStats GrpcFetcher::stats() const {
  std::lock_guard lock(mutex_);
  FetcherStats stats = stats_;
  for (const auto& [address, source] : sources_) stats.sources.push_back(source.stats);
  return stats;
}

}  // namespace ibr
