#ifndef IBR_BENCH_SOAK_ADVERSARY_H_
#define IBR_BENCH_SOAK_ADVERSARY_H_

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>

#include "scene/manifest.h"

namespace ibr {

// `ibr bench soak --adversary`: beside the honest churn, a misbehaving swarm
// member repeats, in a loop, the attacks docs/security.md holds off, each
// against the live servers, over TLS with its own certificates (a peer's,
// "mallory", and an origin's, "evil-origin"):
//   replicate-duplicates  Replicate of every image id 2,000 times over
//   half-open-flood       200 silent TCP connections to the tracker and origin
//   fake-holder           mallory announced at an honest peer's address
//   impersonate           Announce as another peer id; Leave for the origin
//   squat-name            a forged manifest under the origin's scene name
//   fill-table            20 scenes of its own (16 may be owned)
//   key-injection         Announce for the scene id "ID:leases"
//   stream-flood          300 Fetch streams from the origin that read one chunk
//   large-request         a 15 MB Locate and a 15 MB Fetch
// Each try's answer is checked against what the defence gives; one that
// comes back otherwise is "unexpected" (the attack worked, or a defence
// answered wrongly).
struct AdversaryTargets {
  std::string tracker;  // host:port
  std::string origin;
  std::string steady_peer;    // the peer Replicate is asked of
  std::string honest_peer;    // whose address the fake holder announces
  std::filesystem::path ids;  // identity directories: mallory, evil-origin
  SceneManifest manifest;
};

// The tries of each attack, by name, and how each was answered.
class AdversaryTally {
 public:
  struct Counts {
    int64_t tries = 0;
    int64_t expected = 0;    // answered as the defence answers
    std::string unexpected;  // the last answer that was not, if any
  };
  void Add(const std::string& attack, bool as_expected, const std::string& answer);
  std::map<std::string, Counts> counts() const;
  int64_t unexpected() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, Counts> counts_;
};

// Runs the attacks one after another, again and again, until `end`.
void AdversaryLoop(const AdversaryTargets& targets, std::chrono::steady_clock::time_point end,
                   AdversaryTally& tally);

}  // namespace ibr

#endif  // IBR_BENCH_SOAK_ADVERSARY_H_
