#include "buffer/cache_simulation.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <glog/logging.h>

#include "common/status.h"

namespace ibr {
namespace {

constexpr Movement kMovements[] = {Movement::kWalk, Movement::kTranslate2d, Movement::kRotate,
                                   Movement::kRandom, Movement::kJump};

// The area behind the line the viewer stays in.
constexpr double kNearestZ = -0.5;
constexpr double kFarthestZ = -6.0;
constexpr double kWalkZ = -1.0;
constexpr double kMaxYaw = M_PI / 3;  // 60 degrees either side of facing the line

Eigen::Vector3d Facing(double yaw) { return Eigen::Vector3d(std::sin(yaw), 0, std::cos(yaw)); }

// Moves a coordinate by `delta`, or back by it where that would leave [lo, hi]
// (a viewer that meets the edge of the area turns around).
void Move(double& v, double delta, double lo, double hi) {
  v += (v + delta < lo || v + delta > hi) ? -delta : delta;
}

// Keeps a coordinate inside [lo, hi] by reflecting at the ends.
double Reflect(double v, double lo, double hi) {
  const double span = hi - lo;
  double t = std::fmod(v - lo, 2 * span);
  if (t < 0) t += 2 * span;
  return lo + (t <= span ? t : 2 * span - t);
}

// Records what the manager asks for; the simulation resolves it after the step.
class RecordingSource : public ImageSource {
 public:
  void Fetch(RefIndex image) override { pending_.push_back(image); }
  void CancelFetch(RefIndex image) override { std::erase(pending_, image); }
  std::vector<RefIndex> Take() { return std::exchange(pending_, {}); }

 private:
  std::vector<RefIndex> pending_;
};

}  // namespace

const char* MovementName(Movement movement) {
  switch (movement) {
    case Movement::kWalk:
      return "walk";
    case Movement::kTranslate2d:
      return "translate2d";
    case Movement::kRotate:
      return "rotate";
    case Movement::kRandom:
      return "random";
    case Movement::kJump:
      return "jump";
  }
  return "?";
}

const std::vector<Movement>& AllMovements() {
  static const std::vector<Movement> kAll(std::begin(kMovements), std::end(kMovements));
  return kAll;
}

std::vector<ReferencePose> SimulationReferences(const SimulationScene& scene) {
  std::vector<ReferencePose> references;
  for (int i = 0; i < scene.cameras; ++i) {
    references.push_back({Eigen::Vector3d(i * scene.spacing, 0, 0), Eigen::Vector3d::UnitZ()});
  }
  return references;
}

WeightFunction SimulationWeight(Movement movement) {
  return movement == Movement::kRotate || movement == Movement::kRandom ? AngularWeight
                                                                        : InverseDistanceWeight;
}

std::vector<Viewpoint> SimulationPath(const SimulationCase& params, const SimulationScene& scene) {
  std::mt19937_64 rng(params.seed);
  std::uniform_real_distribution<double> unit(0, 1);
  const double step = params.step_ratio * scene.spacing;
  const double x_max = (scene.cameras - 1) * scene.spacing;
  // Turning by `step` moves the focus point about one step along the line.
  const double yaw_step = step / scene.focus_depth;
  double x = 0, z = kWalkZ, yaw = 0;
  int direction = 0, run = 0;
  std::vector<double> bookmarks;
  for (int i = 0; i < 4; ++i) bookmarks.push_back(std::round(unit(rng) * x_max));
  int bookmark = 0, dwell = 0;
  if (params.movement == Movement::kJump) x = bookmarks[0];
  if (params.movement != Movement::kWalk) z = -2.0;

  std::vector<Viewpoint> path;
  path.reserve(static_cast<size_t>(params.steps));
  for (int t = 0; t < params.steps; ++t) {
    if (params.movement == Movement::kWalk) {
      x = Reflect(t * step, 0, x_max);  // exact multiples of the step: ties stay exact
    } else if (t > 0) {
      switch (params.movement) {
        case Movement::kTranslate2d:
          if (run == 0) {
            direction = static_cast<int>(unit(rng) * 4);
            run = 5 + static_cast<int>(unit(rng) * 26);
          }
          --run;
          Move(x, direction == 0 ? -step : direction == 1 ? step : 0, 0, x_max);
          Move(z, direction == 2 ? step : direction == 3 ? -step : 0, kFarthestZ, kNearestZ);
          break;
        case Movement::kRotate:
          if (run == 0) {
            direction = unit(rng) < 0.5 ? -1 : 1;
            run = 5 + static_cast<int>(unit(rng) * 20);
            if (unit(rng) < 0.3) Move(x, (unit(rng) < 0.5 ? -1 : 1) * 3 * scene.spacing, 0, x_max);
          }
          --run;
          yaw = Reflect(yaw + direction * yaw_step, -kMaxYaw, kMaxYaw);
          break;
        case Movement::kRandom: {
          const int d = static_cast<int>(unit(rng) * 4);
          Move(x, d == 0 ? -step : d == 1 ? step : 0, 0, x_max);
          Move(z, d == 2 ? step : d == 3 ? -step : 0, kFarthestZ, kNearestZ);
          yaw = Reflect(yaw + (unit(rng) - 0.5) * 2 * yaw_step, -kMaxYaw, kMaxYaw);
          break;
        }
        case Movement::kJump:
          if (dwell == 0) {
            bookmark = (bookmark + 1 + static_cast<int>(unit(rng) * 3)) % 4;
            x = bookmarks[bookmark];
            z = -2.0;
            dwell = 10 + static_cast<int>(unit(rng) * 31);
          } else {
            Move(x, unit(rng) < 0.5 ? -step : step, 0, x_max);
          }
          --dwell;
          break;
        case Movement::kWalk:
          break;
      }
    }
    path.push_back({Eigen::Vector3d(x, 0, z), Facing(yaw), scene.focus_depth});
  }
  return path;
}

absl::StatusOr<SimulationResult> RunSimulation(const SimulationCase& params,
                                               const SimulationScene& scene) {
  if (params.steps < 1 || params.step_ratio <= 0 || params.buffer_multiple < 2 ||
      params.failure_rate < 0 || params.failure_rate >= 1 || params.texture_slots < 1) {
    return absl::InvalidArgumentError(
        "simulation: need steps >= 1, step_ratio > 0, buffer_multiple >= 2, "
        "0 <= failure_rate < 1, texture_slots >= 1");
  }
  const std::vector<ReferencePose> references = SimulationReferences(scene);
  const WeightFunction weight = SimulationWeight(params.movement);
  const std::vector<Viewpoint> path = SimulationPath(params, scene);
  std::vector<Ranking> rankings;
  IdealSchedule future;
  for (const Viewpoint& view : path) {
    rankings.emplace_back(view, references, weight);
    future.push_back(rankings.back().Top(params.texture_slots));
  }
  PolicyInputs inputs = params.tuning;
  inputs.future = &future;
  inputs.ranker = [&](const Viewpoint& view) { return Ranking(view, references, weight); };
  inputs.texture_slots = params.texture_slots;
  IBR_ASSIGN_OR_RETURN(auto policy, MakeReplacementPolicy(params.policy, scene.cameras, inputs));
  RecordingSource source;
  BufferManagerOptions options;
  options.texture_slots = params.texture_slots;
  options.communication_slots = (params.buffer_multiple - 1) * params.texture_slots;
  BufferManager manager(scene.cameras, options, std::move(policy), &source);

  std::mt19937_64 failures(params.seed ^ 0x5DEECE66Dull);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<double> ranks;
  int ideal_steps = 0;
  for (size_t t = 0; t < path.size(); ++t) {
    const ViewQuality quality =
        manager.OnViewpoint(path[t], std::move(rankings[t]), static_cast<int64_t>(t));
    if (quality.any) {
      ranks.push_back(quality.mean_rank);
      ideal_steps += quality.ideal;
    }
    for (RefIndex image : source.Take()) {
      if (unit(failures) < params.failure_rate) {
        manager.OnFailed(image);
      } else {
        manager.OnArrived(image, nullptr);
      }
    }
    manager.OnRendered();
  }

  SimulationResult result;
  result.params = params;
  result.stats = manager.stats();
  result.requests = manager.stats().requests;
  result.measured_steps = static_cast<int>(ranks.size());
  if (!ranks.empty()) {
    double sum = 0, sum2 = 0;
    for (double r : ranks) sum += r, sum2 += r * r;
    result.rank_mean = sum / ranks.size();
    result.rank_var = std::max(0.0, sum2 / ranks.size() - result.rank_mean * result.rank_mean);
    result.rank_max = *std::max_element(ranks.begin(), ranks.end());
    result.ideal_share = static_cast<double>(ideal_steps) / ranks.size();
  }
  return result;
}

}  // namespace ibr
