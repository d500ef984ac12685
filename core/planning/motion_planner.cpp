#include "core/planning/motion_planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/planning/ompl_planner.hpp"
#include "core/planning/three_plus_three.hpp"

namespace handey {

namespace {

using Clock = std::chrono::steady_clock;

// Runs of the fallback after the first whose path failed the final check.
constexpr int kFallbackRetries = 3;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void checkJoints(const ArmModel& arm, const Eigen::VectorXd& q, const std::string& field) {
  HANDEY_THROW_UNLESS(
      q.size() == arm.dof(), "", field,
      "expected " + std::to_string(arm.dof()) + " joint values, got " + std::to_string(q.size()));
  for (int i = 0; i < q.size(); ++i) {
    HANDEY_THROW_UNLESS(std::isfinite(q[i]), "", field + "[" + std::to_string(i) + "]",
                        "joint value is not finite");
  }
  for (int i = 0; i < q.size(); ++i) {
    const Joint& joint = arm.joints()[static_cast<size_t>(i)];
    HANDEY_THROW_UNLESS(q[i] >= joint.lower - 1e-9 && q[i] <= joint.upper + 1e-9, "",
                        field + "[" + std::to_string(i) + "]",
                        "joint " + joint.name + " = " + shortNumber(q[i]) +
                            " is outside its limits [" + shortNumber(joint.lower) + ", " +
                            shortNumber(joint.upper) + "]");
  }
}

// "ompl:NAME" -> NAME, or "" when the name is not an OMPL one.
std::string omplName(const std::string& planner) {
  const std::string prefix = "ompl:";
  if (planner.rfind(prefix, 0) != 0) return "";
  return planner.substr(prefix.size());
}

void checkPlannerName(const std::string& planner, const std::string& field) {
  if (planner == "handey") return;
  const std::string name = omplName(planner);
  const std::vector<std::string> known = omplPlannerNames();
  if (!name.empty() && std::find(known.begin(), known.end(), name) != known.end()) return;
  std::string list;
  for (const std::string& n : motionPlannerNames()) list += (list.empty() ? "" : ", ") + n;
  throw InputError("", field, "unknown planner '" + planner + "' (known: " + list + ")");
}

MotionResult runPlanner(const CollisionWorld& world, const MotionRequest& request,
                        const std::string& planner, double range) {
  if (planner == "handey") return planThreePlusThree(world, request);
  OmplOptions ompl;
  ompl.planner = omplName(planner);
  ompl.range = range;
  return planOmpl(world, request, ompl);
}

}  // namespace

std::vector<std::string> motionPlannerNames() {
  std::vector<std::string> names{"handey"};
  for (const std::string& n : omplPlannerNames()) names.push_back("ompl:" + n);
  return names;
}

Eigen::VectorXd velocityLimits(const ArmModel& arm) {
  Eigen::VectorXd v(arm.dof());
  for (int i = 0; i < arm.dof(); ++i) v[i] = arm.joints()[static_cast<size_t>(i)].max_velocity;
  return v;
}

Eigen::VectorXd accelerationLimits(const ArmModel& arm, const MotionOptions& options) {
  return options.acceleration_per_velocity * velocityLimits(arm);
}

int firstCollidingSegment(const CollisionWorld& world, const std::vector<Eigen::VectorXd>& path,
                          const MotionRequest& request, SegmentReport* report, double resolution) {
  SegmentQuery query;
  query.resolution = resolution > 0.0 ? resolution : request.resolution;
  query.ignore_bodies = request.ignore_bodies;
  for (size_t k = 0; k + 1 < path.size(); ++k) {
    // Both ends of the first segment, then the far end of each: every configuration once.
    query.check_endpoints = true;
    const SegmentReport r =
        world.checkSegment(path[k], path[k + 1], request.opening, request.held, query);
    if (r.collision) {
      if (report) *report = r;
      return static_cast<int>(k);
    }
  }
  return -1;
}

PlannedMotion planMotion(const CollisionWorld& world, const MotionRequest& request,
                         const MotionOptions& options) {
  const auto t0 = Clock::now();
  const ArmModel& arm = world.arm();
  checkJoints(arm, request.start, "start");
  checkJoints(arm, request.goal, "goal");
  checkPlannerName(options.planner, "planner");
  if (!options.fallback.empty()) checkPlannerName(options.fallback, "fallback");
  HANDEY_THROW_UNLESS(std::isfinite(options.fallback_range) && options.fallback_range >= 0.0, "",
                      "fallback_range", "must be 0 (OMPL's default) or a positive range");
  HANDEY_THROW_UNLESS(std::isfinite(options.final_resolution) && options.final_resolution >= 0.0,
                      "", "final_resolution", "must be 0 (the request's) or a positive distance");
  HANDEY_THROW_UNLESS(std::isfinite(request.time_limit_s) && request.time_limit_s > 0.0, "",
                      "time_limit", "must be a positive number of seconds");
  HANDEY_THROW_UNLESS(std::isfinite(request.resolution) && request.resolution > 0.0, "",
                      "resolution", "must be a positive distance in metres");
  HANDEY_THROW_UNLESS(
      options.acceleration_per_velocity > 0.0 && std::isfinite(options.acceleration_per_velocity),
      "", "acceleration_per_velocity", "must be positive");

  PlannedMotion out;
  out.result.planner = options.planner;
  if (request.stop.stopNow()) {
    out.result.status = MotionStatus::NoPath;
    out.result.stage.finish(request.stop.status(), "stopped before planning");
    out.result.stage.timing.total_ms = msSince(t0);
    return out;
  }
  CollisionQuery query;
  query.ignore_bodies = request.ignore_bodies;
  const CollisionReport at_start = world.check(request.start, request.opening, request.held, query);
  const CollisionReport at_goal = world.check(request.goal, request.opening, request.held, query);
  auto inCollision = [&](MotionStatus status, const CollisionReport& r, const char* which) {
    out.result.status = status;
    if (!r.pairs.empty()) out.result.colliding_pair = r.pairs.front();
    out.result.stage.finish(StageStatus::NoSolution, std::string("the ") + which +
                                                         " configuration is in collision: " +
                                                         out.result.colliding_pair.first + " / " +
                                                         out.result.colliding_pair.second);
    out.result.stage.timing.total_ms = msSince(t0);
    return out;
  };
  if (at_start.collision) return inCollision(MotionStatus::StartInCollision, at_start, "start");
  if (at_goal.collision) return inCollision(MotionStatus::GoalInCollision, at_goal, "goal");

  std::vector<std::string> order{options.planner};
  if (options.planner == "handey" && !options.fallback.empty() &&
      options.fallback != options.planner) {
    order.push_back(options.fallback);
  }
  for (size_t i = 0; i < order.size(); ++i) {
    const std::string planner = order[i];  // a copy: a retry appends to `order`
    MotionRequest attempt = request;
    attempt.time_limit_s = request.time_limit_s - secondsSince(t0);
    if (attempt.time_limit_s <= 0.0 || request.stop.stopNow()) break;
    // A retry of the fallback samples anew.
    if (i > 1) attempt.seed = request.seed + static_cast<std::uint64_t>(i - 1);
    // The chosen planner as it is; the fallback with its own range.
    MotionResult r = runPlanner(world, attempt, planner, i > 0 ? options.fallback_range : 0.0);
    if (r.planner.empty()) r.planner = planner;
    if (r.solved()) {
      // Every path is re-checked here, whoever produced it: the planners' own checks are
      // not trusted with the robot.
      SegmentReport bad;
      const bool ends_match = !r.path.empty() && r.path.front().isApprox(request.start, 1e-9) &&
                              r.path.back().isApprox(request.goal, 1e-9);
      const double resolution = options.final_resolution > 0.0
                                    ? std::min(options.final_resolution, request.resolution)
                                    : request.resolution;
      const int k =
          ends_match ? firstCollidingSegment(world, r.path, request, &bad, resolution) : -2;
      if (k != -1) {
        r.status = MotionStatus::NoPath;
        r.stage.status = StageStatus::NoSolution;
        r.stage.reason = k == -2 ? "the planner's path does not join the start to the goal"
                                 : "the planner's path failed the final check at segment " +
                                       std::to_string(k) + " (" + bad.report.pairs.front().first +
                                       " / " + bad.report.pairs.front().second + ")";
        r.path.clear();
        // The final check is finer than the planners' own: the fallback, a sampling planner,
        // tries again with another seed in the time left.
        if (i > 0 && k >= 0 && i < 1 + static_cast<size_t>(kFallbackRetries)) {
          order.push_back(planner);
        }
      }
    }
    out.attempts.push_back(r);
    if (r.solved()) break;
  }

  out.result = out.attempts.empty() ? out.result : out.attempts.back();
  if (out.attempts.empty()) {
    out.result.status = MotionStatus::NoPath;
    const StageStatus stopped = request.stop.status();
    out.result.stage.finish(
        stopped != StageStatus::Ok ? stopped : StageStatus::NoSolution,
        stopped == StageStatus::Cancelled ? "cancelled before planning" : "no time left to plan");
  }
  if (out.result.solved()) {
    out.timed = parameterizeTrapezoidal(out.result.path, velocityLimits(arm),
                                        accelerationLimits(arm, options));
  } else if (out.attempts.size() > 1) {
    // Say why each planner failed.
    std::string reason;
    for (const MotionResult& a : out.attempts) {
      reason += (reason.empty() ? "" : "; ") + a.planner + ": " + a.stage.reason;
    }
    out.result.stage.reason = reason;
  }
  out.result.stage.timing.total_ms = msSince(t0);
  return out;
}

}  // namespace handey
