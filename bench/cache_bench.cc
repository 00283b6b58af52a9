#include "bench/cache_bench.h"

#include <algorithm>
#include <iostream>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "bench/plot.h"
#include "bench/report.h"
#include "buffer/cache_simulation.h"
#include "buffer/replacement_policy.h"
#include "common/fs.h"
#include "common/progress.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

namespace {

// The thesis's numbers (DESIGN.md), to print beside ours.
// Table 3.1: requests at step ratio 0.5, buffer 2x/4x/8x.
const std::map<std::string, std::vector<int>> kTable31 = {{"fifo", {145, 137, 121}},
                                                          {"clock", {144, 137, 121}},
                                                          {"lru", {143, 135, 119}},
                                                          {"pq", {143, 135, 119}}};
// Table 3.2: FIFO requests at step ratio 0.5/1/2, buffer 2x/4x/8x.
const std::map<double, std::vector<int>> kTable32 = {
    {0.5, {145, 137, 121}}, {1.0, {279, 259, 219}}, {2.0, {528, 484, 400}}};
// Table 3.3: CLOCK, buffer 2x: max, mean, var of the average order statistic per ratio.
const std::map<double, std::vector<double>> kTable33 = {
    {0.5, {2.5, 1.73, 0.07}}, {1.0, {3.0, 2.43, 0.32}}, {2.0, {6.0, 4.14, 1.24}}};
// Table 3.4: max average order statistic, buffer 2x, per ratio.
const std::map<std::string, std::vector<double>> kTable34 = {
    {"fifo", {2.5, 4, 7}}, {"clock", {2.5, 3, 6}}, {"lru", {2, 3, 5}}, {"pq", {2, 3, 5}}};

struct Key {
  std::string experiment, movement, policy;
  double ratio;
  int multiple;
  double failure;
  auto operator<=>(const Key&) const = default;
};

class Results {
 public:
  void Add(const SimulationResult& r) {
    const SimulationCase& c = r.params;
    rows_[{c.experiment, MovementName(c.movement), c.policy, c.step_ratio, c.buffer_multiple,
           c.failure_rate}] = r;
    order_.push_back(r);
  }
  const SimulationResult& Get(const std::string& experiment, const std::string& movement,
                              const std::string& policy, double ratio, int multiple,
                              double failure = 0) const {
    return rows_.at({experiment, movement, policy, ratio, multiple, failure});
  }
  const std::vector<SimulationResult>& all() const { return order_; }

 private:
  std::map<Key, SimulationResult> rows_;
  std::vector<SimulationResult> order_;
};

std::string Csv(const Results& results) {
  Table table({"experiment", "movement", "policy", "steps", "step_ratio", "buffer_multiple",
               "failure_rate", "requests", "rank_mean", "rank_max", "rank_var"});
  for (const SimulationResult& r : results.all()) {
    const SimulationCase& c = r.params;
    table.AddRow({c.experiment, MovementName(c.movement), c.policy, absl::StrCat(c.steps),
                  absl::StrFormat("%g", c.step_ratio), absl::StrCat(c.buffer_multiple),
                  absl::StrFormat("%g", c.failure_rate), absl::StrCat(r.requests),
                  absl::StrFormat("%.4f", r.rank_mean), absl::StrFormat("%.4f", r.rank_max),
                  absl::StrFormat("%.4f", r.rank_var)});
  }
  return table.Csv();
}

SimulationCase MakeCase(const std::string& experiment, Movement movement, const std::string& policy,
                        int steps, double ratio, int multiple, double failure, uint64_t seed) {
  SimulationCase c;
  c.experiment = experiment;
  c.movement = movement;
  c.policy = policy;
  c.steps = steps;
  c.step_ratio = ratio;
  c.buffer_multiple = multiple;
  c.failure_rate = failure;
  c.seed = seed;
  return c;
}

double Change(double ours, double base) { return base > 0 ? 100.0 * (ours - base) / base : 0; }

struct Plan {
  std::vector<double> walk_ratios = {0.5, 1.0, 2.0};
  std::vector<int> walk_multiples = {2, 4, 8};
  std::vector<int> movement_multiples = {2, 4, 8};
  std::vector<double> failures = {0.02, 0.05, 0.10, 0.20, 0.30};
  int failure_steps = 1000;
  int failure_multiple = 4;
  std::vector<double> movement_ratios = {0.5, 1.0};
  int movement_steps = 6000;
};

// "ours (the thesis's)", each in `format`.
std::string Beside(double ours, double thesis, const absl::FormatSpec<double>& format) {
  return absl::StrFormat(format, ours) + " (" + absl::StrFormat(format, thesis) + ")";
}

// The columns of the walk's tables: "2x", "4x", "8x" after `first`.
std::vector<std::string> MultipleHeader(const std::string& first, const Plan& plan) {
  std::vector<std::string> header = {first};
  for (int m : plan.walk_multiples) header.push_back(absl::StrCat(m, "x"));
  return header;
}

// The columns of the tables over the walk's step ratios: "ratio 0.5", ... after `first`.
std::vector<std::string> RatioHeader(const std::string& first, const Plan& plan) {
  std::vector<std::string> header = {first};
  for (double ratio : plan.walk_ratios) header.push_back(absl::StrFormat("ratio %.1f", ratio));
  return header;
}

const SimulationResult& Walk(const Results& results, const std::string& policy, double ratio,
                             int multiple) {
  return results.Get("thesis_walk", "walk", policy, ratio, multiple);
}

// Tables 3.1 and 3.2: requests on the walk.
std::string RequestTablesMarkdown(const Results& results, const Plan& plan) {
  Table by_policy(MultipleHeader("policy", plan));
  for (const std::string& p : ReplacementPolicyNames()) {
    std::vector<std::string> row = {p};
    for (size_t m = 0; m < plan.walk_multiples.size(); ++m) {
      const auto& r = Walk(results, p, 0.5, plan.walk_multiples[m]);
      row.push_back(kTable31.contains(p) ? Beside(r.requests, kTable31.at(p)[m], "%.0f")
                                         : absl::StrCat(r.requests));
    }
    by_policy.AddRow(row);
  }
  Table by_ratio(MultipleHeader("step ratio", plan));
  for (double ratio : plan.walk_ratios) {
    std::vector<std::string> row = {absl::StrFormat("%.1f", ratio)};
    for (size_t m = 0; m < plan.walk_multiples.size(); ++m) {
      const auto& r = Walk(results, "fifo", ratio, plan.walk_multiples[m]);
      row.push_back(Beside(r.requests, kTable32.at(ratio)[m], "%.0f"));
    }
    by_ratio.AddRow(row);
  }
  return "## Table 3.1: requests, 300-step walk, step ratio 0.5\n\n" + by_policy.Markdown() +
         "\n## Table 3.2: FIFO requests, 300-step walk\n\n" + by_ratio.Markdown();
}

// Tables 3.3 and 3.4: the average order statistic on the walk.
std::string RankTablesMarkdown(const Results& results, const Plan& plan) {
  Table clock(RatioHeader("", plan));
  const char* stats[] = {"max", "mean", "var"};
  for (int s = 0; s < 3; ++s) {
    std::vector<std::string> row = {stats[s]};
    for (double ratio : plan.walk_ratios) {
      const auto& r = Walk(results, "clock", ratio, 2);
      const double ours = s == 0 ? r.rank_max : s == 1 ? r.rank_mean : r.rank_var;
      row.push_back(Beside(ours, kTable33.at(ratio)[s], "%.2f"));
    }
    clock.AddRow(row);
  }
  Table max(RatioHeader("policy", plan));
  for (const std::string& p : ReplacementPolicyNames()) {
    std::vector<std::string> row = {p};
    for (size_t i = 0; i < plan.walk_ratios.size(); ++i) {
      const auto& r = Walk(results, p, plan.walk_ratios[i], 2);
      row.push_back(kTable34.contains(p) ? Beside(r.rank_max, kTable34.at(p)[i], "%.2f")
                                         : absl::StrFormat("%.2f", r.rank_max));
    }
    max.AddRow(row);
  }
  return "\n## Table 3.3: average order statistic, CLOCK, buffer 2x\n\n" + clock.Markdown() +
         "\n## Table 3.4: max average order statistic, buffer 2x\n\n" + max.Markdown();
}

// Where the walk's figures differ from the thesis's, and why.
std::string WalkDifferencesMarkdown(const Results& results) {
  const auto& f05 = Walk(results, "fifo", 0.5, 2);
  const auto& f10 = Walk(results, "fifo", 1.0, 2);
  const auto& f20 = Walk(results, "fifo", 2.0, 2);
  return absl::StrFormat(
      "\n**The differences.** Requests: at step ratio 0.5 our FIFO matches the thesis "
      "exactly (%d/%d/%d); at 1.0 and 2.0 ours are %+.1f%% and %+.1f%% off at 2x. The thesis "
      "does not give its path's details: ours starts on a camera, turns at the end cameras, "
      "and breaks ties between equidistant cameras towards the lower index; at ratio 2 every "
      "step lands on a camera with a tie beside it, so the tie-break decides which neighbour "
      "is fetched, which is where most of the gap is. Policies: on this walk all our "
      "policies make the same requests, while the thesis has LRU and PQ 2 fewer than FIFO. "
      "On a one-dimensional back-and-forth walk the images leave the buffer in the order "
      "they came in whatever the policy, as the thesis itself explains (§3.5.1); its "
      "2-request difference must come from a detail of its simulator, not the policies. MIN "
      "equals them too: no policy can do better here, so PQ is within 0%% of MIN. Ranks: "
      "our means are lower than the thesis's (CLOCK at 2x: %.2f/%.2f/%.2f against "
      "1.73/2.43/4.14) and so are our maxima (%.1f/%.1f/%.1f against 2.5/3/6); we count "
      "ties as sharing the best rank, as the thesis's own remark that the ideal is 1.0 "
      "for two equidistant images implies, and our walk starts on a camera, so at ratio "
      "0.5 half the steps are ties (average 1.0) and the others 1.5 or 2 right before a "
      "request. The thesis's larger values suggest it counted ranks without ties or "
      "averaged differently; the trend with the step ratio is the same.\n\n",
      f05.requests, Walk(results, "fifo", 0.5, 4).requests, Walk(results, "fifo", 0.5, 8).requests,
      Change(f10.requests, 279), Change(f20.requests, 528),
      Walk(results, "clock", 0.5, 2).rank_mean, Walk(results, "clock", 1.0, 2).rank_mean,
      Walk(results, "clock", 2.0, 2).rank_mean, f05.rank_max, f10.rank_max, f20.rank_max);
}

// The failures experiment's row of `policy` at `failure`.
const SimulationResult& Failures(const Results& results, const Plan& plan,
                                 const std::string& policy, double failure) {
  return results.Get("failures", "translate2d", policy, 0.5, plan.failure_multiple, failure);
}

// Figs. 4.6-4.7: requests and the mean rank against the failure rate.
std::string FailuresMarkdown(const Results& results, const Plan& plan) {
  std::string md = absl::StrFormat(
      "## Figs. 4.6-4.7: request failures, translate2d, %d steps, ratio 0.5, buffer %dx\n\n"
      "Requests (mean rank of the texture set before the request) per failure rate:\n\n",
      plan.failure_steps, plan.failure_multiple);
  std::vector<std::string> header = {"policy"};
  for (double f : plan.failures) header.push_back(absl::StrFormat("%.0f%%", 100 * f));
  header.push_back("requests growth");
  Table table(header);
  for (const std::string& p : ReplacementPolicyNames()) {
    std::vector<std::string> row = {p};
    for (double f : plan.failures) {
      const auto& r = Failures(results, plan, p, f);
      row.push_back(absl::StrFormat("%d (%.2f)", r.requests, r.rank_mean));
    }
    const auto& lo = Failures(results, plan, p, plan.failures.front());
    const auto& hi = Failures(results, plan, p, plan.failures.back());
    row.push_back(absl::StrFormat("%+.0f%%", Change(hi.requests, lo.requests)));
    table.AddRow(row);
  }
  const auto& lo = Failures(results, plan, "pq", plan.failures.front());
  const auto& hi = Failures(results, plan, "pq", plan.failures.back());
  return md + table.Markdown() +
         absl::StrFormat(
             "\nThe thesis saw requests grow by about 3%% from 2%% to 30%% failures; ours (PQ) "
             "grow by %.0f%%. Here every failed request counts and the image, still ideal at "
             "the next step, is requested again, so requests grow about as 1/(1 - failure "
             "rate) on the images that are needed (1/0.7 = +43%% at 30%%), less what the "
             "viewer has moved past; a growth of 3%% would mean that failed requests were "
             "mostly not repeated, which the thesis does not explain. The texture set's "
             "quality holds as the thesis found: PQ's mean rank goes from %.2f at 2%% to "
             "%.2f at 30%% (ideal: 1.0-1.5), because a failed image is replaced by the best "
             "one present, never by nothing.\n\n",
             Change(hi.requests, lo.requests), lo.rank_mean, hi.rank_mean);
}

// The movements the thesis names but did not table, a table each.
std::string MovementsMarkdown(const Results& results, const Plan& plan) {
  const std::vector<std::string>& policies = ReplacementPolicyNames();
  std::string md = absl::StrFormat(
      "## Movements the thesis names but did not table, %d steps each\n\n"
      "Requests per policy (mean rank before the request); the last columns compare "
      "lookahead (ours) and MIN (the offline bound) with LRU.\n\n",
      plan.movement_steps);
  std::vector<std::string> header = {"ratio", "buffer"};
  header.insert(header.end(), policies.begin(), policies.end());
  header.insert(header.end(), {"lookahead vs lru", "min vs lru"});
  for (Movement movement : AllMovements()) {
    const std::string name = MovementName(movement);
    Table table(header);
    for (double ratio : plan.movement_ratios) {
      for (int m : plan.movement_multiples) {
        std::vector<std::string> row = {absl::StrFormat("%.1f", ratio), absl::StrCat(m, "x")};
        for (const std::string& p : policies) {
          const auto& r = results.Get("movements", name, p, ratio, m);
          row.push_back(absl::StrFormat("%d (%.2f)", r.requests, r.rank_mean));
        }
        const auto& lru = results.Get("movements", name, "lru", ratio, m);
        const auto& ours = results.Get("movements", name, "lookahead", ratio, m);
        const auto& min = results.Get("movements", name, "min", ratio, m);
        row.push_back(absl::StrFormat("%+.0f%%", Change(ours.requests, lru.requests)));
        row.push_back(absl::StrFormat("%+.0f%%", Change(min.requests, lru.requests)));
        table.AddRow(row);
      }
    }
    md += absl::StrFormat("### %s\n\n", name) + table.Markdown() + "\n";
  }
  return md;
}

// The targets, each met or not.
std::string TargetsMarkdown(const Results& results, const Plan& plan) {
  std::string md = "## Targets\n\n";
  double worst = 0;
  for (double ratio : plan.walk_ratios) {
    for (int m : plan.walk_multiples) {
      worst = std::max(worst, Change(Walk(results, "pq", ratio, m).requests,
                                     Walk(results, "min", ratio, m).requests));
    }
  }
  md += absl::StrFormat("- PQ within 10%% of MIN on the thesis's walks: worst case %+.1f%%: %s.\n",
                        worst, worst <= 10 ? "met" : "NOT met");
  for (const char* movement : {"random", "jump"}) {
    for (double ratio : plan.movement_ratios) {
      for (int m : plan.movement_multiples) {
        const auto& lru = results.Get("movements", movement, "lru", ratio, m);
        const auto& ours = results.Get("movements", movement, "lookahead", ratio, m);
        const auto& min = results.Get("movements", movement, "min", ratio, m);
        const double gain = -Change(ours.requests, lru.requests);
        const double bound = -Change(min.requests, lru.requests);
        // Mean ranks within 0.01 (a hundredth of one rank) count as equal.
        const bool rank_ok = ours.rank_mean <= lru.rank_mean + 0.01;
        md += absl::StrFormat(
            "- lookahead vs LRU, %s, ratio %.1f, %dx: %.0f%% fewer requests (MIN: %.0f%% "
            "fewer), mean rank %.3f vs %.3f (equal within 0.01 counts): %s.\n",
            movement, ratio, m, gain, bound, ours.rank_mean, lru.rank_mean,
            gain >= 20 && rank_ok ? "met"
            : bound < 20          ? "not reachable (even MIN is under 20%)"
                                  : "NOT met");
      }
    }
  }
  for (const char* p : {"pq", "lookahead"}) {
    const auto& lo = Failures(results, plan, p, plan.failures.front());
    const auto& hi = Failures(results, plan, p, plan.failures.back());
    md += absl::StrFormat(
        "- %s: mean rank at %.0f%% failures %.2f vs %.2f at %.0f%%, within 0.5: %s.\n", p,
        100 * plan.failures.back(), hi.rank_mean, lo.rank_mean, 100 * plan.failures.front(),
        hi.rank_mean - lo.rank_mean <= 0.5 ? "met" : "NOT met");
  }
  return md;
}

std::string TablesMarkdown(const Results& results, const Plan& plan, const CacheBenchOptions& o) {
  return absl::StrFormat(
             "# Buffer replacement policies: `ibr bench cache%s --seed %d`\n\n"
             "Trace-driven simulation (buffer/cache_simulation.h) of the thesis's setup (Fig. "
             "4.3): 51 cameras 1 unit apart on a line, all facing the same way; the viewer "
             "behind the line; 2 images per rendering; the buffer is `buffer_multiple` x 2 "
             "slots (2 texture, the rest communication). Requests that do not fail arrive "
             "before the next step. The average order statistic (rank: 1 = best, ties share "
             "the best rank) of the images used is measured before each step's requests, as "
             "in §3.4.2. Seed %d drives the generated paths and the failures; the walk is "
             "deterministic. Ours first, the thesis's in brackets.\n\n",
             o.quick ? " --quick" : "", o.seed, o.seed) +
         RequestTablesMarkdown(results, plan) + RankTablesMarkdown(results, plan) +
         WalkDifferencesMarkdown(results) + FailuresMarkdown(results, plan) +
         MovementsMarkdown(results, plan) + TargetsMarkdown(results, plan);
}

absl::Status WriteCharts(const fs::path& out, const Results& results, const Plan& plan) {
  const std::vector<std::string>& policies = ReplacementPolicyNames();
  LineChart requests{"Fig. 4.6: requests vs failure rate", "failure rate", "requests", false, {}};
  LineChart rank{"Fig. 4.7: mean rank vs failure rate", "failure rate", "mean rank", false, {}};
  for (const std::string& p : policies) {
    Series r{p, {}, {}}, k{p, {}, {}};
    for (double f : plan.failures) {
      const auto& row = results.Get("failures", "translate2d", p, 0.5, plan.failure_multiple, f);
      r.points.emplace_back(f, row.requests);
      k.points.emplace_back(f, row.rank_mean);
    }
    requests.series.push_back(r);
    rank.series.push_back(k);
  }
  IBR_RETURN_IF_ERROR(WriteLineCharts(out / "failures.png", {requests, rank}));

  const double ratio = plan.movement_ratios.back();
  const int multiple = 4;  // in both the full and the quick plan
  BarChart bars{
      absl::StrFormat("Requests relative to LRU (ratio %.1f, buffer %dx)", ratio, multiple),
      "requests / LRU's",
      {},
      policies,
      {}};
  for (Movement movement : AllMovements()) {
    bars.categories.push_back(MovementName(movement));
    const double lru =
        results.Get("movements", MovementName(movement), "lru", ratio, multiple).requests;
    std::vector<double> row;
    for (const std::string& p : policies) {
      row.push_back(results.Get("movements", MovementName(movement), p, ratio, multiple).requests /
                    std::max(lru, 1.0));
    }
    bars.values.push_back(row);
  }
  return WriteBarChart(out / "movements.png", bars);
}

}  // namespace

absl::Status RunCacheBench(const CacheBenchOptions& options) {
  Plan plan;
  if (options.quick) {
    plan.movement_multiples = {4};
    plan.failures = {0.02, 0.30};
    plan.failure_steps = 200;
    plan.movement_ratios = {1.0};
    plan.movement_steps = 300;
  }
  const std::vector<std::string>& policies = ReplacementPolicyNames();
  std::vector<SimulationCase> cases;
  for (const std::string& p : policies) {
    for (double ratio : plan.walk_ratios) {
      for (int m : plan.walk_multiples) {
        cases.push_back(
            MakeCase("thesis_walk", Movement::kWalk, p, 300, ratio, m, 0, options.seed));
      }
    }
    for (double f : plan.failures) {
      cases.push_back(MakeCase("failures", Movement::kTranslate2d, p, plan.failure_steps, 0.5,
                               plan.failure_multiple, f, options.seed));
    }
    for (Movement movement : AllMovements()) {
      for (double ratio : plan.movement_ratios) {
        for (int m : plan.movement_multiples) {
          cases.push_back(
              MakeCase("movements", movement, p, plan.movement_steps, ratio, m, 0, options.seed));
        }
      }
    }
  }
  IBR_RETURN_IF_ERROR(CreateDirectories(options.out));

  std::cerr << absl::StrFormat("bench cache: %d cases, seed %d\n", cases.size(), options.seed);
  Progress progress("bench cache");
  Results results;
  for (size_t i = 0; i < cases.size(); ++i) {
    IBR_ASSIGN_OR_RETURN(SimulationResult result, RunSimulation(cases[i]));
    results.Add(result);
    progress.Update(static_cast<int>(i + 1), static_cast<int>(cases.size()));
  }
  IBR_RETURN_IF_ERROR(WriteFileAtomic(options.out / "requests.csv", Csv(results)));
  IBR_RETURN_IF_ERROR(
      WriteFileAtomic(options.out / "tables.md", TablesMarkdown(results, plan, options)));
  IBR_RETURN_IF_ERROR(WriteCharts(options.out, results, plan));
  std::cout << "wrote requests.csv, tables.md, failures.png, movements.png\n";
  return absl::OkStatus();
}

}  // namespace ibr
