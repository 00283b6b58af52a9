#ifndef IBR_BUFFER_BUFFER_MANAGER_H_
#define IBR_BUFFER_BUFFER_MANAGER_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "buffer/replacement_policy.h"
#include "buffer/two_level_buffer.h"
#include "common/ids.h"
#include "scene/ranking.h"

namespace ibr {

// Where the buffer manager gets images from: the fetcher, or a fake. Results
// come back through BufferManager::OnArrived / OnFailed.
class ImageSource {
 public:
  virtual ~ImageSource() = default;
  // Starts fetching an image.
  virtual void Fetch(RefIndex image) = 0;
  // Withdraws a fetch; no result needs to follow.
  virtual void CancelFetch(RefIndex image) = 0;
};

struct BufferManagerOptions {
  int texture_slots = 2;        // images one rendering uses (the ideal set's size)
  int communication_slots = 6;  // transfers and arrived images waiting
  // Images past the ideal set, next in rank, also fetched (and kept from
  // active cancel) so that the image about to become ideal is already here
  // when it does. 0 is the thesis's buffer: only ideal images are fetched.
  int prefetch = 0;
};

struct BufferStats {
  int64_t requests = 0;         // Require actions: each is one image requested
  int64_t arrivals = 0;         // complete, verified images
  int64_t active_cancels = 0;   // transfers withdrawn: no longer ideal
  int64_t passive_cancels = 0;  // transfers that failed
  int64_t removals = 0;         // images evicted by the replacement policy
  int64_t deferred = 0;         // ideal images not required for want of a slot
};

// What a viewpoint's texture set was worth, measured before requesting
// (thesis §3.4.2: after the request the ideal images would always be there).
struct ViewQuality {
  bool any = false;  // false while the texture set is empty
  // Average order statistic of the texture set, an empty slot counting as the
  // worst rank (the number of images), so every slot while `any` is false.
  double mean_rank = 0;
  bool ideal = false;  // the texture set is the ideal set (up to ties), no slot empty
};

// The buffer management of thesis ch. 4: on each viewpoint it ranks, reorganizes
// the two-level buffer so that the texture buffer holds the best images present
// (Promote/Demote), withdraws transfers that are no longer ideal (active
// Cancel), and requires the ideal images that are missing, making room with the
// replacement policy (Remove). Arrivals promote at once when they beat a
// texture image. Single-threaded; BufferService runs it on its own thread.
class BufferManager {
 public:
  BufferManager(int num_images, const BufferManagerOptions& options,
                std::unique_ptr<ReplacementPolicy> policy, ImageSource* source);

  ViewQuality OnViewpoint(const Viewpoint& view, Ranking ranking, int64_t step);
  // Partial arrival: `received` of `expected` bytes.
  void OnProgress(RefIndex image, uint64_t received, uint64_t expected);
  void OnArrived(RefIndex image, ImagePayload payload);
  void OnFailed(RefIndex image);
  // The texture set was used for a rendering (LRU and CLOCK count uses).
  void OnRendered();

  const TwoLevelBuffer& buffer() const { return buffer_; }
  const BufferStats& stats() const { return stats_; }
  const Ranking& ranking() const { return ranking_; }
  const ReplacementPolicy& policy() const { return *policy_; }
  // The texture set's quality under the current ranking.
  ViewQuality Quality() const;

 private:
  void Reorganize();

  const BufferManagerOptions options_;
  std::unique_ptr<ReplacementPolicy> policy_;
  ImageSource* source_;
  TwoLevelBuffer buffer_;
  Ranking ranking_;
  std::vector<RefIndex> ideal_;
  int64_t step_ = 0;
  BufferStats stats_;
};

}  // namespace ibr

#endif  // IBR_BUFFER_BUFFER_MANAGER_H_
