#pragma once
// Full six-dimensional sampling planners (OMPL's geometric planners, RRTConnect by default)
// over the arm's joint space and one collision world: the back-up of the paper's 3+3 planner.
// OMPL stays behind this header; the result names the planner as "ompl:<Name>".

#include <functional>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/planning/motion_types.hpp"

namespace handey {

/// The planner names planOmpl accepts, RRTConnect first (the default).
std::vector<std::string> omplPlannerNames();

struct OmplOptions {
  std::string planner = "RRTConnect";  ///< one of omplPlannerNames()
  /// Shortcut the path (OMPL's PathSimplifier: vertex reduction, shortcuts, close vertices
  /// collapsed; no B-spline, which would multiply the waypoints) in the time left.
  bool simplify = true;
  /// The planner's "range" (longest motion added in one step, radians in joint space); 0 keeps
  /// OMPL's default (a fifth of the joint space's extent). Ignored by planners without one
  /// (PRM, PDST).
  double range = 0.0;
  /// Check the straight segment start-goal before running the planner, and return it when it
  /// is free. Off by default, so that "ompl:RRTConnect" measures OMPL's planner as it is.
  bool try_direct = false;
  /// Polled by the search (by two threads at once for PRM); returning true stops it (status
  /// NoPath, reason "cancelled").
  std::function<bool()> cancelled;
};

/// Plans from request.start to request.goal in the world with the named OMPL planner.
/// States are valid when world.check (request.opening, request.held, request.ignore_bodies)
/// finds no collision; motions are checked with world.checkSegment at request.resolution, and
/// every segment of the returned path has passed that check. Planners stop at their first
/// exact solution or at request.time_limit_s (wall clock, simplification included).
///
/// Reproducible: every random choice of the planner and the simplifier derives from
/// request.seed (state samplers, the planner's own generator, the KPIECE discretizations'
/// and STRIDE's tree's generators are re-seeded; the nearest-neighbour structures' pivot
/// choice is not, but their answers are exact), so the same request gives the same path in any
/// process, whatever ran before — except PRM, whose roadmap grows while a second thread looks
/// for a solution, and any run cut short by the time limit.
///
/// Returns Solved with the path (start .. goal), StartInCollision / GoalInCollision with the
/// pair, OutOfLimits naming the joint, or NoPath ("no path found within X s by
/// ompl:RRTConnect"). stats: collision_checks (configurations checked in all), state_checks,
/// segment_checks, samples, waypoints_raw (before simplification), waypoints, setup_ms (start
/// and goal checks, OMPL set up), plan_ms, simplify_ms, seed.
///
/// Throws InputError for an unknown planner (field "planner", listing the known ones), start
/// or goal of the wrong size or with NaN (field "start" / "goal"), a time limit, resolution or
/// range that is not a positive finite number (0 allowed for range), and an unknown held part
/// or ignored body (as CollisionWorld::check does).
MotionResult planOmpl(const CollisionWorld& world, const MotionRequest& request,
                      const OmplOptions& options = {});

}  // namespace handey
