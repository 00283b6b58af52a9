#include "buffer/buffer_manager.h"

#include <algorithm>

#include <glog/logging.h>

namespace ibr {

BufferManager::BufferManager(int num_images, const BufferManagerOptions& options,
                             std::unique_ptr<ReplacementPolicy> policy, ImageSource* source)
    : options_(options),
      policy_(std::move(policy)),
      source_(source),
      buffer_(num_images, options.texture_slots, options.communication_slots) {
  CHECK(policy_ != nullptr);
  CHECK(source_ != nullptr);
}

void BufferManager::Reorganize() {
  if (ranking_.size() == 0) return;
  // Fill free texture slots with the best buffered images, then swap while the
  // best buffered image beats the worst texture image.
  for (;;) {
    std::vector<RefIndex> buffered = buffer_.CommunicationImages(ImageState::kBuffered);
    if (buffered.empty()) return;
    const RefIndex best = *std::min_element(
        buffered.begin(), buffered.end(),
        [&](RefIndex a, RefIndex b) { return ranking_.rank(a) < ranking_.rank(b); });
    if (buffer_.FreeTextureSlots() > 0) {
      CHECK(buffer_.Promote(best).ok());
      continue;
    }
    std::vector<RefIndex> texture = buffer_.TextureImages();
    const RefIndex worst = *std::max_element(
        texture.begin(), texture.end(),
        [&](RefIndex a, RefIndex b) { return ranking_.rank(a) < ranking_.rank(b); });
    if (ranking_.rank(best) >= ranking_.rank(worst)) return;
    CHECK(buffer_.Swap(best, worst).ok());
  }
}

ViewQuality BufferManager::Quality() const {
  ViewQuality quality;
  const std::vector<RefIndex> texture = buffer_.TextureImages();
  quality.any = !texture.empty();
  // Missing texture images count as the worst rank. A set with a missing
  // image is not ideal even where the worst rank is an ideal one (as few
  // images as slots).
  const bool full = static_cast<int>(texture.size()) == options_.texture_slots;
  std::vector<int> ranks;
  for (RefIndex image : texture) ranks.push_back(ranking_.rank(image));
  while (static_cast<int>(ranks.size()) < options_.texture_slots) ranks.push_back(ranking_.size());
  double sum = 0;
  for (int r : ranks) sum += r;
  quality.mean_rank = sum / static_cast<double>(ranks.size());
  std::vector<int> ideal_ranks;
  for (RefIndex image : ideal_) ideal_ranks.push_back(ranking_.rank(image));
  std::sort(ranks.begin(), ranks.end());
  std::sort(ideal_ranks.begin(), ideal_ranks.end());
  quality.ideal = full && ranks == ideal_ranks;
  return quality;
}

ViewQuality BufferManager::OnViewpoint(const Viewpoint& view, Ranking ranking, int64_t step) {
  CHECK_EQ(ranking.size(), buffer_.num_images());
  ranking_ = std::move(ranking);
  step_ = step;
  ideal_ = ranking_.Top(options_.texture_slots);
  policy_->OnViewpoint(view, ranking_, step);
  Reorganize();
  const ViewQuality quality = Quality();

  // Withdraw transfers that are no longer wanted (ideal, or next in rank when
  // prefetching).
  const std::vector<RefIndex> wanted = ranking_.Top(options_.texture_slots + options_.prefetch);
  auto is_wanted = [&](RefIndex image) {
    return std::find(wanted.begin(), wanted.end(), image) != wanted.end();
  };
  for (RefIndex image : buffer_.CommunicationImages(ImageState::kTransmission)) {
    if (is_wanted(image)) continue;
    CHECK(buffer_.Cancel(image).ok());
    source_->CancelFetch(image);
    policy_->OnRemove(image);
    ++stats_.active_cancels;
  }
  // Require the wanted images that are not here, ideal ones first, making
  // room if needed (never by evicting a wanted image).
  for (size_t i = 0; i < wanted.size(); ++i) {
    const RefIndex image = wanted[i];
    const bool ideal = static_cast<int>(i) < options_.texture_slots;
    if (buffer_.state(image) != ImageState::kRemote) continue;
    if (buffer_.FreeCommunicationSlots() == 0) {
      std::vector<EvictionCandidate> candidates;
      for (RefIndex c : buffer_.CommunicationImages(ImageState::kBuffered)) {
        if (ideal || !is_wanted(c)) candidates.push_back({c, buffer_.slot(c)});
      }
      if (candidates.empty()) {
        if (ideal) ++stats_.deferred;  // every communication slot is a transfer in progress
        continue;
      }
      const RefIndex victim = policy_->ChooseVictim(candidates, ranking_, step);
      CHECK(buffer_.Remove(victim).ok());
      policy_->OnRemove(victim);
      ++stats_.removals;
    }
    CHECK(buffer_.Require(image).ok());
    ++stats_.requests;
    source_->Fetch(image);
  }
  return quality;
}

void BufferManager::OnProgress(RefIndex image, uint64_t received, uint64_t expected) {
  if (buffer_.state(image) != ImageState::kTransmission || received >= expected) return;
  if (!buffer_.Arrive(image, received, expected).ok()) {
    VLOG(1) << "ignoring inconsistent progress for image " << image;
  }
}

void BufferManager::OnArrived(RefIndex image, ImagePayload payload) {
  // A result for a transfer already withdrawn is dropped.
  if (buffer_.state(image) != ImageState::kTransmission) return;
  const uint64_t size = std::max<uint64_t>(buffer_.expected(image), 1);
  CHECK(buffer_.Arrive(image, size, size, std::move(payload)).ok());
  ++stats_.arrivals;
  policy_->OnInsert(image, buffer_.slot(image), step_);
  Reorganize();
}

void BufferManager::OnFailed(RefIndex image) {
  if (buffer_.state(image) != ImageState::kTransmission) return;
  CHECK(buffer_.Cancel(image).ok());
  policy_->OnRemove(image);
  ++stats_.passive_cancels;
}

void BufferManager::OnRendered() {
  for (RefIndex image : buffer_.TextureImages()) policy_->OnUse(image, step_);
}

}  // namespace ibr
