#pragma once
// The partially automatic mode (paper section 5): the operator asks for a
// portion of a task and the system plans just that, from the arm's current state, as a Plan
// (handey-plan/1) that the workstation previews, approves and executes like a full plan, leaving
// the rest to the operator: align an axis of the tool with an axis of a part (the paper's drill),
// bring the hand to the approach pose of a chosen grasp, move the held part to its final
// location, put the held part down at a regrasp placement.
//
// A request that cannot be planned (no IK, no path, an invalid grasp) gives a Plan with status
// Failed, the stage and the reason; bad input (unknown part, face, edge or index, NaN) throws
// InputError naming the field.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "core/cell/workcell.hpp"
#include "core/common/pose.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct PartialOptions {
  std::uint64_t seed = 1;            ///< motion planning
  double motion_time_limit_s = 1.0;  ///< per gross motion
  double pre_distance = 0.05;        ///< above a place, and back along a grasp's approach (m)
  double lift = 0.03;                ///< straight up first when the held part rests on something
  /// The workcell model the request's scene is a state of (the window's): its arm and worlds
  /// are used instead of building them; null, or one the scene does not fit: built.
  WorkcellPtr model;
  /// The caller's stop (the operator's cancel, a deadline), handed to every motion search: a
  /// request it stops fails with failed_stage "cancelled" or "timeout".
  StopCondition stop;
};

/// A line: a point and a direction (made unit by the requests), in some frame.
struct Axis {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
};

/// The normal through face `face`'s centroid (outward), in the part's frame. Throws InputError
/// (field "face") for an index out of range and (field "part") for an unknown body.
Axis faceAxis(const Scene& scene, const std::string& part, int face);
/// The line of edge `edge` (from p0 towards p1), in the part's frame. InputError as above.
Axis edgeAxis(const Scene& scene, const std::string& part, int edge);

struct AlignRequest {
  Axis tool_axis;    ///< in the tool link frame (e.g. a drill held in the gripper)
  std::string part;  ///< B: a modelled body of the scene
  Axis part_axis;    ///< in B's frame (faceAxis, edgeAxis or any line)
  /// The tool's point ends this far from the part's point along the part axis direction (m).
  double standoff = 0.0;
  /// true: the tool axis points against the part axis (a drill into a face along its outward
  /// normal); false: the same way.
  bool facing = true;
};

/// The tool link pose that puts the tool axis on the target line (world frame; target
/// direction already as the tool must point), turning the tool now by the smallest rotation,
/// then by `turn` (rad) about the line. Exposed for tests and the GUI's preview.
Pose alignedToolPose(const Pose& tool_now, const Axis& tool_axis, const Axis& target_world,
                     double turn = 0.0);

/// Aligns the tool axis with the part axis: the rotation about the axis nearest the current
/// one first, then turned by 15 degree steps either way when that pose has no collision-free IK;
/// IK nearest the current q and a gross motion there. One move, "align".
Plan planAlign(const Scene& scene, const AlignRequest& request, const PartialOptions& options = {});

/// The grasps of `part` at its current pose that planApproachToGrasp indexes: the grasp
/// planner with every modelled body as an obstacle, the task's goal back-projected when `task`
/// is given (step: the step placing `part` when -1), reachability by IK (the model's solver when
/// the scene is a state of `model`, else the scene's arm loaded).
GraspReport partialGrasps(const Scene& scene, const std::string& part, const Task* task = nullptr,
                          int step = -1, const WorkcellPtr& model = nullptr);

/// The tool link pose where the approach to grasp `g` of the part at `part_pose` starts: the
/// grip point backed off `pre_distance` along the gripper's approach direction.
Pose graspApproachToolPose(const Scene& scene, const Grasp& grasp, const Pose& part_pose,
                           double pre_distance);

/// Brings the hand, opened for it, to the approach pose of grasp `grasp` (index into
/// partialGrasps(...).grasps). Throws InputError (field "grasp") for an index out of range;
/// an invalid grasp is a failed plan with its rejection.
Plan planApproachToGrasp(const Scene& scene, const std::string& part, int grasp,
                         const Task* task = nullptr, int step = -1,
                         const PartialOptions& options = {});

/// Moves the held part to its final location for task step `step` (-1: the step that places
/// it): above it, then straight in as the interpreter inserts, keeping it in the gripper; with
/// `release`, also open, let go and retreat. Ops belong to that task step.
Plan planToGoal(const Scene& scene, const Task& task, int step = -1, bool release = false,
                const PartialOptions& options = {});

/// Puts the held part down at regrasp placement `placement` (index into computePlacements of
/// the part) at the centre of the regrasp area's floor, turned by `phi` about the vertical
/// (default: the first phi of 10-degree steps at which it fits in the area and can be put
/// there), and releases it. Throws InputError for an index out of range (field "placement")
/// or a non-finite phi; an unstable placement or one that does not fit is a failed plan.
Plan planPutDown(const Scene& scene, int placement, std::optional<double> phi = std::nullopt,
                 const PartialOptions& options = {});

/// The validator for a portion of a task: every check validatePlan makes of the operations
/// (joint limits, continuity, gripper, affix and unfix, collisions, timing) and, with `task`,
/// that a step's part ends at its final pose; but not the checks of a whole task that a portion
/// does not meet: every step has operations, nothing held at the end. Without `task` the ops
/// must all belong to step 0 (as the requests without a task make them). `model`: the workcell
/// model the scene is a state of, when the caller has one.
ValidationReport validatePartialPlan(const Scene& scene, const Plan& plan,
                                     const Task* task = nullptr,
                                     const ValidationOptions& options = {},
                                     const WorkcellPtr& model = nullptr);

}  // namespace handey
