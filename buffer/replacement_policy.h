#ifndef IBR_BUFFER_REPLACEMENT_POLICY_H_
#define IBR_BUFFER_REPLACEMENT_POLICY_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/ids.h"
#include "scene/ranking.h"

namespace ibr {

// A fully arrived image in the communication buffer, which may be removed.
struct EvictionCandidate {
  RefIndex image;
  int slot;  // its buffer slot, stable while it stays in the buffer
};

// Chooses which image leaves when the communication buffer is full and an
// ideal image must come in (thesis §3.3). Told what happens to the buffer, it
// keeps whatever bookkeeping it needs. Steps are the viewer's step counter.
class ReplacementPolicy {
 public:
  virtual ~ReplacementPolicy() = default;
  virtual std::string name() const = 0;

  // A new viewpoint, with its ranking of all images (called every step, before
  // any other call of that step).
  virtual void OnViewpoint(const Viewpoint& /*view*/, const Ranking& /*ranking*/,
                           int64_t /*step*/) {}
  // An image arrived into `slot`.
  virtual void OnInsert(RefIndex /*image*/, int /*slot*/, int64_t /*step*/) {}
  // An image was used for a rendering.
  virtual void OnUse(RefIndex /*image*/, int64_t /*step*/) {}
  // An image left the buffer.
  virtual void OnRemove(RefIndex /*image*/) {}

  // One of `candidates` (never empty) to remove.
  virtual RefIndex ChooseVictim(const std::vector<EvictionCandidate>& candidates,
                                const Ranking& ranking, int64_t step) = 0;
};

// The future, for the offline MIN policy: the images that are ideal at each step.
using IdealSchedule = std::vector<std::vector<RefIndex>>;

// Ranks all images for any viewpoint (the lookahead policy probes around the
// current one).
using Ranker = std::function<Ranking(const Viewpoint&)>;

// What a policy may be built with, besides its name.
struct PolicyInputs {
  const IdealSchedule* future = nullptr;  // MIN only: the whole path's ideal sets
  Ranker ranker;                          // lookahead only
  int texture_slots = 2;                  // size of an ideal set
  // Lookahead tuning (see LookaheadPolicy in replacement_policy.cc).
  int lookahead_steps = 4;      // probes reach this many steps of motion away
  double recency_decay = 0.5;   // per step, of an image's count of ideal steps
  double memory_decay = 0.998;  // the same, within jump_memory_steps of a jump
  double jump_factor = 5.0;     // a step this many typical steps long is a jump
  int64_t jump_memory_steps = 500;
};

// FIFO, LRU, CLOCK, PQ (thesis §3.3), MIN (Belady's offline optimum: remove the
// image needed again farthest in the future; needs `future`) and "lookahead",
// ours (needs `ranker`; see replacement_policy.cc). Names: fifo, lru, clock,
// pq, lookahead, min. INVALID_ARGUMENT for an unknown name or a missing input.
absl::StatusOr<std::unique_ptr<ReplacementPolicy>> MakeReplacementPolicy(
    const std::string& name, int num_images, const PolicyInputs& inputs = {});

// All policy names, the online ones first.
const std::vector<std::string>& ReplacementPolicyNames();

}  // namespace ibr

#endif  // IBR_BUFFER_REPLACEMENT_POLICY_H_
