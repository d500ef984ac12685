#pragma once
// What every gross-motion planner is asked and answers: a start and a goal configuration over
// one collision world, and a joint path or the reason there is none. The planners (the
// paper's 3+3 planner, OMPL's) fill a MotionResult; planMotion() (motion_planner.hpp) checks
// the request, picks or falls back between them, re-checks the path and times it.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/contract.hpp"

namespace handey {

struct MotionRequest {
  Eigen::VectorXd start;
  Eigen::VectorXd goal;
  double opening = -1.0;         ///< gripper opening along the motion (negative: fully open)
  std::optional<HeldPart> held;  ///< the part carried, if any
  std::vector<std::string> ignore_bodies;  ///< scene bodies left out (e.g. the part to grasp)
  double time_limit_s = 1.0;               ///< wall-clock budget of the search
  std::uint64_t seed = 1;                  ///< every random choice derives from it
  /// Cartesian resolution of segment checks (SegmentQuery::resolution), metres.
  double resolution = 0.005;
  /// The caller's stop (its deadline, the operator's cancel), on top of time_limit_s: a
  /// search it stops reports NoPath with the stage status Timeout or Cancelled, apart from
  /// running out of the planner's own budget (NoSolution).
  StopCondition stop;
};

enum class MotionStatus {
  Solved,
  StartInCollision,  ///< colliding_pair names the pair
  GoalInCollision,   ///< colliding_pair names the pair
  OutOfLimits,       ///< reason names the joint
  NoPath,            ///< nothing found within the time limit (or stopped: see stage.status)
  AssumptionFailed,  ///< the 3+3 planner's assumption does not hold here (reason says why)
};
const char* toString(MotionStatus status);

struct MotionResult {
  MotionStatus status = MotionStatus::NoPath;
  std::string planner;  ///< "handey" (3+3), "ompl:RRTConnect", ...
  /// Waypoints from start to goal (both included); straight joint-space segments between.
  std::vector<Eigen::VectorXd> path;
  std::pair<std::string, std::string> colliding_pair;  ///< start/goal in collision
  /// Planner-specific counts for benchmarks (collision checks, samples, cells...).
  std::vector<std::pair<std::string, double>> stats;
  /// Ok when solved; NoSolution with the reason (empty when solved); Timeout or Cancelled when
  /// the request's stop ended the search. timing.total_ms: planning, simplification included.
  StageReport stage;

  bool solved() const { return status == MotionStatus::Solved; }
};

/// Sum of the joint-space Euclidean lengths of the path's segments (radians).
double jointPathLength(const std::vector<Eigen::VectorXd>& path);

}  // namespace handey
