#pragma once
// One entry point for gross motion: checks the request, runs the chosen planner
// (the paper's 3+3 planner, "handey", or an OMPL planner, "ompl:NAME"), falls back to OMPL
// when the 3+3 assumption fails, re-checks every returned segment with the full model and
// times the path within the joints' velocity and acceleration limits.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/planning/motion_types.hpp"
#include "core/planning/time_parameterization.hpp"

namespace handey {

struct MotionOptions {
  /// "handey" (3+3, the default) or "ompl:NAME" with NAME one of omplPlannerNames().
  std::string planner = "handey";
  /// With "handey": when the 3+3 planner fails (its assumption does not hold, or no path),
  /// the rest of the time goes to this OMPL planner. Empty: no fallback. SBL (bidirectional,
  /// lazy: a tree's edges are checked only when the trees meet) with a short range finds the
  /// narrow openings the 3+3 planner's wrist box cannot pass (a cage's slots, shelves) far
  /// more often than RRTConnect: on the MotionBenchMaker cage problems 100 % against 13 %
  /// within 1 s (measured, first 30 problems).
  std::string fallback = "ompl:SBL";
  /// The fallback's range (OmplOptions::range, radians in joint space); 0: OMPL's default (a
  /// fifth of the joint space's extent, 3.1 rad for a UR5, which makes SBL fail in a cage).
  double fallback_range = 0.25;
  /// The final re-check of every returned path samples at this Cartesian resolution (metres)
  /// when it is finer than the request's: a planner's own checks at the request's 5 mm can
  /// miss a graze of a thin object that a 2 mm check finds (the MotionBenchMaker runner's
  /// re-check). A path failing it is not returned: the fallback runs, and a fallback path
  /// failing it makes the fallback run again on another seed (request.seed + 1, + 2, + 3) in
  /// the time left. 0: the request's resolution.
  double final_resolution = 0.002;
  /// URDFs give no acceleration limits: each joint's is this many times its velocity limit
  /// (rad/s^2 per rad/s).
  double acceleration_per_velocity = 2.0;
};

struct PlannedMotion {
  MotionResult result;  ///< status, planner that produced the path, reason
  TimedPath timed;      ///< meaningful when solved
  /// Each planner tried, in order, with its status and reason (a fallback shows both).
  std::vector<MotionResult> attempts;
  double duration_s() const { return timed.duration(); }
};

/// Planner names planMotion accepts: "handey" and "ompl:NAME" for every OMPL planner.
std::vector<std::string> motionPlannerNames();

/// Plans a collision-free motion. Throws InputError for bad input: a joint vector of the
/// wrong length or with NaN (field "start" / "goal"), outside the joint limits (naming the
/// joint), an unknown planner name (field "planner"), a time limit that is not positive.
/// A start or goal in collision is not an error: status StartInCollision / GoalInCollision
/// with the colliding pair named.
PlannedMotion planMotion(const CollisionWorld& world, const MotionRequest& request,
                         const MotionOptions& options = {});

/// The joints' velocity limits and the accelerations derived from them (see MotionOptions).
Eigen::VectorXd velocityLimits(const ArmModel& arm);
Eigen::VectorXd accelerationLimits(const ArmModel& arm, const MotionOptions& options = {});

/// The first segment of the path that collides when checked with the full model at
/// `resolution` (world.checkSegment; 0: request.resolution), or -1 when every segment is free.
int firstCollidingSegment(const CollisionWorld& world, const std::vector<Eigen::VectorXd>& path,
                          const MotionRequest& request, SegmentReport* report = nullptr,
                          double resolution = 0.0);

}  // namespace handey
