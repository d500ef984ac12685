#pragma once
// Executes a plan on a robot: only with the operator's approval bound to
// that plan's content, only in the world the plan was made in, one operation after another,
// keeping the operator's world model (held part, part poses, robot state) up to date.

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "core/exec/robot_driver.hpp"
#include "core/robot/arm_model.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// The operator's approval of one plan: bound to its content by planDigest, so an approval
/// does not carry over to an edited or another plan.
struct Approval {
  std::string plan_digest;  ///< empty: not approved
};

/// The operator's act of approving the plan as it is now.
Approval approve(const Plan& plan);

/// How far the controller's joints (rad) and gripper opening (m) may be from the plan's start
/// (the world's state: the arm's joints, the opening, negative meaning fully open).
inline constexpr double kStartJointTolerance = 1e-3;
inline constexpr double kStartOpeningTolerance = 1e-3;

/// Why the controller is not where the plan starts, or "": its joints and opening against the
/// world's state within the tolerances, and, where the robot can tell, whether it holds a part
/// against the world's held part. execute() refuses the whole plan on a mismatch.
std::string controllerMismatch(const Scene& world, const ArmModel& arm, const RobotDriver& driver);

/// Why an approval by the 16-digit digest of earlier versions is refused, and why a plan file
/// whose scene fingerprint is one is (the words execute and the command line give).
std::string legacyApprovalText();
std::string legacyFingerprintText();

struct ExecutionReport {
  enum class Status {
    Completed,  ///< every operation executed
    Refused,    ///< nothing moved: not approved, approved for another plan, failed or stale plan
    Failed,     ///< the robot could not carry out an operation; the ones before it were executed
    Cancelled,  ///< the cancel flag was raised between operations
  };
  Status status = Status::Refused;
  std::string reason;  ///< why it did not complete ("" when it did)
  int ops_executed = 0;
  double time_s = 0.0;  ///< robot time: the executed moves' durations
  int depth_maps = 0;   ///< depth maps acquired by sense operations
  /// The parts affixed or unfixed, in the order they were first touched.
  std::vector<std::string> parts_moved;
  std::string driver;  ///< RobotDriver::name()
};
/// "completed", "refused", "failed", "cancelled".
const char* toString(ExecutionReport::Status status);

struct ExecuteOptions {
  /// Called after each executed operation with its index, the number of operations and it.
  std::function<void(int index, int count, const PlanOp& op)> progress;
  /// Checked before each operation; when true execution stops (status Cancelled).
  const std::atomic<bool>* cancel = nullptr;
  /// The world's arm, for the tool pose after a move; empty: loaded from the world's robot
  /// (kinematics only).
  ArmModelPtr arm;
};

/// Runs the plan's operations in order on `driver`, updating `world` (the operator's model,
/// which must be the world the plan was made in): moves set the robot state and tool pose,
/// open/close the gripper state, affix/unfix hold and release the part, sense acquires a depth
/// map and puts the part at the located pose. Refuses, moving nothing, when the approval's
/// digest is not planDigest(plan), the plan is not ok, or sceneFingerprint(world) is not the
/// plan's. Never throws for those; a driver error stops execution (status Failed).
ExecutionReport execute(const Plan& plan, const Approval& approval, Scene& world,
                        RobotDriver& driver, const ExecuteOptions& options = {});

}  // namespace handey
