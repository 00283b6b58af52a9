#ifndef IBR_BUFFER_CACHE_SIMULATION_H_
#define IBR_BUFFER_CACHE_SIMULATION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "buffer/buffer_manager.h"
#include "scene/ranking.h"

namespace ibr {

// The trace-driven simulator of thesis §3.5 and §4.4: a viewer moves past a
// line of reference cameras (Fig. 4.3: evenly spaced, all looking
// perpendicular to the line; the viewer in the area behind it); at each step
// the buffer manager ranks, measures, requires; requests fail with a given
// probability, the rest arrive before the next step; then the view is rendered.
// Deterministic for a case (its seed).

// How the viewer moves (the `movement` column of `ibr bench cache`):
//   walk        back and forth along the line, facing it (thesis §3.5)
//   translate2d runs of steps in one of the four directions of Fig. 4.3
//   rotate      turning in place, moving along the line now and then
//   random      a random walk: a random direction of the four each step, turning a little
//   jump        dwelling near one of a few bookmarks, then jumping to another
enum class Movement { kWalk, kTranslate2d, kRotate, kRandom, kJump };
const char* MovementName(Movement movement);
const std::vector<Movement>& AllMovements();

struct SimulationScene {
  int cameras = 51;      // on the line x = 0, spacing, 2 * spacing, ...
  double spacing = 1.0;  // between neighbouring cameras, scene units
  double focus_depth = 5.0;
};

struct SimulationCase {
  std::string experiment;  // a label for the report
  Movement movement = Movement::kWalk;
  std::string policy = "pq";
  int steps = 300;
  double step_ratio = 0.5;    // viewer step / camera spacing
  int buffer_multiple = 2;    // whole buffer = multiple x texture slots
  double failure_rate = 0.0;  // probability that a request fails
  uint64_t seed = 1;
  int texture_slots = 2;  // images per rendering
  PolicyInputs tuning;    // lookahead tuning (its future and ranker are ignored)
};

struct SimulationResult {
  SimulationCase params;
  BufferStats stats;
  int64_t requests = 0;
  double rank_mean = 0;  // average order statistic of the images used, before the request
  double rank_max = 0;
  double rank_var = 0;     // population variance over the measured steps
  double ideal_share = 0;  // share of steps whose texture set was ideal before the request
  int measured_steps = 0;  // steps with something to render (all but the first)
};

// The viewpoints of a case's path, and the weight function its movement uses
// (inverse distance for walk, translate2d and jump, the viewing direction does
// not change there; angular for rotate and random).
std::vector<Viewpoint> SimulationPath(const SimulationCase& params, const SimulationScene& scene);
WeightFunction SimulationWeight(Movement movement);
std::vector<ReferencePose> SimulationReferences(const SimulationScene& scene);

// Runs one case. INVALID_ARGUMENT for an unknown policy or bad numbers.
absl::StatusOr<SimulationResult> RunSimulation(const SimulationCase& params,
                                               const SimulationScene& scene = {});

}  // namespace ibr

#endif  // IBR_BUFFER_CACHE_SIMULATION_H_
