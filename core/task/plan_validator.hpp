#pragma once
// Independent re-check of a plan (issue 9, point 3): simulates the world along the plan's
// operations and checks every move (joint limits, continuity, gripper state, collisions at the
// collision module's resolution with the held part attached, timing within the velocity
// limits), every gripper and affix/unfix operation, and that each step's part ends where the
// task's relations put it. Uses none of the planner's bookkeeping.

#include <string>
#include <vector>

#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

class CollisionWorld;

struct ValidationOptions {
  /// Segment resolution (m): the default of SegmentQuery, the collision module's.
  double resolution = 0.005;
  /// Clearance beyond this is reported as this value (m).
  double clearance_limit = 0.05;
  /// Where a part must end, and how exactly affix and unfix must match (m, rad).
  double position_tolerance = 0.0005;
  double angle_tolerance = 0.05 * 3.14159265358979323846 / 180.0;
  /// A collision world of the same scene to use instead of building one (saves the build
  /// when the caller has one). Its body poses are moved while validating and restored after;
  /// it must not be queried by others meanwhile.
  CollisionWorld* world = nullptr;
};

struct ValidationReport {
  bool ok = false;
  /// One sentence per problem, naming the operation: "op 12 (move, to the goal): segment 3
  /// collides: link4 / B at t = 0.41".
  std::vector<std::string> problems;
  int moves_checked = 0;
  int segments_checked = 0;
  /// Smallest clearance over every move's waypoints (m, capped at clearance_limit; at a
  /// move's ends within kContactReach the listed contact bodies are left out of it).
  double min_clearance = 0.0;
};

/// Validates `plan` against `scene` (the world before the plan) and `task` (the plan's task
/// file, loaded by the caller). Problems in the plan are reported, never thrown; throws
/// InputError only for bad input outside the plan (a scene without robot, a task naming a part
/// the scene does not have).
ValidationReport validatePlan(const Scene& scene, const Task& task, const Plan& plan,
                              const ValidationOptions& options = {});

}  // namespace handey
