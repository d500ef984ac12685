#pragma once
// Independent re-check of a plan: simulates the world along the plan's operations and checks
// every move (joint limits, continuity, gripper state, collisions at the collision module's
// resolution with the held part attached, against the modelled bodies and the boxes of what
// the range finder saw at the step's sense, as the plan records them; timing within the
// velocity limits), every gripper and affix/unfix operation, and that each step's part ends
// where the task's relations put it (or a pose of the same solid, through the part's
// symmetries). Uses none of the planner's bookkeeping.

#include <string>
#include <utility>
#include <vector>

#include "core/cell/workcell.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct ValidationOptions {
  /// Segment resolution (m): the default of SegmentQuery, the collision module's.
  double resolution = 0.005;
  /// Clearance beyond this is reported as this value (m).
  double clearance_limit = 0.05;
  /// Where a part must end, and how exactly affix and unfix must match (m, rad).
  double position_tolerance = 0.0005;
  double angle_tolerance = 0.05 * 3.14159265358979323846 / 180.0;
  /// Re-simulation against the truth (a generated benchmark, where the scene holds every part
  /// where it really is and the clutter as obstacles): sense operations do not move the part to
  /// the located pose, and a close takes the part where it really is into the hand (its pose
  /// in the tool from the world, not the plan's affix), so every later move carries the part
  /// as it would really be held. Set position_tolerance and angle_tolerance to what the
  /// localizer can be expected to achieve.
  bool held_from_world = false;
  /// How deep the held part may reach into a body a move lists as a contact (the contact
  /// rule, core/task/contact_rule.hpp): kContactTolerance; a re-simulation against the truth
  /// allows what the localizer may be off by.
  double contact_tolerance = 0.0005;
  /// How far (m) a motion of a part may move its surface and still count as one of its
  /// symmetries (a pose of the same solid): the corner test of symmetryTransforms() within it,
  /// then the motion between the two poses by surfaceDeviation(); 0: exact symmetries only. A
  /// re-simulation against the truth allows what the range finder cannot resolve (a
  /// near-square box answered a quarter turn off, a chamfer 2 mm larger on a hidden side).
  double symmetry_tolerance = 0.0;
  /// false: a plan made in another world is not "stale" (the truth of a generated benchmark
  /// differs from the world planned in by design).
  bool check_fingerprint = true;
  /// Bodies whose clearance is reported apart (watched_clearance), sampled along every move at
  /// watched_resolution of travel, and whose collisions are listed in watched_hits.
  std::vector<std::string> watched_bodies;
  double watched_resolution = 0.01;
  /// Checked before each operation: a check it stops is not ok (unfinished, never "valid"),
  /// with the stage status Timeout or Cancelled.
  StopCondition stop;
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
  /// With ValidationOptions::watched_bodies: the smallest distance from anything that moves to
  /// one of them (capped at clearance_limit), the pair, and every collision with one.
  double watched_clearance = 0.0;
  /// Final poses accepted only through a near-symmetry within symmetry_tolerance (the part's
  /// surface where the relations put it, its frame turned): one sentence each, also in notes.
  std::vector<std::string> near_symmetries;
  std::pair<std::string, std::string> watched_pair;
  std::vector<std::string> watched_hits;
  /// With held_from_world: how far from the plan's belief each part was really held.
  std::vector<std::string> notes;
  /// Ok when valid; NoSolution when a problem was found (the reason: the first problem);
  /// Timeout or Cancelled when stopped before the last operation.
  StageReport stage;
};

/// Validates `plan` against `scene` (the world before the plan) and `task` (the plan's task
/// file, loaded by the caller). Problems in the plan are reported, never thrown; throws
/// InputError only for bad input outside the plan (a scene without robot, a task naming a part
/// the scene does not have).
ValidationReport validatePlan(const Scene& scene, const Task& task, const Plan& plan,
                              const ValidationOptions& options = {});
/// The same in a workcell model already built (the interpreter's, the window's): the
/// re-simulation moves the bodies in its own copy of the model's collision world, so the model
/// stays as it was and others may query it meanwhile.
ValidationReport validatePlan(const WorkcellPtr& model, const Task& task, const Plan& plan,
                              const ValidationOptions& options = {});
/// The same from `world`, a state of the model (the operator's world after a jog, the one a
/// partial request was planned in); a world that does not fit the model gets its own.
ValidationReport validatePlan(const WorkcellPtr& model, const Scene& world, const Task& task,
                              const Plan& plan, const ValidationOptions& options = {});

}  // namespace handey
