// handey-cli bench plan: the interpreter on every task of a suite (models/bench/suite.json:
// the Figure-1 task with A and the clutter moved, regrasp tasks, two-step tasks), each plan
// validated independently: success, median time per stage and in total, plan duration. With
// --generate N, on N generated tasks (core/task/task_generator.hpp) instead, each plan
// re-checked against the generator's truth (the clutter as the solid it is, the parts where
// they really are), with success per category and the refusals of the unsolvable ones.

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task_generator.hpp"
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

// A whole number in [lo, hi] given as --key (InputError naming it otherwise).
long long wholeOption(const Args& args, const std::string& key, double fallback, double lo,
                      double hi, const std::string& what) {
  const double value = args.number(key, fallback);
  if (!(value >= lo && value <= hi) || value != std::floor(value)) {
    throw InputError("", "--" + key, "must be " + what + ", got " + args.get(key).value_or(""));
  }
  return static_cast<long long>(value);
}

std::vector<std::string> armList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw InputError("", "--arms", "an empty arm name in '" + text + "'");
    if (std::find(out.begin(), out.end(), item) == out.end()) out.push_back(item);
  }
  if (out.empty() || text.back() == ',') {
    throw InputError("", "--arms", "expected a list such as puma,ur5,abb, got '" + text + "'");
  }
  return out;
}

// The re-simulation against the truth both modes make of a plan: the clutter as the solid it
// is (watched: its clearance and hits), the part taken into the hand where it really lies, the
// contacts of a guarded insertion and the part's symmetries within 3 mm (what the range finder
// cannot tell: the second look's depth tolerance), positions within 5 mm and 3 degrees at the
// end. A final pose accepted only through a near-symmetry is counted apart (near_symmetric).
ValidationReport truthCheck(const Scene& scene, const Task& task, const Plan& plan) {
  const Scene truth = withClutterAsObstacles(scene);
  ValidationOptions vo;
  for (const Body& b : scene.bodies()) {
    if (b.role == BodyRole::Clutter) vo.watched_bodies.push_back(b.name);
  }
  vo.held_from_world = true;
  vo.check_fingerprint = false;
  vo.position_tolerance = 0.005;
  vo.angle_tolerance = 3.0 * M_PI / 180.0;
  vo.contact_tolerance = 0.001;
  vo.symmetry_tolerance = kSameSolidTolerance;
  return validatePlan(truth, task, plan, vo);
}

bool contains(const std::string& text, const std::string& word) {
  std::string a = text, b = word;
  for (char& c : a) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (char& c : b) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return !b.empty() && a.find(b) != std::string::npos;
}

// Counts of one category of generated tasks.
struct CategoryCount {
  int tasks = 0, solvable = 0, planned = 0, valid = 0;
  int unsolvable = 0, refused = 0, right_stage = 0, right_reason = 0;
};

Outcome runBenchGenerated(const Args& args, std::ostream& err) {
  if (args.has("suite")) {
    throw InputError("", "--suite", "a suite and --generate exclude each other");
  }
  TaskGeneratorOptions go;
  go.count = static_cast<int>(
      wholeOption(args, "generate", 1.0, 1.0, 10000.0, "a whole number of tasks from 1 to 10000"));
  go.seed = wholeOption(args, "seed", 1.0, 0.0, 9.0e15, "a whole number >= 0");
  if (auto arms = args.get("arms")) go.arms = armList(*arms);
  if (auto models = args.get("models")) go.models_dir = *models;
  if (auto shared = args.get("shared-data")) go.shared_data_dir = *shared;
  const std::optional<std::string> write_dir = args.get("write");
  const TaskGenerator generator(go);
  std::string arm_text;
  for (const std::string& a : go.arms) arm_text += (arm_text.empty() ? "" : ",") + a;
  err << "bench plan: " << go.count << " generated tasks, seed " << go.seed << ", arms " << arm_text
      << "\n";

  Json rows = Json::array();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> totals, totals_all, generate_times;
  std::map<std::string, CategoryCount> categories;
  int solvable = 0, planned = 0, valid = 0, unsolvable = 0, refused = 0, right_stage = 0,
      right_reason = 0, touching_clutter = 0, touching_any = 0, unsolvable_planned = 0;
  std::vector<std::string> near_symmetric;  // truth-valid only up to a near-symmetry
  err << std::left << std::setw(34) << "task" << std::setw(22) << "expected" << std::setw(9)
      << "status" << std::setw(10) << "regrasps" << std::setw(10) << "total ms" << std::setw(7)
      << "truth"
      << "clutter mm\n";
  for (int i = 0; i < go.count; ++i) {
    const auto t_generate = std::chrono::steady_clock::now();
    const GeneratedTask t = generator.generate(i);
    const double generate_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_generate)
            .count();
    generate_times.push_back(generate_ms);
    std::pair<std::string, std::string> files;
    if (write_dir) files = writeGeneratedTask(t, *write_dir);
    InterpreterOptions options;
    options.seed = t.seed;
    RegraspCache cache;
    options.regrasp_cache = &cache;
    Plan plan;
    try {
      plan = planTask(t.scene, t.task, options, files.first, files.second);
    } catch (const InputError& e) {
      // The interpreter calling the generated task bad input is a finding, not the end.
      plan.status = Plan::Status::Failed;
      plan.failed_stage = "input";
      plan.failure_reason = e.what();
    }
    const bool ok = plan.status == Plan::Status::Ok;
    int regrasps = 0;
    for (const PlannedStep& s : plan.task_steps) regrasps += s.regrasps;
    Json timing = Json::object();
    double total = 0.0;
    for (const auto& [stage, ms] : plan.timing_ms) {
      timing[stage] = ms;
      if (stage == "total") total = ms;
    }
    totals_all.push_back(total);
    // Independently of the planner: the plan simulated against the truth.
    Json truth = Json::object();
    bool truth_ok = false, touches_clutter = false, touches_any = false;
    if (ok) {
      const ValidationReport report = truthCheck(t.scene, t.task, plan);
      truth_ok = report.ok;
      touches_clutter =
          !report.watched_hits.empty() || (!t.clutter.empty() && report.watched_clearance <= 0.0);
      touches_any = touches_clutter || report.min_clearance <= 0.0 ||
                    std::any_of(report.problems.begin(), report.problems.end(),
                                [](const std::string& p) { return contains(p, "collides"); });
      truth = {
          {"ok", report.ok},
          {"problems", report.problems},
          {"min_clearance", report.min_clearance},
          {"clutter_clearance", t.clutter.empty() ? Json(nullptr) : Json(report.watched_clearance)},
          {"clutter_pair", {report.watched_pair.first, report.watched_pair.second}},
          {"clutter_hits", report.watched_hits},
          {"held_off", report.notes},
          {"near_symmetries", report.near_symmetries},
          {"touches_clutter", touches_clutter},
          {"touches_any", touches_any}};
      touching_clutter += touches_clutter ? 1 : 0;
      touching_any += touches_any ? 1 : 0;
      if (report.ok && !report.near_symmetries.empty()) near_symmetric.push_back(t.name);
    }
    const bool stage_ok = !t.expected.solvable && !ok && plan.failed_stage == t.expected.stage;
    const bool reason_ok =
        !t.expected.solvable && !ok && contains(plan.failure_reason, t.expected.keyword);
    if (t.expected.solvable) {
      ++solvable;
      planned += ok ? 1 : 0;
      valid += ok && truth_ok ? 1 : 0;
      if (ok) {
        for (const auto& [stage, ms] : plan.timing_ms) stage_ms[stage].push_back(ms);
        totals.push_back(total);
      }
    } else {
      ++unsolvable;
      refused += ok ? 0 : 1;
      unsolvable_planned += ok ? 1 : 0;
      right_stage += stage_ok ? 1 : 0;
      right_reason += reason_ok ? 1 : 0;
    }
    for (const std::string& c : t.categories) {
      CategoryCount& n = categories[c];
      ++n.tasks;
      if (t.expected.solvable) {
        ++n.solvable;
        n.planned += ok ? 1 : 0;
        n.valid += ok && truth_ok ? 1 : 0;
      } else {
        ++n.unsolvable;
        n.refused += ok ? 0 : 1;
        n.right_stage += stage_ok ? 1 : 0;
        n.right_reason += reason_ok ? 1 : 0;
      }
    }
    const std::string expected =
        t.expected.solvable ? "solvable" : t.expected.stage + ": " + t.expected.keyword;
    const std::string verdict = !ok ? "-" : truth_ok ? "yes" : "NO";
    std::ostringstream clutter_text;
    if (ok && !t.clutter.empty()) {
      clutter_text << std::fixed << std::setprecision(1)
                   << 1000.0 * truth["clutter_clearance"].get<double>()
                   << (touches_clutter ? " TOUCH" : "");
    } else {
      clutter_text << "-";
    }
    err << std::setw(34) << t.name << std::setw(22) << expected.substr(0, 21) << std::setw(9)
        << (ok ? "ok" : "failed") << std::setw(10)
        << (std::to_string(regrasps) + "/" +
            (t.expected.regrasps < 0 ? std::string("?") : std::to_string(t.expected.regrasps)))
        << std::setw(10) << std::fixed << std::setprecision(1) << total << std::setw(7) << verdict
        << clutter_text.str() << "\n";
    if (!ok) {
      err << "    " << plan.failed_stage << ": " << plan.failure_reason.substr(0, 300)
          << (t.expected.solvable ? ""
              : stage_ok
                  ? (reason_ok ? " [right stage and reason]" : " [right stage, not the reason]")
                  : " [WRONG stage]")
          << "\n";
    } else if (!truth_ok) {
      for (const auto& p : truth["problems"])
        err << "    truth: " << p.get<std::string>().substr(0, 300) << "\n";
    }
    Json row = {{"name", t.name},
                {"index", t.index},
                {"seed", t.seed},
                {"arm", t.arm},
                {"categories", t.categories},
                {"description", t.description},
                {"expected",
                 {{"solvable", t.expected.solvable},
                  {"stage", t.expected.stage},
                  {"keyword", t.expected.keyword},
                  {"regrasps", t.expected.regrasps}}},
                {"status", toString(plan.status)},
                {"failed_stage", plan.failed_stage},
                {"reason", plan.failure_reason},
                {"regrasps", regrasps},
                {"truth_check", truth},
                {"truth_ok", ok ? Json(truth_ok) : Json(nullptr)},
                {"problems", ok ? truth["problems"] : Json::array()},
                {"clutter_clearance", ok ? truth["clutter_clearance"] : Json(nullptr)},
                {"truth_valid", ok && truth_ok},
                {"touches_clutter", touches_clutter},
                {"touches_any", touches_any},
                {"duration_s", plan.metrics.duration_s},
                {"generate_ms", generate_ms},
                {"timing_ms", timing}};
    Json witnesses = Json::array();
    for (const WitnessGrasp& g : t.witnesses) {
      const auto pose = [](const std::optional<Pose>& p) {
        if (!p) return Json(nullptr);
        const Eigen::Vector3d rpy = rpyFromRotation(p->linear());
        const Eigen::Vector3d xyz = p->translation();
        return Json({xyz.x(), xyz.y(), xyz.z(), rpy.x(), rpy.y(), rpy.z()});
      };
      witnesses.push_back({{"part", g.part},
                           {"gripper_at_start", pose(g.at_start)},
                           {"gripper_at_goal", pose(g.at_goal)},
                           {"width", g.width},
                           {"same", g.same}});
    }
    row["witness"] = witnesses;
    if (!t.expected.solvable) {
      row["stage_right"] = stage_ok;
      row["reason_right"] = reason_ok;
    }
    if (write_dir) {
      row["scene_file"] = files.first;
      row["task_file"] = files.second;
    }
    rows.push_back(row);
  }

  Json per_category = Json::object();
  err << "per category (solvable: planned / truth-valid of solvable; unsolvable: right stage / "
         "right reason of unsolvable):\n";
  for (const auto& [name, n] : categories) {
    Json j = {{"tasks", n.tasks},
              {"solvable", n.solvable},
              {"planned", n.planned},
              {"planned_truth_valid", n.valid},
              {"success_rate", n.solvable > 0 ? static_cast<double>(n.valid) / n.solvable : 0.0},
              {"unsolvable", n.unsolvable},
              {"refused", n.refused},
              {"right_stage", n.right_stage},
              {"right_reason", n.right_reason}};
    per_category[name] = j;
    err << "  " << std::setw(24) << name;
    if (n.solvable > 0) {
      err << " solvable " << n.solvable << ": planned " << n.planned << ", truth-valid " << n.valid
          << " (" << std::setprecision(0) << 100.0 * n.valid / n.solvable << " %)";
    }
    if (n.unsolvable > 0) {
      err << " unsolvable " << n.unsolvable << ": refused " << n.refused << ", right stage "
          << n.right_stage << ", right reason " << n.right_reason;
    }
    err << "\n";
  }
  Json medians = Json::object();
  err << "median ms per stage (planned solvable tasks):";
  for (const auto& [stage, values] : stage_ms) {
    medians[stage] = median(values);
    err << " " << stage << " " << std::setprecision(1) << median(values);
  }
  err << "\n";
  err << "solvable " << solvable << ": planned " << planned << ", truth-valid " << valid
      << "; plans touching the true clutter " << touching_clutter << ", touching anything "
      << touching_any << "; truth-valid up to a near-symmetry " << near_symmetric.size()
      << "; unsolvable " << unsolvable << ": refused " << refused << ", right stage " << right_stage
      << ", right reason " << right_reason << "; median total " << std::setprecision(1)
      << median(totals) << " ms\n";
  Json out = {{"generator",
               {{"seed", go.seed},
                {"count", go.count},
                {"arms", go.arms},
                {"models", go.models_dir},
                {"shared_data", go.shared_data_dir}}},
              {"tasks", go.count},
              {"solvable", solvable},
              {"planned", planned},
              {"planned_truth_valid", valid},
              {"success_rate", solvable > 0 ? static_cast<double>(valid) / solvable : 0.0},
              {"touching_clutter", touching_clutter},
              {"touching_any", touching_any},
              {"near_symmetric", near_symmetric},
              {"unsolvable", unsolvable},
              {"unsolvable_refused", refused},
              {"unsolvable_planned", unsolvable_planned},
              {"unsolvable_right_stage", right_stage},
              {"unsolvable_right_reason", right_reason},
              {"per_category", per_category},
              {"median_stage_ms", medians},
              {"median_total_ms", median(totals)},
              {"median_total_ms_all", median(totals_all)},
              {"median_generate_ms", median(generate_times)},
              {"results", rows}};
  if (write_dir) out["written_to"] = *write_dir;
  return {out, planned == solvable && valid == planned ? 0 : 1};
}

}  // namespace

Outcome runBenchPlan(const Args& args, std::ostream& err) {
  if (args.has("generate")) return runBenchGenerated(args, err);
  for (const char* key : {"arms", "write", "models", "shared-data"}) {
    if (args.has(key)) {
      throw InputError("", std::string("--") + key, "applies to generated tasks (--generate N)");
    }
  }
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
  int ok = 0, valid = 0, regrasps_as_expected = 0, truth_valid = 0, clear_by_3mm = 0;
  int with_clutter = 0;
  double least_clutter_clearance = std::numeric_limits<double>::infinity();
  err << std::left << std::setw(16) << "task" << std::setw(9) << "status" << std::setw(10)
      << "regrasps" << std::setw(11) << "total ms" << std::setw(11) << "motion s" << std::setw(7)
      << "valid" << std::setw(7) << "truth"
      << "clutter mm\n";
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
    // Independently of the interpreter's own check: validate again from the scene file, and
    // against the truth (the clutter as the solid it is).
    bool passes = false, truth_ok = false;
    double clutter_clearance = -1.0;
    std::vector<std::string> truth_problems;
    if (planned) {
      passes = validatePlan(scene, task, plan).ok;
      const ValidationReport truth = truthCheck(scene, task, plan);
      truth_ok = truth.ok && truth.watched_hits.empty();
      truth_problems = truth.problems;
      truth_valid += truth_ok ? 1 : 0;
      const bool has_clutter =
          std::any_of(scene.bodies().begin(), scene.bodies().end(),
                      [](const Body& b) { return b.role == BodyRole::Clutter; });
      if (has_clutter) {
        clutter_clearance = truth.watched_clearance;
        least_clutter_clearance = std::min(least_clutter_clearance, clutter_clearance);
        clear_by_3mm += clutter_clearance >= 0.003 ? 1 : 0;
        ++with_clutter;
      }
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
        << plan.metrics.duration_s << std::setw(7) << (planned ? (passes ? "yes" : "NO") : "-")
        << std::setw(7) << (planned ? (truth_ok ? "yes" : "NO") : "-")
        << (clutter_clearance >= 0.0 ? std::to_string(1000.0 * clutter_clearance).substr(0, 5)
                                     : std::string("-"))
        << "\n";
    if (!planned) err << "    " << plan.failed_stage << ": " << plan.failure_reason << "\n";
    for (const std::string& p : truth_problems) err << "    truth: " << p << "\n";
    rows.push_back(
        {{"name", e.name},
         {"scene", e.scene},
         {"task", e.task},
         {"status", toString(plan.status)},
         {"failed_stage", plan.failed_stage},
         {"reason", plan.failure_reason},
         {"regrasps", regrasps},
         {"expected_regrasps", e.regrasps},
         {"valid", passes},
         {"truth_valid", truth_ok},
         {"truth_problems", truth_problems},
         {"clutter_clearance", clutter_clearance >= 0.0 ? Json(clutter_clearance) : Json(nullptr)},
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
      << ", valid against the truth " << truth_valid << "/" << ok
      << ", clear of the clutter by 3 mm " << clear_by_3mm << "/" << with_clutter
      << " planned with clutter (least " << std::setprecision(1)
      << (std::isfinite(least_clutter_clearance) ? 1000.0 * least_clutter_clearance : 0.0)
      << " mm), regrasps as expected " << regrasps_as_expected << "/" << ok << "; median total "
      << median(totals_direct) << " ms without regrasp, " << median(totals_regrasp)
      << " ms with; median plan duration " << std::setprecision(2) << median(durations) << " s\n";
  Json out = {
      {"suite", suite_path},
      {"tasks", n},
      {"planned", ok},
      {"valid", valid},
      {"success_rate", n > 0 ? static_cast<double>(ok) / n : 0.0},
      {"regrasps_as_expected", regrasps_as_expected},
      {"truth_valid", truth_valid},
      {"clear_of_clutter_by_3mm", clear_by_3mm},
      {"planned_with_clutter", with_clutter},
      {"least_clutter_clearance",
       std::isfinite(least_clutter_clearance) ? Json(least_clutter_clearance) : Json(nullptr)},
      {"median_total_ms", median(totals)},
      {"median_total_ms_direct", median(totals_direct)},
      {"median_total_ms_regrasp", median(totals_regrasp)},
      {"median_stage_ms", medians},
      {"median_duration_s", median(durations)},
      {"results", rows}};
  return {out, ok == n && valid == ok && truth_valid == ok ? 0 : 1};
}

}  // namespace handey::cli
