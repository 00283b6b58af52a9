#include "buffer/replacement_policy.h"

#include <algorithm>
#include <limits>
#include <map>

#include <glog/logging.h>
#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace ibr {
namespace {

constexpr int64_t kNever = std::numeric_limits<int64_t>::max();

// The candidate minimizing `key` (ties: the first).
template <typename Key>
RefIndex ArgMin(const std::vector<EvictionCandidate>& candidates, Key key) {
  CHECK(!candidates.empty());
  RefIndex best = candidates[0].image;
  auto best_key = key(best);
  for (const EvictionCandidate& c : candidates) {
    auto k = key(c.image);
    if (k < best_key) best = c.image, best_key = k;
  }
  return best;
}

// §3.3.1: the image that has been in the buffer longest leaves.
class FifoPolicy : public ReplacementPolicy {
 public:
  explicit FifoPolicy(int num_images) : inserted_(num_images, 0) {}
  std::string name() const override { return "fifo"; }
  void OnInsert(RefIndex image, int, int64_t) override { inserted_[image.value()] = ++clock_; }
  RefIndex ChooseVictim(const std::vector<EvictionCandidate>& c, const Ranking&, int64_t) override {
    return ArgMin(c, [&](RefIndex image) { return inserted_[image.value()]; });
  }

 private:
  std::vector<int64_t> inserted_;
  int64_t clock_ = 0;  // an insertion counter, so that FIFO order is exact within a step
};

// §3.3.2: the image used longest ago leaves (arrival counts as a use).
class LruPolicy : public ReplacementPolicy {
 public:
  explicit LruPolicy(int num_images) : used_(num_images, 0) {}
  std::string name() const override { return "lru"; }
  void OnInsert(RefIndex image, int, int64_t) override { used_[image.value()] = ++clock_; }
  void OnUse(RefIndex image, int64_t) override { used_[image.value()] = ++clock_; }
  RefIndex ChooseVictim(const std::vector<EvictionCandidate>& c, const Ranking&, int64_t) override {
    return ArgMin(c, [&](RefIndex image) { return used_[image.value()]; });
  }

 private:
  std::vector<int64_t> used_;
  int64_t clock_ = 0;
};

// §3.3.3: second chance. A hand sweeps the slots in circular order; a slot
// marked KEEP (set at arrival and at each use) is marked DISCARD and passed,
// the first DISCARD slot is taken. Slots that are not candidates (texture,
// transfers) are skipped, so sweeping the sorted candidate slots is the same.
class ClockPolicy : public ReplacementPolicy {
 public:
  explicit ClockPolicy(int num_images) : keep_(num_images, false) {}
  std::string name() const override { return "clock"; }
  void OnInsert(RefIndex image, int, int64_t) override { keep_[image.value()] = true; }
  void OnUse(RefIndex image, int64_t) override { keep_[image.value()] = true; }
  RefIndex ChooseVictim(const std::vector<EvictionCandidate>& candidates, const Ranking&,
                        int64_t) override {
    CHECK(!candidates.empty());
    std::vector<EvictionCandidate> by_slot = candidates;
    std::sort(by_slot.begin(), by_slot.end(),
              [](const auto& a, const auto& b) { return a.slot < b.slot; });
    size_t start = 0;
    while (start < by_slot.size() && by_slot[start].slot < hand_) ++start;
    for (size_t i = 0; i <= by_slot.size(); ++i) {  // at most one round plus one step
      const EvictionCandidate& c = by_slot[(start + i) % by_slot.size()];
      if (keep_[c.image.value()]) {
        keep_[c.image.value()] = false;
        continue;
      }
      hand_ = c.slot + 1;
      return c.image;
    }
    LOG(FATAL) << "clock found no victim in a full round";
  }

 private:
  std::vector<bool> keep_;
  int hand_ = 0;
};

// §3.3.4: the image of lowest weight for the current viewpoint leaves.
class PriorityQueuePolicy : public ReplacementPolicy {
 public:
  std::string name() const override { return "pq"; }
  RefIndex ChooseVictim(const std::vector<EvictionCandidate>& c, const Ranking& ranking,
                        int64_t) override {
    return ArgMin(c, [&](RefIndex image) { return ranking.weight(image); });
  }
};

// Belady's MIN, the offline optimum for request count: the image needed again
// farthest in the future leaves (never again: first); ties by lowest weight.
class MinPolicy : public ReplacementPolicy {
 public:
  MinPolicy(int num_images, const IdealSchedule& future) : uses_(num_images) {
    for (size_t step = 0; step < future.size(); ++step) {
      for (RefIndex image : future[step]) {
        uses_[image.value()].push_back(static_cast<int64_t>(step));
      }
    }
  }
  std::string name() const override { return "min"; }
  RefIndex ChooseVictim(const std::vector<EvictionCandidate>& c, const Ranking& ranking,
                        int64_t step) override {
    return ArgMin(c, [&](RefIndex image) {
      const auto& uses = uses_[image.value()];
      auto next = std::upper_bound(uses.begin(), uses.end(), step);
      const int64_t when = next == uses.end() ? kNever : *next;
      return std::make_pair(-when, ranking.weight(image));
    });
  }

 private:
  std::vector<std::vector<int64_t>> uses_;  // steps at which each image is ideal, ascending
};

// Ours. The thesis's policies look at one clue each (arrival order, last use,
// current weight); MIN wins by knowing when each image will be ideal next.
// This policy estimates that from two clues an online viewer has, and evicts
// the image that is farthest by the first, then least remembered by the
// second, then of lowest current weight:
//  1. Motion. The viewer's mean motion per step (measured: displacement and
//     turn) is probed along its four directions of Fig. 4.3 and both turns, 1 to
//     `lookahead_steps` steps away; an image ideal at a probe j steps away is
//     j steps away, any other one farther than all of those. This keeps an
//     image that one turn or a step back brings back even when its weight is
//     low now (PQ's mistake when the viewer turns and wanders).
//  2. Memory. A count of the steps the image was ideal, decayed per step (a
//     combined recency-frequency, as in LRFU): of the images no short motion
//     brings back, those of places the viewer has been at most, lately, are
//     kept. How fast memory fades follows the movement: a viewer that moves
//     continuously never needs an old place before a recent one, so memory
//     fades fast (`recency_decay`: this is LRU); a viewer that has jumped
//     (a step over `jump_factor` times its typical step) is likely to jump
//     back, so memory then fades slowly (`memory_decay`), for
//     `jump_memory_steps` after the last jump.
class LookaheadPolicy : public ReplacementPolicy {
 public:
  LookaheadPolicy(int num_images, const PolicyInputs& inputs)
      : ranker_(inputs.ranker),
        k_(inputs.texture_slots),
        horizon_(inputs.lookahead_steps),
        inputs_(inputs),
        memory_(num_images, 0.0),
        reach_(num_images, 0) {}
  std::string name() const override { return "lookahead"; }

  void OnViewpoint(const Viewpoint& view, const Ranking& ranking, int64_t step) override {
    if (has_view_) {
      constexpr double kRate = 0.2;  // EWMA weight of the newest step
      const double moved = (view.position - view_.position).norm();
      const double turned = std::acos(std::clamp(view.forward.dot(view_.forward), -1.0, 1.0));
      // A jump is a step much longer than the typical non-zero one; it says
      // nothing about the motion per step that the probes follow.
      const bool jump = typical_step_ > 0 && moved > inputs_.jump_factor * typical_step_;
      if (jump) {
        last_jump_ = step;
      } else {
        if (moved > 0) typical_step_ += kRate * (moved - typical_step_);
        step_length_ += kRate * (moved - step_length_);
        turn_ += kRate * (turned - turn_);
      }
    }
    view_ = view;
    has_view_ = true;
    const bool after_jump = last_jump_ >= 0 && step - last_jump_ <= inputs_.jump_memory_steps;
    const double decay = after_jump ? inputs_.memory_decay : inputs_.recency_decay;
    for (double& m : memory_) m *= decay;
    for (RefIndex image : ranking.Top(k_)) memory_[image.value()] += 1;
    probed_step_ = -1;  // probes are computed when first needed at this step
  }

  RefIndex ChooseVictim(const std::vector<EvictionCandidate>& candidates, const Ranking& ranking,
                        int64_t step) override {
    if (probed_step_ != step) Probe(step);
    return ArgMin(candidates, [&](RefIndex image) {
      return std::make_tuple(-reach_[image.value()], memory_[image.value()], ranking.weight(image));
    });
  }

 private:
  // reach_[i]: the fewest probe steps after which image i is ideal
  // (lookahead_steps + 1 when no probe makes it ideal).
  void Probe(int64_t step) {
    probed_step_ = step;
    std::fill(reach_.begin(), reach_.end(), horizon_ + 1);
    const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
    Eigen::Vector3d right = up.cross(view_.forward);
    if (right.norm() < 1e-9) right = Eigen::Vector3d::UnitX();
    right.normalize();
    const double length = std::max(step_length_, 1e-9);
    for (int j = horizon_; j >= 1; --j) {
      std::vector<Viewpoint> probes;
      for (int sign : {-1, 1}) {
        Viewpoint moved = view_;
        moved.position += sign * j * length * right;
        probes.push_back(moved);
        moved = view_;
        moved.position += sign * j * length * view_.forward;
        probes.push_back(moved);
        if (turn_ > 1e-9) {
          Viewpoint turned = view_;
          turned.forward = Eigen::AngleAxisd(sign * j * turn_, up) * view_.forward;
          probes.push_back(turned);
        }
      }
      for (const Viewpoint& probe : probes) {
        for (RefIndex image : ranker_(probe).Top(k_)) reach_[image.value()] = j;
      }
    }
  }

  Ranker ranker_;
  int k_;
  int horizon_;
  PolicyInputs inputs_;
  std::vector<double> memory_;
  std::vector<int> reach_;
  Viewpoint view_;
  bool has_view_ = false;
  double step_length_ = 0;   // mean motion per step, standing still included
  double typical_step_ = 0;  // mean length of the steps that moved
  double turn_ = 0;          // mean turn per step, radians
  int64_t last_jump_ = -1;
  int64_t probed_step_ = -1;
};

}  // namespace

const std::vector<std::string>& ReplacementPolicyNames() {
  static const std::vector<std::string> kNames = {"fifo", "lru", "clock", "pq", "lookahead", "min"};
  return kNames;
}

absl::StatusOr<std::unique_ptr<ReplacementPolicy>> MakeReplacementPolicy(
    const std::string& name, int num_images, const PolicyInputs& inputs) {
  if (name == "fifo") return std::make_unique<FifoPolicy>(num_images);
  if (name == "lru") return std::make_unique<LruPolicy>(num_images);
  if (name == "clock") return std::make_unique<ClockPolicy>(num_images);
  if (name == "pq") return std::make_unique<PriorityQueuePolicy>();
  if (name == "lookahead") {
    if (!inputs.ranker) return absl::InvalidArgumentError("policy 'lookahead' needs a ranker");
    return std::make_unique<LookaheadPolicy>(num_images, inputs);
  }
  if (name == "min") {
    if (inputs.future == nullptr) {
      return absl::InvalidArgumentError("policy 'min' is offline: it needs the future path");
    }
    return std::make_unique<MinPolicy>(num_images, *inputs.future);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown replacement policy '", name,
                   "' (known: ", absl::StrJoin(ReplacementPolicyNames(), ", "), ")"));
}

}  // namespace ibr
