// handey-cli bench plan: the interpreter on every task of a suite (models/bench/suite.json:
// the Figure-1 task with A and the clutter moved, regrasp tasks, two-step tasks), each plan
// validated independently: success, median time per stage and in total, plan duration.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "core/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_validator.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {
namespace {

namespace fs = std::filesystem;

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Entry {
  std::string name, scene, task;
  int regrasps = 0;
};

std::vector<Entry> loadSuite(const std::string& path) {
  const Json doc = readJsonFile(path);
  const JsonCursor c(doc, path);
  c.expectKeys({"format", "tasks"});
  const JsonCursor format = c.require("format");
  if (format.string() != "handey-bench-suite/1") format.fail("expected \"handey-bench-suite/1\"");
  const fs::path dir = fs::path(path).parent_path();
  std::vector<Entry> out;
  for (const JsonCursor& t : c.require("tasks").elements()) {
    t.expectKeys({"name", "scene", "task", "regrasps"});
    Entry e;
    e.name = t.require("name").nonEmptyString();
    e.scene = (dir / t.require("scene").nonEmptyString()).lexically_normal().string();
    e.task = (dir / t.require("task").nonEmptyString()).lexically_normal().string();
    e.regrasps = t.require("regrasps").integer();
    out.push_back(e);
  }
  if (out.empty()) c.require("tasks").fail("the suite has no tasks");
  return out;
}

}  // namespace

Outcome runBenchPlan(const Args& args, std::ostream& err) {
  const std::string suite_path = args.get("suite").value_or("models/bench/suite.json");
  if (!fs::exists(suite_path)) {
    throw InputError(suite_path, "--suite",
                     "no such suite (run from the repository's top folder, or pass --suite)");
  }
  const std::vector<Entry> entries = loadSuite(suite_path);
  const double seed_value = args.number("seed", 1.0);
  if (!(seed_value >= 0) || seed_value != std::floor(seed_value)) {
    throw InputError("", "--seed", "must be a whole number >= 0");
  }
  RegraspCache cache;  // shared by the tasks, as a session would
  Json rows = Json::array();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> totals, totals_direct, totals_regrasp, durations;
  int ok = 0, valid = 0, regrasps_as_expected = 0;
  err << std::left << std::setw(16) << "task" << std::setw(9) << "status" << std::setw(10)
      << "regrasps" << std::setw(11) << "total ms" << std::setw(11) << "motion s"
      << "valid\n";
  for (const Entry& e : entries) {
    const Scene scene = loadScene(e.scene);
    const Task task = loadTask(e.task);
    InterpreterOptions options;
    options.seed = static_cast<std::uint64_t>(seed_value);
    options.regrasp_cache = &cache;
    const Plan plan = planTask(scene, task, options, e.scene, e.task);
    Json timing = Json::object();
    double total = 0.0;
    for (const auto& [stage, ms] : plan.timing_ms) {
      timing[stage] = ms;
      if (stage == "total") total = ms;
    }
    const bool planned = plan.status == Plan::Status::Ok;
    int regrasps = 0;
    for (const PlannedStep& s : plan.task_steps) regrasps += s.regrasps;
    // Independently of the interpreter's own check: validate again from the scene file.
    bool passes = false;
    if (planned) {
      passes = validatePlan(scene, task, plan).ok;
      ++ok;
      valid += passes ? 1 : 0;
      regrasps_as_expected += regrasps == e.regrasps ? 1 : 0;
      for (const auto& [stage, ms] : plan.timing_ms) stage_ms[stage].push_back(ms);
      totals.push_back(total);
      (e.regrasps > 0 ? totals_regrasp : totals_direct).push_back(total);
      durations.push_back(plan.metrics.duration_s);
    }
    err << std::setw(16) << e.name << std::setw(9) << (planned ? "ok" : "failed") << std::setw(10)
        << (std::to_string(regrasps) + "/" + std::to_string(e.regrasps)) << std::setw(11)
        << std::fixed << std::setprecision(1) << total << std::setw(11) << std::setprecision(2)
        << plan.metrics.duration_s << (planned ? (passes ? "yes" : "NO") : "-") << "\n";
    if (!planned) err << "    " << plan.failed_stage << ": " << plan.failure_reason << "\n";
    rows.push_back({{"name", e.name},
                    {"scene", e.scene},
                    {"task", e.task},
                    {"status", toString(plan.status)},
                    {"failed_stage", plan.failed_stage},
                    {"reason", plan.failure_reason},
                    {"regrasps", regrasps},
                    {"expected_regrasps", e.regrasps},
                    {"valid", passes},
                    {"duration_s", plan.metrics.duration_s},
                    {"timing_ms", timing}});
  }
  Json medians = Json::object();
  err << "median ms per stage (planned tasks):";
  for (const auto& [stage, values] : stage_ms) {
    medians[stage] = median(values);
    err << " " << stage << " " << std::setprecision(1) << median(values);
  }
  err << "\n";
  const int n = static_cast<int>(entries.size());
  err << "planned " << ok << "/" << n << ", valid " << valid << "/" << ok
      << ", regrasps as expected " << regrasps_as_expected << "/" << ok << "; median total "
      << median(totals_direct) << " ms without regrasp, " << median(totals_regrasp)
      << " ms with; median plan duration " << std::setprecision(2) << median(durations) << " s\n";
  Json out = {{"suite", suite_path},
              {"tasks", n},
              {"planned", ok},
              {"valid", valid},
              {"success_rate", n > 0 ? static_cast<double>(ok) / n : 0.0},
              {"regrasps_as_expected", regrasps_as_expected},
              {"median_total_ms", median(totals)},
              {"median_total_ms_direct", median(totals_direct)},
              {"median_total_ms_regrasp", median(totals_regrasp)},
              {"median_stage_ms", medians},
              {"median_duration_s", median(durations)},
              {"results", rows}};
  return {out, ok == n && valid == ok ? 0 : 1};
}

}  // namespace handey::cli
