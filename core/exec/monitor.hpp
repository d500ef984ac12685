#pragma once
// The monitoring mode (paper section 5): while an operator teleoperates,
// the system watches the arm against the task's goal and raises alarms early, with a severity,
// an explanation and the time, and clears them when the cause is gone. Examples: the grasp in
// hand does not permit the assembly; no arm configuration puts the held part at its final
// place; no collision-free path to the goal from here; near a joint limit or a singularity;
// clearance below a threshold; a part left where the range finder cannot see it.
//
// The same Monitor serves `handey-cli monitor` (a teleoperation log replayed) and the
// workstation's monitoring panel (live samples).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/cell/workcell.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// One instant of teleoperation: the arm's joints and the gripper's opening (m).
struct TeleopSample {
  double time = 0.0;  ///< seconds
  Eigen::VectorXd q;
  double opening = 0.0;
};

/// Reads a teleoperation log: one JSON object a line, {"time": s, "q": [...], "gripper": m}
/// (blank lines skipped; times non-decreasing). Throws InputError naming the file, the line
/// ("line 12") and the field for malformed JSON, unknown keys, NaN, a wrong joint count (when
/// `dof` > 0) or time running backwards.
std::vector<TeleopSample> readTeleopLog(const std::string& path, int dof = 0);

/// The plan's operations as an operator would teleoperate them, sampled every `period` s: each
/// move along its timing, the opening as the open and close operations set it (a demo log, a
/// rehearsal of a plan in monitoring mode, a benchmark's input). Starts at `start`, `opening`.
std::vector<TeleopSample> teleopFromPlan(const Plan& plan, const Eigen::VectorXd& start,
                                         double opening, double period = 0.05);

enum class AlarmKind {
  Collision,            ///< arm, gripper or held part in contact with a modelled body
  LowClearance,         ///< closer than the threshold to a modelled body
  NearJointLimit,       ///< a joint within the margin of a limit
  OutsideJointLimits,   ///< a sample beyond a joint limit (the sample is not taken)
  NearSingularity,      ///< the Jacobian's smallest singular value below the threshold
  GraspBlocksAssembly,  ///< at the final place the gripper would be inside the assembly
  NoIkAtGoal,           ///< no collision-free arm configuration at the final place, this grasp
  NoPathToGoal,         ///< no collision-free path from here to above the final place
  PartOutOfView,        ///< a part left outside the range finder's view
  /// The robot controller's link dropped: where the arm is and what it holds are unknown
  /// (raised by the workstation's robot connection, not by the Monitor's evaluation).
  RobotStateUnknown,
};
/// "collision", "low_clearance", "near_joint_limit", "outside_joint_limits",
/// "near_singularity", "grasp_blocks_assembly", "no_ik_at_goal", "no_path_to_goal",
/// "part_out_of_view", "robot_state_unknown".
const char* toString(AlarmKind kind);

enum class AlarmSeverity { Info, Warning, Critical };
const char* toString(AlarmSeverity severity);  ///< "info", "warning", "critical"

struct Alarm {
  AlarmKind kind = AlarmKind::Collision;
  AlarmSeverity severity = AlarmSeverity::Warning;
  std::string subject;  ///< what it is about: a part, a joint ("joint 3"), a body pair
  std::string message;  ///< the explanation in words
  double raised_at = 0.0;
};

struct AlarmEvent {
  enum class Type { Raised, Cleared };
  Type type = Type::Raised;
  double time = 0.0;
  Alarm alarm;  ///< as raised (a cleared event repeats it)
};

struct MonitorOptions {
  double clearance_threshold = 0.02;    ///< m
  double joint_limit_margin = 0.0873;   ///< rad (5 degrees)
  double singularity_threshold = 0.02;  ///< smallest singular value of the 6 x n Jacobian
  /// The path check: a planner call gets this much time; a found path is kept and reused
  /// while the arm can still join it with a straight free segment.
  double path_time_limit_s = 0.2;
  double pre_distance = 0.05;  ///< the path's goal is this far above the final place (m)
  /// A part released farther than this from where it was is checked for visibility (m).
  double moved_distance = 0.005;
  /// Keep a found path and answer from it while it can be joined (off: plan at every
  /// evaluation, the worst case a benchmark measures).
  bool keep_path = true;
  std::uint64_t seed = 1;
  /// The workcell model the monitored scene is a state of (the window's): its arm and
  /// collision worlds are used instead of re-reading the URDF and building them.
  WorkcellPtr model;
  /// The session's stop (the operator ends the monitoring, a deadline), handed to the path
  /// searches: a search it stops gives no verdict and raises no "no path" alarm.
  StopCondition stop;
};

/// Counts, for benchmarks and tests.
struct MonitorStats {
  int evaluations = 0;
  int goal_checks = 0;   ///< IK and assembly checks (once per grasp)
  int path_plans = 0;    ///< planner calls
  int path_reuses = 0;   ///< evaluations answered by the kept path
  int path_stopped = 0;  ///< path searches the stop ended (no verdict)
  /// Over every evaluation: the total and the phases "model", "contacts", "joints", "goal",
  /// "visibility" (ms).
  StageTiming timing;
};

class Monitor {
 public:
  /// Watches `scene` (the operator's model of the cell) for the goal of `task`: the first step
  /// whose part is not yet at its final place. Throws InputError for a task that does not fit
  /// the scene or whose relations are inconsistent.
  Monitor(const Scene& scene, const Task& task, const MonitorOptions& options = {});
  ~Monitor();
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  /// Takes one sample: moves the model (the gripper closing on a part grips it, opening
  /// releases it), evaluates every alarm, and returns what was raised and cleared, in that
  /// order. Samples must come in time order. Throws InputError for a sample of the wrong size
  /// or with NaN.
  std::vector<AlarmEvent> update(const TeleopSample& sample);

  /// The alarms active after the last update, most severe first.
  const std::vector<Alarm>& active() const { return active_; }
  /// The model as the samples left it (arm state, held part, part poses).
  const Scene& world() const;
  /// The task step watched now (-1 when every step's part is at its final place).
  int currentStep() const { return step_; }
  /// A's final place in the world for the current step.
  const Pose& goal() const { return goal_; }
  const MonitorStats& stats() const { return stats_; }

 private:
  struct Impl;
  struct Sample;
  void solveGoal();
  std::vector<Alarm> evaluate(const TeleopSample& sample);
  // The steps of evaluate(), in order.
  bool moveModel(Sample& s);
  void checkContacts(Sample& s) const;
  void checkJoints(Sample& s) const;
  void checkGoal(Sample& s);
  void warnGraspAround(Sample& s);
  void checkVisibility(Sample& s);

  std::unique_ptr<Impl> impl_;
  Task task_;
  MonitorOptions options_;
  int step_ = 0;
  Pose goal_ = Pose::Identity();
  std::vector<Alarm> active_;
  MonitorStats stats_;
};

}  // namespace handey
