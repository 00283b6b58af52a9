#ifndef IBR_BUFFER_BUFFER_SERVICE_H_
#define IBR_BUFFER_BUFFER_SERVICE_H_

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "buffer/buffer_manager.h"
#include "common/ids.h"
#include "scene/ranking.h"

namespace ibr {

// Where a Fetcher reports to, from any thread.
class FetchSink {
 public:
  virtual ~FetchSink() = default;
  virtual void OnProgress(RefIndex image, uint64_t received, uint64_t expected) = 0;
  virtual void OnArrived(RefIndex image, ImagePayload payload) = 0;
  virtual void OnFailed(RefIndex image) = 0;
};

// Moves images over the network (the gRPC fetcher, or a test fake). Images are
// named by their index in the scene manifest. Called from the buffer service's
// thread only; reports come back on any thread.
class Fetcher {
 public:
  virtual ~Fetcher() = default;
  // Starts fetching; results go to `sink`, possibly before Start returns. The
  // fetcher keeps the sink as long as it may report: a sink outlives the
  // service that made it and drops reports once that service is gone.
  virtual void Start(RefIndex image, std::shared_ptr<FetchSink> sink) = 0;
  // Withdraws a fetch and returns promptly; a report that still comes is ignored.
  virtual void Cancel(RefIndex image) = 0;
};

// What the render thread reads: an immutable snapshot of the texture buffer.
struct TextureSet {
  int64_t version = 0;                 // grows with every change
  std::vector<RefIndex> images;        // by texture slot
  std::vector<ImagePayload> payloads;  // the images' payloads, same order
  double mean_rank = 0;                // under the latest ranking; empty slots count worst
  bool ideal = false;                  // the ideal set, up to ties
};

struct BufferServiceOptions {
  BufferManagerOptions buffer;
  std::string policy = "lookahead";
  std::vector<ReferencePose> references;  // one per image, by index
  WeightFunction weight = InverseDistanceWeight;
};

// The three parallel sub-tasks of thesis §4.3.1: rendering (any thread, reads
// Texture()), buffer management (this service's own thread, which owns the
// BufferManager: every call from outside is posted to it as an event, as
// libtorrent posts to its session thread) and fetching (the Fetcher's
// threads). Texture() takes one pointer copy under a mutex that is never held
// while waiting on anything, so rendering never waits on the network.
class BufferService {
 public:
  static absl::StatusOr<std::unique_ptr<BufferService>> Create(BufferServiceOptions options,
                                                               Fetcher* fetcher);
  ~BufferService();  // stops the thread and cancels what is in flight

  // A new viewpoint. Only the latest one not yet handled counts (they coalesce).
  void SetViewpoint(const Viewpoint& view);
  // The current texture set; never blocks on fetching.
  std::shared_ptr<const TextureSet> Texture() const;
  // The render thread used the texture set for a frame (LRU, CLOCK).
  void Rendered();
  // Blocks until every event posted so far has been handled.
  void WaitIdle();
  BufferStats stats() const;

 private:
  struct Event {
    enum Kind { kProgress, kArrived, kFailed, kRendered } kind;
    RefIndex image;  // invalid for kRendered
    uint64_t received = 0, expected = 0;
    ImagePayload payload;
  };
  // The events waiting for the service thread. Fetchers hold it by shared_ptr
  // (it is their FetchSink), so it outlives the service; once closed it drops
  // what is posted.
  struct Inbox : FetchSink {
    void Post(Event event);
    void OnProgress(RefIndex image, uint64_t received, uint64_t expected) override;
    void OnArrived(RefIndex image, ImagePayload payload) override;
    void OnFailed(RefIndex image) override;

    std::mutex mutex;  // guards the fields below
    std::condition_variable wake;
    std::condition_variable idle;
    std::deque<Event> events;
    std::optional<Viewpoint> pending_view;
    bool busy = false;
    bool closed = false;
    BufferStats stats;
  };
  class SourceAdapter;

  BufferService(BufferServiceOptions options, Fetcher* fetcher,
                std::unique_ptr<ReplacementPolicy> policy);
  void Run();
  void Publish();

  const BufferServiceOptions options_;
  const std::shared_ptr<Inbox> inbox_;
  std::unique_ptr<SourceAdapter> source_;
  std::unique_ptr<BufferManager> manager_;  // touched on thread_ only

  int64_t step_ = 0;  // service thread only

  mutable std::mutex texture_mutex_;  // guards texture_ only: one pointer copy
  std::shared_ptr<const TextureSet> texture_;

  std::thread thread_;  // last: starts after everything above exists
};

}  // namespace ibr

#endif  // IBR_BUFFER_BUFFER_SERVICE_H_
