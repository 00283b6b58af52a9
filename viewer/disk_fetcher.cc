#include "viewer/disk_fetcher.h"

#include <algorithm>
#include <string>
#include <utility>

#include <glog/logging.h>

#include "common/fs.h"

namespace ibr {

DiskFetcher::DiskFetcher(const Scene& scene,
                         std::function<ImagePayload(ImageId, FetchedImage)> make_payload,
                         int workers)
    : scene_(scene), make_payload_(std::move(make_payload)) {
  SourceStats disk;
  disk.peer_id = "disk";
  disk.address = scene.dir.string();
  disk.origin = true;
  stats_.sources.push_back(disk);
  for (int i = 0; i < std::max(1, workers); ++i) workers_.emplace_back([this] { Work(); });
}

DiskFetcher::~DiskFetcher() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    stats_.cancels += static_cast<int>(queue_.size());
    queue_.clear();
  }
  queued_.notify_all();
  for (std::thread& worker : workers_) worker.join();
}

void DiskFetcher::Start(RefIndex image, std::shared_ptr<FetchSink> sink) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++stats_.images;
    cancelled_.erase(image);
    queue_.push_back({image, std::move(sink)});
  }
  queued_.notify_one();
}

void DiskFetcher::Cancel(RefIndex image) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto queued = std::find_if(queue_.begin(), queue_.end(),
                                   [image](const Job& job) { return job.image == image; });
  if (queued != queue_.end()) {
    queue_.erase(queued);
  } else {
    cancelled_.insert(image);  // being read: its report is dropped
  }
  ++stats_.cancels;
}

FetcherStats DiskFetcher::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void DiskFetcher::Work() {
  for (;;) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      queued_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      ++stats_.requests;
    }
    const ReferenceImage& image = scene_.manifest.images[job.image.value()];
    FetchedImage fetched;
    absl::StatusOr<std::string> bytes = ReadFile(scene_.ImagePath(image));
    if (bytes.ok()) {
      fetched.image = std::make_shared<const std::string>(*std::move(bytes));
      if (image.depth.has_value()) {
        absl::StatusOr<std::string> depth = ReadFile(scene_.DepthPath(image));
        if (depth.ok()) {
          fetched.depth = std::make_shared<const std::string>(*std::move(depth));
        } else {
          LOG(WARNING) << depth.status().message() << "; " << image.name
                       << " is used without its depth map";
        }
      }
    } else {
      LOG(WARNING) << bytes.status().message() << "; " << image.name << " is not used";
    }
    const uint64_t size =
        (fetched.image ? fetched.image->size() : 0) + (fetched.depth ? fetched.depth->size() : 0);
    // Made outside the lock: the payload decodes the image.
    ImagePayload payload = fetched.image ? make_payload_(image.id, fetched) : ImagePayload();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (cancelled_.erase(job.image) > 0) continue;
      stats_.bytes += size;
      stats_.sources.front().bytes += size;
      ++stats_.sources.front().streams;
      if (fetched.image) {
        ++stats_.arrived;
        if (fetched.depth) ++stats_.depth_arrived;
      } else {
        ++stats_.failed;
      }
    }
    if (fetched.image) {
      job.sink->OnArrived(job.image, std::move(payload));
    } else {
      job.sink->OnFailed(job.image);
    }
  }
}

}  // namespace ibr
