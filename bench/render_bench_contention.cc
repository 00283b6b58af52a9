// The contention rows of `ibr bench render`: a fixed piece of rendering and
// of depth precompute timed on a quiet machine, then beside one busy process
// per core, under the OpenMP wait policy this process got and, in child `ibr`
// processes, under the others compared. The policy is fixed when libgomp is
// loaded (common/wait_policy.h), so each policy compared needs a process of
// its own.
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "bench/internal/render_bench_rows.h"
#include "bench/report.h"
#include "common/fs.h"
#include "common/process.h"
#include "common/status.h"
#include "common/wait_policy.h"

namespace ibr::render_bench {
namespace {

namespace fs = std::filesystem;

// The busy processes stop by themselves after this long; a contended
// measurement that outlasts them is refused, since part of it ran quiet.
double BusyBoundSeconds(bool quick) { return quick ? 60 : 900; }

// One busy process per CPU this process may run on, so that every core has a
// competitor: a fair share is then half of each core.
int BusyCount() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) {
    return std::max(1u, std::thread::hardware_concurrency());
  }
  return std::max(1, CPU_COUNT(&set));
}

// The policies the child processes run with, each the variables set in an
// environment that has none of OMP_WAIT_POLICY, GOMP_SPINCOUNT and
// IBR_WAIT_POLICY_SET otherwise. GOMP_SPINCOUNT=300000 is what libgomp does
// with no variable set (see docs/architecture.md, Threads).
std::vector<std::vector<std::string>> ChildPolicies(bool quick) {
  if (quick) return {{"GOMP_SPINCOUNT=300000"}};
  return {{"GOMP_SPINCOUNT=300000"},
          {"OMP_WAIT_POLICY=active"},
          {"OMP_WAIT_POLICY=passive"},
          {"GOMP_SPINCOUNT=10000"}};
}

// The configuration of the `depth` rows (the shipped-depth default).
const Config* DepthConfig(const std::vector<Config>& configs) {
  for (const Config& config : configs) {
    if (config.method == RenderMethod::kDepth && config.shipped_depth &&
        config.options.refs == kShippedDepthReferences && config.options.compensate_exposure) {
      return &config;
    }
  }
  return nullptr;
}

// This process's rows: `scene`'s `depth` renders and `precompute`, quiet and
// then beside BusyCount() busy processes.
absl::StatusOr<std::vector<ContentionRow>> MeasureHere(const RenderBenchOptions& options,
                                                       const SceneData& scene,
                                                       const PrecomputeCase& precompute) {
  const BenchShape shape = ShapeOf(options);
  const std::vector<Config> configs = Configs(options.quick);
  const Config* config = DepthConfig(configs);
  if (config == nullptr) return absl::InternalError("bench render: no `depth` configuration");
  const int busy_count = BusyCount();
  IBR_ASSIGN_OR_RETURN(const Row quiet, Measure(scene, kContentionScene, *config, shape.runs));
  const double quiet_precompute = TimePrecompute(precompute);
  Row contended;
  double contended_precompute = 0;
  {
    BusyProcesses busy(busy_count, BusyBoundSeconds(options.quick));
    // Let them reach the cores before the clock starts.
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    IBR_ASSIGN_OR_RETURN(contended, Measure(scene, kContentionScene, *config, shape.runs));
    contended_precompute = TimePrecompute(precompute);
    if (!busy.all_running()) {
      return absl::DeadlineExceededError(absl::StrFormat(
          "bench render: the contended measurement outlasted its busy processes (%g s)",
          BusyBoundSeconds(options.quick)));
    }
  }
  const std::string policy = WaitPolicyInUse();
  ContentionRow row{policy,       "this",     "render", kContentionScene, shape.width,
                    shape.height, busy_count, quiet.ms, contended.ms};
  std::vector<ContentionRow> rows = {row};
  row.work = "precompute";
  row.quiet_ms = quiet_precompute;
  row.contended_ms = contended_precompute;
  rows.push_back(row);
  return rows;
}

// The rows of contention.csv `csv` (as ContentionCsv writes them), each
// marked as a child's; an error naming `file` where one is malformed.
absl::StatusOr<std::vector<ContentionRow>> ParseChildRows(const std::string& csv,
                                                          const fs::path& file) {
  std::vector<ContentionRow> rows;
  const std::vector<std::string> lines = absl::StrSplit(csv, '\n', absl::SkipEmpty());
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> f = absl::StrSplit(lines[i], ',');
    ContentionRow row;
    const std::vector<std::string> size =
        f.size() == 9 ? absl::StrSplit(f[4], 'x') : std::vector<std::string>();
    if (size.size() != 2 || !absl::SimpleAtoi(size[0], &row.width) ||
        !absl::SimpleAtoi(size[1], &row.height) || !absl::SimpleAtoi(f[5], &row.busy) ||
        !absl::SimpleAtod(f[6], &row.quiet_ms) || !absl::SimpleAtod(f[7], &row.contended_ms)) {
      return absl::InternalError(
          absl::StrCat(file.string(), ": line ", i + 1, " is no contention row: ", lines[i]));
    }
    row.policy = f[0];
    row.process = "child";
    row.work = f[2];
    row.scene = f[3];
    rows.push_back(row);
  }
  return rows;
}

// The rows of a child `ibr bench render --contention-only` run with `policy`
// set, its output in `dir` and its log beside it.
absl::StatusOr<std::vector<ContentionRow>> MeasureInChild(const RenderBenchOptions& options,
                                                          const std::vector<std::string>& policy,
                                                          const fs::path& dir) {
  std::vector<std::string> argv = {fs::read_symlink("/proc/self/exe").string(),
                                   "bench",
                                   "render",
                                   "--contention-only",
                                   "--runs",
                                   absl::StrCat(options.runs),
                                   "--out",
                                   dir.string()};
  if (options.quick) argv.push_back("--quick");
  const fs::path log = dir.string() + ".log";
  ChildProcess child(argv, log,
                     EnvironmentWith(policy, {kWaitPolicyVariable, "GOMP_SPINCOUNT",
                                              kWaitPolicySetByIbr, "OMP_DISPLAY_ENV"}));
  // Scene set-up, then the quiet and contended runs, each well within the bound.
  const int code = child.Wait(2 * BusyBoundSeconds(options.quick));
  if (code != 0) {
    return absl::InternalError(absl::StrCat("bench render: the contention run with ",
                                            absl::StrJoin(policy, " "), " exited ", code,
                                            "; its log: ", child.log()));
  }
  const fs::path file = dir / "contention.csv";
  IBR_ASSIGN_OR_RETURN(const std::string csv, ReadFile(file));
  return ParseChildRows(csv, file);
}

}  // namespace

absl::StatusOr<std::vector<ContentionRow>> MeasureContentionRows(const RenderBenchOptions& options,
                                                                 const SceneData* scene,
                                                                 const fs::path& work) {
  const BenchShape shape = ShapeOf(options);
  std::optional<SceneData> made;
  if (scene == nullptr) {
    made = MakeScene(kContentionScene, shape.width, shape.height, shape.targets);
    scene = &*made;
  }
  const std::optional<PrecomputeCase> precompute =
      MakePrecomputeCase(kContentionScene, shape.width, shape.height);
  if (!precompute.has_value()) {
    return absl::InternalError(absl::StrCat("bench render: ", kContentionScene,
                                            "'s first reference has no neighbour to compute "
                                            "its depth from"));
  }
  std::cout << "bench render: contention, " << WaitPolicyInUse() << "\n";
  IBR_ASSIGN_OR_RETURN(std::vector<ContentionRow> rows, MeasureHere(options, *scene, *precompute));
  if (options.contention_only) return rows;
  made.reset();
  IBR_RETURN_IF_ERROR(CreateDirectories(work));
  const std::vector<std::vector<std::string>> policies = ChildPolicies(options.quick);
  for (size_t i = 0; i < policies.size(); ++i) {
    std::cout << "bench render: contention, " << absl::StrJoin(policies[i], " ") << " (child)\n";
    IBR_ASSIGN_OR_RETURN(const std::vector<ContentionRow> child,
                         MeasureInChild(options, policies[i], work / absl::StrCat("policy-", i)));
    rows.insert(rows.end(), child.begin(), child.end());
  }
  return rows;
}

absl::Status RunContentionOnly(const RenderBenchOptions& options) {
  IBR_RETURN_IF_ERROR(CreateDirectories(options.out));
  IBR_ASSIGN_OR_RETURN(const std::vector<ContentionRow> rows,
                       MeasureContentionRows(options, nullptr, {}));
  return WriteFileAtomic(options.out / "contention.csv", ContentionCsv(rows));
}

std::string ContentionCsv(const std::vector<ContentionRow>& rows) {
  Table csv({"policy", "process", "work", "scene", "size", "busy_processes", "quiet_ms",
             "contended_ms", "ratio"});
  for (const ContentionRow& r : rows) {
    csv.AddRow({r.policy, r.process, r.work, r.scene, absl::StrFormat("%dx%d", r.width, r.height),
                absl::StrCat(r.busy), absl::StrFormat("%.3f", r.quiet_ms),
                absl::StrFormat("%.3f", r.contended_ms),
                absl::StrFormat("%.3f", r.quiet_ms > 0 ? r.contended_ms / r.quiet_ms : 0)});
  }
  return csv.Csv();
}

std::string ContentionSummary(const std::vector<ContentionRow>& rows, bool quick) {
  if (rows.empty()) return "";
  const ContentionRow& first = rows.front();
  std::string md = absl::StrFormat(
      "## Under contention\n\n"
      "`render`: the `depth` rows' configuration on %s at %dx%d (the same measurement as its "
      "row above); `precompute`: one reference's depth map at %dx%d (median of 3). Each "
      "timed quiet, then beside %d busy processes (one per core, each spinning on the clock "
      "for at most %.0f s): a fair share of the cores makes the work about 2x slower. "
      "`policy` is the OpenMP wait policy of the process that ran the row: `this` is the "
      "bench's own (what `ibr` runs with here), `child` an `ibr` it started with that "
      "environment; GOMP_SPINCOUNT=300000 is libgomp's own default.%s\n\n",
      first.scene, first.width, first.height, first.width, first.height, first.busy,
      BusyBoundSeconds(quick),
      quick ? " **--quick**: tiny images and one run: this shows that the rows are measured, "
              "not the ratios."
            : "");
  Table table({"policy", "process", "work", "quiet ms", "contended ms", "ratio"},
              {Table::Align::kLeft, Table::Align::kLeft, Table::Align::kLeft, Table::Align::kRight,
               Table::Align::kRight, Table::Align::kRight});
  for (const ContentionRow& r : rows) {
    table.AddRow({r.policy, r.process, r.work, absl::StrFormat("%.1f", r.quiet_ms),
                  absl::StrFormat("%.1f", r.contended_ms),
                  absl::StrFormat("%.2fx", r.quiet_ms > 0 ? r.contended_ms / r.quiet_ms : 0)});
  }
  md += table.Markdown() + "\n";
  for (const ContentionRow& r : rows) {
    if (r.process != "this" || r.work != "render") continue;
    const ContentionRow* precompute = nullptr;
    for (const ContentionRow& p : rows) {
      if (p.process == "this" && p.work == "precompute") precompute = &p;
    }
    const double render_ratio = r.quiet_ms > 0 ? r.contended_ms / r.quiet_ms : 0;
    const double precompute_ratio = precompute != nullptr && precompute->quiet_ms > 0
                                        ? precompute->contended_ms / precompute->quiet_ms
                                        : 0;
    md += absl::StrFormat(
        "- target, render and precompute at most 2.5x their quiet time under contention "
        "(%s): %s (render %.2fx, precompute %.2fx).\n",
        r.policy, render_ratio <= 2.5 && precompute_ratio <= 2.5 ? "met" : "**not met**",
        render_ratio, precompute_ratio);
  }
  return md;
}

}  // namespace ibr::render_bench
