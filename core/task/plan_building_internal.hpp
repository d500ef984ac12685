#pragma once
// Pieces of plan making that the interpreter (whole tasks) and the partially automatic
// requests (portions of one) share: straight tool lines through IK, timed move operations,
// and the collision checks of a path, including a move that ends in contact. Internal to
// core/task.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/cell/workcell.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/pose.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/ik.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene.hpp"

namespace handey::plan_building {

using Path = std::vector<Eigen::VectorXd>;

/// What one request plans with, the same for a whole task (each step) and for a portion of
/// one: the world it plans in (a state of the model), the model's collision world in that
/// state (a copy: the request moves bodies in it alone), the arm's solvers and limits from the
/// model.
struct Workspace {
  Workspace(const WorkcellPtr& model, const Scene& world)
      : Workspace(model, model->stateOf(world), world) {}
  Workspace(const WorkcellPtr& model, const CellState& state, const Scene& world)
      : model(model),
        world(world),
        collision(model->in(state, model->collision())),
        ik(model->ik()),
        gripper(model->gripper()),
        vmax(velocityLimits(model->arm())),
        amax(accelerationLimits(model->arm())),
        mount_inverse(world.gripper.mount_pose.inverse()) {}

  const ArmModel& arm() const { return model->arm(); }
  /// The tool link's pose that puts the gripper frame at `gripper_world`.
  Pose toolAt(const Pose& gripper_world) const { return gripper_world * mount_inverse; }

  WorkcellPtr model;
  Scene world;  ///< the planner's belief: parts where they were located or left
  CollisionWorld collision;
  IkSolverPtr ik;
  Gripper gripper;
  Eigen::VectorXd vmax, amax;
  Pose mount_inverse;
};

/// The IK branch of `tool` nearest `near` (largest joint difference), or nothing.
std::optional<Eigen::VectorXd> nearestBranch(const IkSolver& ik, const Pose& tool,
                                             const Eigen::VectorXd& near);

/// The tool moved in a straight line from its pose at q0 to `target`: configurations every
/// 10 mm (and the end) on the branch continued from q0, sampled every 5 mm and 2 degrees with
/// no joint jumping more than 0.2 rad between samples; nothing when IK breaks off.
std::optional<Path> toolLine(const ArmModel& arm, const IkSolver& ik, const Eigen::VectorXd& q0,
                             const Pose& target);

/// A move operation along `path` (repeated waypoints dropped), timed by the trapezoidal
/// profile within the velocity and acceleration limits.
PlanOp timedMove(int step, const std::string& purpose, Path path, const std::string& planner,
                 double opening, const std::optional<HeldPart>& held,
                 std::vector<std::string> contacts, const Eigen::VectorXd& vmax,
                 const Eigen::VectorXd& amax);

/// The first collision along the path, segment by segment ("X hits Y"), with the bodies in
/// `ignore` left out; nothing when it is free.
std::optional<std::string> firstCollision(const CollisionWorld& world, const Path& path,
                                          double opening, const std::optional<HeldPart>& held,
                                          const std::vector<std::string>& ignore = {});

/// A straight move one of whose ends (the last waypoint when `contact_at_end`, else the first)
/// has the held part touching `contacts`, checked at 5 mm by the contact rule
/// (core/task/contact_rule.hpp) against the bodies of `scene` where `world` has them;
/// `end_window` false: the part only slides along them, with no free overlap at that end.
/// Nothing, with `why`, on a collision.
std::optional<Path> contactMove(const CollisionWorld& world, const Scene& scene, Path path,
                                double opening, const std::optional<HeldPart>& held,
                                const std::vector<std::string>& contacts, bool contact_at_end,
                                std::string* why, bool end_window = true);

/// The last part of a placement (m), covered as a guarded move into contact at kGuardedSpeed
/// of the arm's velocity and acceleration limits.
constexpr double kGuardedInsert = 0.005;
constexpr double kGuardedSpeed = 0.1;

/// How far the part that is put down at `target` keeps, at the top of its descent, above the
/// bodies it will touch there (m): the descent starts clear of a wall or a channel, not flush
/// with its top, where a part held a tenth of a millimetre off would already touch it.
constexpr double kAboveClearance = 0.003;

/// The height (m) above `target` at which the descent of `part` starts: `pre_distance`, or
/// more (in steps of 5 mm) until the part there, moved kAboveClearance down and kAboveClearance
/// to either side along x and y, meets none of `contacts` (bodies of `scene`, their meshes): the
/// descent into a channel the part fits starts above its walls. Where that takes more than
/// 0.3 m (a wall taller than that beside the goal), pre_distance.
double descentHeight(const Scene& scene, const std::string& part, const Pose& target,
                     const std::vector<std::string>& contacts, double pre_distance);

}  // namespace handey::plan_building
