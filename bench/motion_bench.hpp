#pragma once
// The gross-motion benchmarks: planners given as callbacks run over
// the MotionBenchMaker UR5 problems and over seeded random queries in the Figure-1 workcell,
// every planner on the same world in the same process; each returned path is re-checked here
// at a finer resolution than the planners use, and the runner reports per scenario and
// overall: success rate, median and 95th-percentile time, median joint-space path length.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/planning/motion_types.hpp"
#include "core/world/scene.hpp"

namespace handey {

using MotionPlannerFn = std::function<MotionResult(const CollisionWorld&, const MotionRequest&)>;

struct NamedPlanner {
  std::string name;  ///< as the report lists it ("handey", "ompl:RRTConnect", ...)
  MotionPlannerFn plan;
};

struct MotionBenchOptions {
  int per_scenario = 0;       ///< the first N problems of each scenario; 0: all
  double time_limit_s = 1.0;  ///< MotionRequest::time_limit_s of every problem
  /// A solved path slower than time_limit_s by more than this factor is a failure ("late").
  double late_factor = 1.0;
  /// Cartesian resolution (m) of the runner's own re-check of every returned path.
  double validation_resolution = 0.002;
  std::uint64_t seed = 1;              ///< problem i gets seed + i (MotionRequest::seed)
  std::vector<std::string> scenarios;  ///< MBM scenarios to run (empty: all)
  /// MBM: move the obstacles of the previous problem's world when moveMbmWorld allows it
  /// instead of building a new world (about a second each).
  bool reuse_worlds = true;
};

/// One planner on one problem.
struct MotionTrial {
  std::string scenario;
  int index = 0;        ///< the problem's index in its scenario (MBM) or the query's
  std::string planner;  ///< NamedPlanner::name
  MotionStatus status = MotionStatus::NoPath;
  bool success = false;          ///< solved, the path passes the re-check, within the limit
  bool invalid_path = false;     ///< solved but the re-check rejected the path (see reason)
  bool late = false;             ///< solved after time_limit_s x late_factor
  double time_ms = 0.0;          ///< wall clock around the call, measured by the runner
  double planner_time_ms = 0.0;  ///< MotionResult::time_ms
  double path_length = 0.0;      ///< jointPathLength, when solved
  int waypoints = 0;
  std::string produced_by;  ///< MotionResult::planner
  std::string reason;       ///< the planner's, or why the runner rejected the path
};

struct MotionStats {
  int problems = 0;
  int successes = 0;
  double success_rate = 0.0;
  int invalid_paths = 0;
  int late = 0;
  /// Over every trial, failures at the time they took (a planner that gives up fast is fast).
  double median_ms = 0.0;
  double p95_ms = 0.0;
  double median_ms_solved = 0.0;    ///< over the successes only
  double median_path_length = 0.0;  ///< over the successes (radians)
  double total_ms = 0.0;
};

struct PlannerSummary {
  std::string planner;
  MotionStats overall;
  std::vector<std::pair<std::string, MotionStats>> by_scenario;  ///< in scenario order
};

/// Published figures quoted beside ours for context (not measured here).
struct PublishedReference {
  std::string source;
  std::string hardware;
  double median_planning_us = 0.0;
  double median_total_us = 0.0;  ///< with simplification
  double p95_total_us = 0.0;
};
/// VAMP on the MotionBenchMaker UR5 problems, AMD Ryzen 9 7950X.
PublishedReference vampUr5Reference();

struct MotionBenchReport {
  std::string benchmark;  ///< "mbm_ur5", "workcell", "workcell_held"
  MotionBenchOptions options;
  std::vector<std::string> scenarios;  ///< in order of first appearance
  std::vector<PlannerSummary> planners;
  std::vector<MotionTrial> trials;
  /// Problems whose start or goal collides in our world ("scenario/index start: a/b").
  std::vector<std::string> colliding_ends;
  double median_load_ms = 0.0;  ///< reading a problem and getting its world (MBM)
  double total_load_ms = 0.0;
  int worlds_built = 0;                ///< MBM: worlds built anew (the others were moved)
  double median_world_build_ms = 0.0;  ///< MBM: building one world
  std::vector<PublishedReference> references;
};

/// Why the path does not solve the request, or "" when it does: it must start at the start and
/// end at the goal (within 1e-6 rad), hold finite vectors of the arm's size inside the joint
/// limits, and every segment must be free at `resolution` (CollisionWorld::checkSegment with
/// the request's opening, held part and ignored bodies).
std::string validateMotionPath(const CollisionWorld& world, const MotionRequest& request,
                               const std::vector<Eigen::VectorXd>& path, double resolution);

/// Runs every planner on one problem (in the order given) and re-checks each answer.
std::vector<MotionTrial> runMotionProblem(const std::string& scenario, int index,
                                          const CollisionWorld& world, const MotionRequest& request,
                                          const std::vector<NamedPlanner>& planners,
                                          const MotionBenchOptions& options);

/// Statistics of trials per planner (in the order given), per scenario and overall.
std::vector<PlannerSummary> summarizeMotionTrials(const std::vector<MotionTrial>& trials,
                                                  const std::vector<std::string>& planners,
                                                  const std::vector<std::string>& scenarios);
MotionStats motionStats(const std::vector<const MotionTrial*>& trials);

/// The MotionBenchMaker benchmark: `mbm_dir` is the mbm_ur5 folder (its problems and robot).
/// Problems are loaded one at a time, their world built once and shared by the planners.
/// `progress` (may be empty) gets one line per problem.
MotionBenchReport runMbmBench(const std::string& mbm_dir, const std::vector<NamedPlanner>& planners,
                              const MotionBenchOptions& options = {},
                              const std::function<void(const std::string&)>& progress = {});

/// `count` seeded random pairs of collision-free configurations inside the joint limits of the
/// scene's arm. With `held`, the part "A" is carried in a fixed grasp (the grip point at the
/// centre of A's bounding box, approaching straight down, jaws along A's y axis) and a
/// configuration where the held part collides is rejected too. Query i has seed + i. Throws
/// InputError when the scene has no part "A" (with held) or free configurations are too rare
/// to find.
std::vector<MotionRequest> workcellQueries(const Scene& scene, const CollisionWorld& world,
                                           int count, std::uint64_t seed, bool held);

/// The grasp workcellQueries uses for the held part: A's frame in the tool link frame.
HeldPart workcellHeldPart(const Scene& scene, const CollisionWorld& world);

/// The workcell benchmark over given queries (one scenario named `benchmark`), each run with
/// options.time_limit_s.
MotionBenchReport runMotionQueries(const std::string& benchmark, const CollisionWorld& world,
                                   const std::vector<MotionRequest>& queries,
                                   const std::vector<NamedPlanner>& planners,
                                   const MotionBenchOptions& options = {},
                                   const std::function<void(const std::string&)>& progress = {});

/// A text table for people: per planner and scenario success, median and 95th-percentile
/// times, path length; the published reference figures below.
std::string motionBenchTable(const MotionBenchReport& report);
/// The report as JSON text (formatJson); with `per_trial`, every trial too.
std::string motionBenchJson(const MotionBenchReport& report, bool per_trial = false);

}  // namespace handey
