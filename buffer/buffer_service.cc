#include "buffer/buffer_service.h"

#include <algorithm>

#include <glog/logging.h>

#include "absl/strings/str_format.h"
#include "common/status.h"

namespace ibr {

// The manager's ImageSource: hands fetches to the Fetcher and remembers what
// is in flight, so that stopping can cancel it.
class BufferService::SourceAdapter : public ImageSource {
 public:
  SourceAdapter(Fetcher* fetcher, std::shared_ptr<FetchSink> sink)
      : fetcher_(fetcher), sink_(std::move(sink)) {}
  void Fetch(RefIndex image) override {
    in_flight_.push_back(image);
    fetcher_->Start(image, sink_);
  }
  void CancelFetch(RefIndex image) override {
    std::erase(in_flight_, image);
    fetcher_->Cancel(image);
  }
  void Done(RefIndex image) { std::erase(in_flight_, image); }
  void CancelAll() {
    for (RefIndex image : std::exchange(in_flight_, {})) fetcher_->Cancel(image);
  }

 private:
  Fetcher* fetcher_;
  std::shared_ptr<FetchSink> sink_;
  std::vector<RefIndex> in_flight_;
};

absl::StatusOr<std::unique_ptr<BufferService>> BufferService::Create(BufferServiceOptions options,
                                                                     Fetcher* fetcher) {
  if (options.references.empty()) {
    return absl::InvalidArgumentError("buffer service: no reference images");
  }
  if (options.buffer.texture_slots < 1 || options.buffer.communication_slots < 1) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "buffer service: need at least one texture and one communication slot, got %d and %d",
        options.buffer.texture_slots, options.buffer.communication_slots));
  }
  const int n = static_cast<int>(options.references.size());
  PolicyInputs inputs;
  inputs.texture_slots = options.buffer.texture_slots;
  inputs.ranker = [references = options.references, weight = options.weight](const Viewpoint& v) {
    return Ranking(v, references, weight);
  };
  IBR_ASSIGN_OR_RETURN(auto policy, MakeReplacementPolicy(options.policy, n, inputs));
  return std::unique_ptr<BufferService>(
      new BufferService(std::move(options), fetcher, std::move(policy)));
}

BufferService::BufferService(BufferServiceOptions options, Fetcher* fetcher,
                             std::unique_ptr<ReplacementPolicy> policy)
    : options_(std::move(options)),
      inbox_(std::make_shared<Inbox>()),
      source_(std::make_unique<SourceAdapter>(fetcher, inbox_)),
      manager_(std::make_unique<BufferManager>(static_cast<int>(options_.references.size()),
                                               options_.buffer, std::move(policy), source_.get())),
      texture_(std::make_shared<TextureSet>()),
      thread_(&BufferService::Run, this) {}

BufferService::~BufferService() {
  {
    std::lock_guard lock(inbox_->mutex);
    inbox_->closed = true;
  }
  inbox_->wake.notify_all();
  thread_.join();
  source_->CancelAll();
}

void BufferService::Inbox::Post(Event event) {
  {
    std::lock_guard lock(mutex);
    if (closed) return;
    events.push_back(std::move(event));
  }
  wake.notify_one();
}

void BufferService::Inbox::OnProgress(RefIndex image, uint64_t received, uint64_t expected) {
  Post({Event::kProgress, image, received, expected, {}});
}
void BufferService::Inbox::OnArrived(RefIndex image, ImagePayload payload) {
  Post({Event::kArrived, image, 0, 0, std::move(payload)});
}
void BufferService::Inbox::OnFailed(RefIndex image) { Post({Event::kFailed, image, 0, 0, {}}); }

void BufferService::SetViewpoint(const Viewpoint& view) {
  {
    std::lock_guard lock(inbox_->mutex);
    inbox_->pending_view = view;
  }
  inbox_->wake.notify_one();
}

void BufferService::Rendered() { inbox_->Post({Event::kRendered, RefIndex::Invalid(), 0, 0, {}}); }

std::shared_ptr<const TextureSet> BufferService::Texture() const {
  std::lock_guard lock(texture_mutex_);
  return texture_;
}

void BufferService::WaitIdle() {
  Inbox& in = *inbox_;
  std::unique_lock lock(in.mutex);
  in.idle.wait(lock, [&] { return in.events.empty() && !in.pending_view && !in.busy; });
}

BufferStats BufferService::stats() const {
  std::lock_guard lock(inbox_->mutex);
  return inbox_->stats;
}

void BufferService::Publish() {
  const TwoLevelBuffer& buffer = manager_->buffer();
  auto set = std::make_shared<TextureSet>();
  set->images = buffer.TextureImages();
  for (RefIndex image : set->images) set->payloads.push_back(buffer.payload(image));
  if (manager_->ranking().size() > 0) {
    const ViewQuality quality = manager_->Quality();
    set->mean_rank = quality.mean_rank;
    set->ideal = quality.ideal;
  }
  // Only this thread writes texture_, so reading it here needs no lock.
  if (texture_->images == set->images && texture_->mean_rank == set->mean_rank &&
      texture_->ideal == set->ideal) {
    return;
  }
  set->version = texture_->version + 1;
  std::lock_guard lock(texture_mutex_);
  texture_ = std::move(set);
}

void BufferService::Run() {
  Inbox& in = *inbox_;
  std::unique_lock lock(in.mutex);
  for (;;) {
    in.wake.wait(lock, [&] { return in.closed || !in.events.empty() || in.pending_view; });
    if (in.closed) return;
    std::deque<Event> events = std::exchange(in.events, {});
    std::optional<Viewpoint> view = std::exchange(in.pending_view, std::nullopt);
    in.busy = true;
    lock.unlock();

    // Arrivals first, so that the new viewpoint sees them.
    for (Event& e : events) {
      switch (e.kind) {
        case Event::kProgress:
          manager_->OnProgress(e.image, e.received, e.expected);
          break;
        case Event::kArrived:
          source_->Done(e.image);
          manager_->OnArrived(e.image, std::move(e.payload));
          break;
        case Event::kFailed:
          source_->Done(e.image);
          manager_->OnFailed(e.image);
          break;
        case Event::kRendered:
          manager_->OnRendered();
          break;
      }
    }
    if (view) {
      manager_->OnViewpoint(*view, Ranking(*view, options_.references, options_.weight), step_++);
    }
    Publish();

    lock.lock();
    in.stats = manager_->stats();
    in.busy = false;
    if (in.events.empty() && !in.pending_view) in.idle.notify_all();
  }
}

}  // namespace ibr
