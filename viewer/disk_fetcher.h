#ifndef IBR_VIEWER_DISK_FETCHER_H_
#define IBR_VIEWER_DISK_FETCHER_H_

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "buffer/buffer_service.h"
#include "peer/grpc_fetcher.h"
#include "scene/scene.h"

namespace ibr {

// A local viewer's Fetcher (`ibr view --scene DIR`): the references come from
// the scene's directory rather than a swarm, each image with its depth map
// where the manifest lists one, read on worker threads and turned into a
// payload there (`make_payload`, as the gRPC fetcher's), so that the buffer
// manager and the renderer run as they do in a swarm. The bytes are not
// checked here: the payload maker checks them against the manifest, as it does
// what a peer sends. An unreadable image fails its fetch; an unreadable depth
// map leaves its image alone. Its one source in the stats is "disk".
class DiskFetcher : public Fetcher {
 public:
  // `scene` must outlive the fetcher.
  DiskFetcher(const Scene& scene, std::function<ImagePayload(ImageId, FetchedImage)> make_payload,
              int workers = 2);
  ~DiskFetcher() override;  // drops what is queued and joins the workers

  void Start(RefIndex image, std::shared_ptr<FetchSink> sink) override;
  void Cancel(RefIndex image) override;

  FetcherStats stats() const;

 private:
  struct Job {
    RefIndex image;
    std::shared_ptr<FetchSink> sink;
  };
  void Work();

  const Scene& scene_;
  const std::function<ImagePayload(ImageId, FetchedImage)> make_payload_;
  mutable std::mutex mutex_;  // guards the fields below
  std::condition_variable queued_;
  std::deque<Job> queue_;
  std::set<RefIndex> cancelled_;  // of the jobs being read: their reports are dropped
  FetcherStats stats_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace ibr

#endif  // IBR_VIEWER_DISK_FETCHER_H_
