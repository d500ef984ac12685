#include "bench/motion_bench.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "bench/mbm_import.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/common/json_internal.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kPi = 3.14159265358979323846;
constexpr double kEndTolerance = 1e-6;  // rad: a path must start and end where it was asked

// Linear interpolation between closest ranks (numpy's default); 0 for no values.
double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = p * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

std::string pairText(const std::pair<std::string, std::string>& pair) {
  return pair.first + "/" + pair.second;
}

std::vector<std::string> scenariosOf(const std::vector<MotionTrial>& trials) {
  std::vector<std::string> names;
  for (const MotionTrial& t : trials) {
    if (std::find(names.begin(), names.end(), t.scenario) == names.end()) {
      names.push_back(t.scenario);
    }
  }
  return names;
}

std::vector<std::string> plannerNames(const std::vector<NamedPlanner>& planners) {
  std::vector<std::string> names;
  for (const NamedPlanner& p : planners) names.push_back(p.name);
  return names;
}

MotionBenchReport finishReport(std::string benchmark, const MotionBenchOptions& options,
                               std::vector<MotionTrial> trials,
                               const std::vector<NamedPlanner>& planners) {
  MotionBenchReport report;
  report.benchmark = std::move(benchmark);
  report.options = options;
  report.scenarios = scenariosOf(trials);
  report.planners = summarizeMotionTrials(trials, plannerNames(planners), report.scenarios);
  report.trials = std::move(trials);
  return report;
}

Json statsJson(const MotionStats& s) {
  return {{"problems", s.problems},
          {"successes", s.successes},
          {"success_rate", s.success_rate},
          {"invalid_paths", s.invalid_paths},
          {"late", s.late},
          {"median_ms", s.median_ms},
          {"p95_ms", s.p95_ms},
          {"median_ms_solved", s.median_ms_solved},
          {"median_path_length", s.median_path_length},
          {"total_ms", s.total_ms}};
}

std::string percent(double rate) { return fixed(100.0 * rate, 1) + "%"; }

void statsRow(std::ostringstream& out, const std::string& planner, const std::string& scenario,
              const MotionStats& s) {
  const std::string rate = percent(s.success_rate) + " (" + std::to_string(s.successes) + "/" +
                           std::to_string(s.problems) + ")";
  out << std::left << std::setw(18) << planner << std::setw(24) << scenario << std::setw(18) << rate
      << std::right << std::setw(10) << fixed(s.median_ms, 3) << std::setw(10) << fixed(s.p95_ms, 3)
      << std::setw(12) << fixed(s.median_ms_solved, 3) << std::setw(10)
      << fixed(s.median_path_length, 3) << std::setw(9) << s.invalid_paths << std::setw(6) << s.late
      << "\n";
}

}  // namespace

PublishedReference vampUr5Reference() {
  PublishedReference r;
  r.source = "VAMP (vectorised RRT-Connect), MotionBenchMaker UR5";
  r.hardware = "AMD Ryzen 9 7950X";
  r.median_planning_us = 39.0;
  r.median_total_us = 111.5;
  r.p95_total_us = 837.0;
  return r;
}

std::string validateMotionPath(const CollisionWorld& world, const MotionRequest& request,
                               const std::vector<Eigen::VectorXd>& path, double resolution) {
  if (path.empty()) return "empty path";
  const ArmModel& arm = world.arm();
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Eigen::VectorXd& q = path[i];
    if (q.size() != arm.dof()) {
      return "waypoint " + std::to_string(i) + " has " + std::to_string(q.size()) +
             " values, the arm has " + std::to_string(arm.dof()) + " joints";
    }
    if (!q.allFinite()) return "waypoint " + std::to_string(i) + " is not finite";
    if (!arm.withinLimits(q, 1e-9)) {
      return "waypoint " + std::to_string(i) + " is outside the joint limits";
    }
  }
  if (request.start.size() == arm.dof() &&
      (path.front() - request.start).cwiseAbs().maxCoeff() > kEndTolerance) {
    return "the path does not begin at the start";
  }
  if (request.goal.size() == arm.dof() &&
      (path.back() - request.goal).cwiseAbs().maxCoeff() > kEndTolerance) {
    return "the path does not end at the goal";
  }
  if (path.size() == 1) {
    CollisionQuery query;
    query.ignore_bodies = request.ignore_bodies;
    const CollisionReport r = world.check(path[0], request.opening, request.held, query);
    if (r.collision && !r.pairs.empty()) return "waypoint 0 collides: " + pairText(r.pairs[0]);
    return r.collision ? "waypoint 0 collides" : "";
  }
  SegmentQuery query;
  query.resolution = resolution;
  query.ignore_bodies = request.ignore_bodies;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const SegmentReport r =
        world.checkSegment(path[i], path[i + 1], request.opening, request.held, query);
    if (r.collision) {
      std::string text = "segment " + std::to_string(i) + " collides at t = " + shortNumber(r.t, 4);
      if (!r.report.pairs.empty()) text += ": " + pairText(r.report.pairs[0]);
      return text;
    }
  }
  return "";
}

std::vector<MotionTrial> runMotionProblem(const std::string& scenario, int index,
                                          const CollisionWorld& world, const MotionRequest& request,
                                          const std::vector<NamedPlanner>& planners,
                                          const MotionBenchOptions& options) {
  std::vector<MotionTrial> trials;
  for (const NamedPlanner& planner : planners) {
    MotionTrial trial;
    trial.scenario = scenario;
    trial.index = index;
    trial.planner = planner.name;
    MotionResult result;
    const Clock::time_point start = Clock::now();
    try {
      result = planner.plan(world, request);
    } catch (const std::exception& e) {
      result = MotionResult();
      result.status = MotionStatus::NoPath;
      result.stage.reason = std::string("the planner threw: ") + e.what();
    }
    trial.time_ms = msSince(start);
    trial.status = result.status;
    trial.planner_time_ms = result.stage.timing.total_ms;
    trial.produced_by = result.planner;
    trial.reason = result.stage.reason;
    trial.waypoints = static_cast<int>(result.path.size());
    if (result.solved()) {
      const std::string why =
          validateMotionPath(world, request, result.path, options.validation_resolution);
      trial.path_length = jointPathLength(result.path);
      if (!why.empty()) {
        trial.invalid_path = true;
        trial.reason = "invalid path: " + why;
      } else if (trial.time_ms > 1000.0 * request.time_limit_s * options.late_factor) {
        trial.late = true;
        trial.reason = "solved after the time limit";
      } else {
        trial.success = true;
      }
    }
    trials.push_back(std::move(trial));
  }
  return trials;
}

MotionStats motionStats(const std::vector<const MotionTrial*>& trials) {
  MotionStats s;
  std::vector<double> times, solved_times, lengths;
  for (const MotionTrial* t : trials) {
    ++s.problems;
    s.invalid_paths += t->invalid_path ? 1 : 0;
    s.late += t->late ? 1 : 0;
    s.total_ms += t->time_ms;
    times.push_back(t->time_ms);
    if (t->success) {
      ++s.successes;
      solved_times.push_back(t->time_ms);
      lengths.push_back(t->path_length);
    }
  }
  s.success_rate = s.problems > 0 ? static_cast<double>(s.successes) / s.problems : 0.0;
  s.median_ms = percentile(times, 0.5);
  s.p95_ms = percentile(times, 0.95);
  s.median_ms_solved = percentile(solved_times, 0.5);
  s.median_path_length = percentile(lengths, 0.5);
  return s;
}

std::vector<PlannerSummary> summarizeMotionTrials(const std::vector<MotionTrial>& trials,
                                                  const std::vector<std::string>& planners,
                                                  const std::vector<std::string>& scenarios) {
  std::vector<PlannerSummary> summaries;
  for (const std::string& planner : planners) {
    PlannerSummary summary;
    summary.planner = planner;
    std::vector<const MotionTrial*> all;
    for (const MotionTrial& t : trials) {
      if (t.planner == planner) all.push_back(&t);
    }
    summary.overall = motionStats(all);
    for (const std::string& scenario : scenarios) {
      std::vector<const MotionTrial*> some;
      for (const MotionTrial* t : all) {
        if (t->scenario == scenario) some.push_back(t);
      }
      summary.by_scenario.emplace_back(scenario, motionStats(some));
    }
    summaries.push_back(std::move(summary));
  }
  return summaries;
}

MotionBenchReport runMbmBench(const std::string& mbm_dir, const std::vector<NamedPlanner>& planners,
                              const MotionBenchOptions& options,
                              const std::function<void(const std::string&)>& progress) {
  HANDEY_THROW_UNLESS(options.time_limit_s > 0.0 && std::isfinite(options.time_limit_s), "",
                      "time_limit_s", "must be positive, got " + shortNumber(options.time_limit_s));
  HANDEY_THROW_UNLESS(options.per_scenario >= 0, "", "per_scenario",
                      "must be >= 0, got " + std::to_string(options.per_scenario));
  const std::vector<MbmProblemRef> all = listMbmProblems(mbm_dir);
  for (const std::string& wanted : options.scenarios) {
    const bool known = std::any_of(all.begin(), all.end(),
                                   [&](const MbmProblemRef& r) { return r.scenario == wanted; });
    if (!known) throw InputError(mbm_dir, "scenario", "no scenario named '" + wanted + "'");
  }
  std::vector<MbmProblemRef> refs;
  std::map<std::string, int> taken;
  for (const MbmProblemRef& ref : all) {
    if (!options.scenarios.empty() && std::find(options.scenarios.begin(), options.scenarios.end(),
                                                ref.scenario) == options.scenarios.end()) {
      continue;
    }
    if (options.per_scenario > 0 && taken[ref.scenario] >= options.per_scenario) continue;
    ++taken[ref.scenario];
    refs.push_back(ref);
  }

  std::vector<MotionTrial> trials;
  std::vector<double> load_ms, build_ms;
  std::vector<std::string> colliding;
  std::optional<CollisionWorld> current;
  MbmProblem built_for;  // the problem `current` was built for
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const MbmProblemRef& ref = refs[i];
    const Clock::time_point start = Clock::now();
    const MbmProblem problem = loadMbmProblem(ref, mbm_dir);
    if (!current || !options.reuse_worlds || !moveMbmWorld(*current, built_for, problem)) {
      const Clock::time_point build_start = Clock::now();
      current.reset();
      current.emplace(makeMbmWorld(problem));
      built_for = problem;
      build_ms.push_back(msSince(build_start));
    }
    const CollisionWorld& world = *current;
    load_ms.push_back(msSince(start));

    const std::string name = ref.scenario + "/" + std::to_string(ref.index);
    for (const auto& [label, q] :
         {std::make_pair("start", &problem.start), std::make_pair("goal", &problem.goal)}) {
      const CollisionReport r = world.check(*q, -1.0);
      if (r.collision) {
        colliding.push_back(name + " " + label + ": " +
                            (r.pairs.empty() ? std::string("?") : pairText(r.pairs[0])));
      }
    }
    MotionRequest request = problem.request(options.time_limit_s);
    request.seed = options.seed + i;
    std::vector<MotionTrial> some =
        runMotionProblem(ref.scenario, ref.index, world, request, planners, options);
    if (progress) {
      std::ostringstream line;
      line << "[" << (i + 1) << "/" << refs.size() << "] " << name;
      for (const MotionTrial& t : some) {
        line << "  " << t.planner << ": " << (t.success ? "ok" : toString(t.status)) << " "
             << fixed(t.time_ms, 2) << " ms";
        if (t.invalid_path || t.late) line << " (" << t.reason << ")";
      }
      progress(line.str());
    }
    trials.insert(trials.end(), some.begin(), some.end());
  }
  MotionBenchReport report = finishReport("mbm_ur5", options, std::move(trials), planners);
  report.colliding_ends = std::move(colliding);
  report.median_load_ms = percentile(load_ms, 0.5);
  report.worlds_built = static_cast<int>(build_ms.size());
  report.median_world_build_ms = percentile(build_ms, 0.5);
  for (double ms : load_ms) report.total_load_ms += ms;
  report.references.push_back(vampUr5Reference());
  return report;
}

HeldPart workcellHeldPart(const Scene& scene, const CollisionWorld& world) {
  const Body* part = scene.findBody("A");
  HANDEY_THROW_UNLESS(part != nullptr && part->role == BodyRole::Part && part->geometry,
                      scene.source, "bodies", "the workcell has no part 'A' to hold");
  const Eigen::Vector3d centre = part->pose * part->geometry->bounds().center();
  // Approach straight down (z of the gripper along -z of A), jaws along A's y axis.
  Pose grip = Pose::Identity();
  grip.linear() = part->pose.linear() * Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).matrix();
  grip.translation() = centre;
  const Pose tool = grip * world.gripper().gripPointInTool().inverse();
  return HeldPart{"A", tool.inverse() * part->pose};
}

std::vector<MotionRequest> workcellQueries(const Scene& scene, const CollisionWorld& world,
                                           int count, std::uint64_t seed, bool held) {
  HANDEY_THROW_UNLESS(count >= 0, "", "count", "must be >= 0, got " + std::to_string(count));
  std::optional<HeldPart> part;
  if (held) part = workcellHeldPart(scene, world);
  const ArmModel& arm = world.arm();
  const Eigen::VectorXd lower = arm.lowerLimits(), upper = arm.upperLimits();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr int kAttempts = 100000;
  auto sample = [&]() {
    Eigen::VectorXd q(arm.dof());
    for (int attempt = 0; attempt < kAttempts; ++attempt) {
      for (int j = 0; j < arm.dof(); ++j) q[j] = lower[j] + unit(rng) * (upper[j] - lower[j]);
      if (!world.check(q, -1.0, part).collision) return q;
    }
    throw InputError(
        scene.source, held ? "held" : "robot",
        "no collision-free configuration in " + std::to_string(kAttempts) + " random samples");
  };
  std::vector<MotionRequest> queries;
  for (int i = 0; i < count; ++i) {
    MotionRequest r;
    r.start = sample();
    r.goal = sample();
    r.held = part;
    r.seed = seed + static_cast<std::uint64_t>(i);
    queries.push_back(std::move(r));
  }
  return queries;
}

MotionBenchReport runMotionQueries(const std::string& benchmark, const CollisionWorld& world,
                                   const std::vector<MotionRequest>& queries,
                                   const std::vector<NamedPlanner>& planners,
                                   const MotionBenchOptions& options,
                                   const std::function<void(const std::string&)>& progress) {
  std::vector<MotionTrial> trials;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    MotionRequest request = queries[i];
    request.time_limit_s = options.time_limit_s;
    std::vector<MotionTrial> some =
        runMotionProblem(benchmark, static_cast<int>(i), world, request, planners, options);
    if (progress) {
      std::ostringstream line;
      line << "[" << (i + 1) << "/" << queries.size() << "]";
      for (const MotionTrial& t : some) {
        line << "  " << t.planner << ": " << (t.success ? "ok" : toString(t.status)) << " "
             << fixed(t.time_ms, 2) << " ms";
      }
      progress(line.str());
    }
    trials.insert(trials.end(), some.begin(), some.end());
  }
  return finishReport(benchmark, options, std::move(trials), planners);
}

std::string motionBenchTable(const MotionBenchReport& report) {
  std::ostringstream out;
  const int problems = report.planners.empty() ? 0 : report.planners.front().overall.problems;
  out << "motion benchmark " << report.benchmark << ": " << problems << " problems, time limit "
      << shortNumber(report.options.time_limit_s) << " s, paths re-checked at "
      << shortNumber(1000.0 * report.options.validation_resolution) << " mm\n";
  out << std::left << std::setw(18) << "planner" << std::setw(24) << "scenario" << std::setw(18)
      << "success" << std::right << std::setw(10) << "median ms" << std::setw(10) << "p95 ms"
      << std::setw(12) << "med ok ms" << std::setw(10) << "path rad" << std::setw(9) << "invalid"
      << std::setw(6) << "late"
      << "\n";
  for (const PlannerSummary& p : report.planners) {
    for (const auto& [scenario, stats] : p.by_scenario) statsRow(out, p.planner, scenario, stats);
    statsRow(out, p.planner, "all", p.overall);
  }
  if (!report.colliding_ends.empty() || report.benchmark == "mbm_ur5") {
    out << "start or goal in collision in our world: " << report.colliding_ends.size() << "\n";
    for (const std::string& c : report.colliding_ends) out << "  " << c << "\n";
  }
  if (report.total_load_ms > 0.0) {
    out << "problem loading (YAML + world): median " << fixed(report.median_load_ms, 2)
        << " ms, total " << fixed(report.total_load_ms / 1000.0, 2) << " s; " << report.worlds_built
        << " worlds built (median " << fixed(report.median_world_build_ms, 1)
        << " ms), the others moved\n";
  }
  for (const PublishedReference& r : report.references) {
    out << "published, for context: " << r.source << " on " << r.hardware << ": median planning "
        << shortNumber(r.median_planning_us / 1000.0) << " ms, median total "
        << "with simplification " << shortNumber(r.median_total_us / 1000.0) << " ms, p95 total "
        << shortNumber(r.p95_total_us / 1000.0) << " ms\n";
  }
  return out.str();
}

std::string motionBenchJson(const MotionBenchReport& report, bool per_trial) {
  Json planners = Json::array();
  for (const PlannerSummary& p : report.planners) {
    Json by_scenario = Json::object();
    for (const auto& [scenario, stats] : p.by_scenario) by_scenario[scenario] = statsJson(stats);
    planners.push_back(
        {{"planner", p.planner}, {"overall", statsJson(p.overall)}, {"by_scenario", by_scenario}});
  }
  Json references = Json::array();
  for (const PublishedReference& r : report.references) {
    references.push_back({{"source", r.source},
                          {"hardware", r.hardware},
                          {"median_planning_us", r.median_planning_us},
                          {"median_total_us", r.median_total_us},
                          {"p95_total_us", r.p95_total_us}});
  }
  Json scenarios = Json::array();
  for (const std::string& s : report.scenarios) scenarios.push_back(s);
  Json colliding = Json::array();
  for (const std::string& c : report.colliding_ends) colliding.push_back(c);
  Json result = {{"benchmark", report.benchmark},
                 {"time_limit_s", report.options.time_limit_s},
                 {"validation_resolution", report.options.validation_resolution},
                 {"seed", report.options.seed},
                 {"scenarios", scenarios},
                 {"planners", planners},
                 {"colliding_ends", colliding},
                 {"median_load_ms", report.median_load_ms},
                 {"total_load_ms", report.total_load_ms},
                 {"worlds_built", report.worlds_built},
                 {"median_world_build_ms", report.median_world_build_ms},
                 {"references", references}};
  if (per_trial) {
    Json trials = Json::array();
    for (const MotionTrial& t : report.trials) {
      Json j = {{"scenario", t.scenario},
                {"index", t.index},
                {"planner", t.planner},
                {"status", toString(t.status)},
                {"success", t.success},
                {"invalid_path", t.invalid_path},
                {"late", t.late},
                {"time_ms", t.time_ms},
                {"planner_time_ms", t.planner_time_ms},
                {"path_length", t.path_length},
                {"waypoints", t.waypoints}};
      if (!t.produced_by.empty()) j["produced_by"] = t.produced_by;
      if (!t.reason.empty()) j["reason"] = t.reason;
      trials.push_back(j);
    }
    result["trials"] = trials;
  }
  return formatJson(result);
}

}  // namespace handey
