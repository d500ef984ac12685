#pragma once
// The plan panel's logic: plans a task in a background thread with
// progress and cancel, plays the plan back (arm configuration, gripper opening, held part at
// any time), marks grasps and placements, and executes the plan on the simulated robot only
// after the operator approved it and while the world is the one it was made in.

#include <Eigen/Core>
#include <QElapsedTimer>
#include <QMetaType>
#include <QObject>
#include <QString>
#include <QStringList>
#include <QTimer>
#include <atomic>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/cell/workcell.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/robot_driver.hpp"
#include "core/robot/arm_model.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_playback.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"
#include "ui/controllers/background_job.hpp"

namespace handey {

/// An instant of the plan worth marking on the timeline and in the 3-D view (the playback's
/// marker, its label as the widgets show it).
struct PlanMarker {
  using Kind = PlaybackMarker::Kind;
  Kind kind = Kind::Grasp;
  double time = 0.0;
  int op = 0;
  int task_step = 0;
  std::string part;
  Pose pose = Pose::Identity();  ///< the part in the world
  QString label;                 ///< "grasp A", "regrasp placement of A", "A placed"
};

class PlanController : public QObject {
  Q_OBJECT

 public:
  enum class State {
    Empty,      ///< no plan
    Planning,   ///< the interpreter is running
    Planned,    ///< a plan (ok or failed) waits for the operator
    Approved,   ///< the operator approved the plan as it is
    Rejected,   ///< the operator rejected it
    Executing,  ///< the simulated robot runs it
    Executed,   ///< it ran (see lastExecution())
  };

  explicit PlanController(QObject* parent = nullptr);
  /// Cancels a planning or execution still running and waits for it.
  ~PlanController() override;

  State state() const { return state_; }
  bool isBusy() const { return state_ == State::Planning || state_ == State::Executing; }
  bool hasPlan() const { return plan_.has_value(); }
  /// The last plan made (ok or failed); only valid while hasPlan().
  const Plan& plan() const { return *plan_; }
  /// The world plans are made in and executed on (the operator's model); after an execution,
  /// the world it left.
  const Scene* world() const { return world_ ? &*world_ : nullptr; }
  /// The stages the running or last planning reported, in order: (stage, task step).
  const std::vector<std::pair<QString, int>>& stagesSeen() const { return stages_; }
  /// Rejected candidates of a failed plan in words: "grasp 7 (grasp): jaw too narrow".
  QStringList rejectedText() const;
  /// Wall-clock time (ms) of stagesSeen()[index], from its start to the next stage's start
  /// (the last one: to the end of planning); -1 while it runs or for an index out of range.
  double stageTimeMs(int index) const;
  /// "ok", "running", "failed" or "cancelled" for stagesSeen()[index] ("" out of range).
  QString stageOutcome(int index) const;
  /// Wall-clock time (ms) of the last planning, -1 while it runs or before any.
  double planningTimeMs() const { return planning_ms_; }
  /// Stages a planning of the current task is expected to report: six per task step
  /// (relations, sense, locate, occupancy, grasps, motion) and validate; a regrasp adds one.
  int expectedStageCount() const;
  /// Fraction of the planning done, from the stages seen (1 when not planning).
  double planningProgress() const;
  /// Operation `op` of the plan in words: "move to the V-area, holding A"; "" out of range.
  QString operationText(int op) const;
  /// Writes the plan (ok or failed) atomically as handey-plan/1; false (errorOccurred naming
  /// the file) without a plan or when it cannot be written.
  bool savePlan(const QString& path);

  bool isApproved() const;
  /// The world has changed since the plan was made (sceneFingerprint differs).
  bool isStale() const;
  /// The task the operator states now is not the one the plan was made for (a relation deleted
  /// or changed since: taskFingerprint differs). Such a plan cannot be approved or executed.
  bool taskEdited() const;
  /// Why execute() would be refused now, "" when it would run.
  QString executeBlocker() const;
  bool canExecute() const { return executeBlocker().isEmpty(); }
  const std::optional<ExecutionReport>& lastExecution() const { return execution_; }

  // --- playback ---
  /// Total robot time of the plan (s); 0 without a plan.
  double duration() const { return playback_.duration(); }
  double currentTime() const { return playback_.currentTime(); }
  const PlaybackFrame& frame() const { return playback_.frame(); }
  /// The state at time t (clamped into [0, duration]) without moving the playhead.
  PlaybackFrame frameAt(double t) const { return playback_.frameAt(t); }
  /// Start time (s) of each operation; a move lasts its path's time, the others an instant.
  const std::vector<double>& opStartTimes() const { return playback_.opStartTimes(); }
  const std::vector<PlanMarker>& markers() const { return markers_; }
  bool isPlaying() const { return playback_.isPlaying(); }
  double speed() const { return playback_.speed(); }

  /// What execute() runs on, in words ("simulated robot", "robot controller at ...").
  const QString& robotDescription() const { return robot_description_; }

  /// Options passed to the interpreter (progress and cancel are set by the controller).
  void setOptions(const InterpreterOptions& options) { options_ = options; }

 public slots:
  /// Plans `task` in `scene` in a background thread; returns at once. Emits stageStarted()
  /// as the interpreter goes, then planned(true) for an ok plan, or failed() and
  /// planned(false). Rejected (errorOccurred) while planning or executing.
  bool plan(const handey::Scene& scene, const handey::Task& task);
  /// Takes a plan made elsewhere (the partially automatic requests) in `scene`, the world it
  /// was made in, as if planned: preview, approve and execute as usual. Emits planned() (and
  /// failed() for a failed plan). Rejected (errorOccurred) while planning or executing, or
  /// for a scene whose arm cannot be loaded.
  bool setPlan(const handey::Scene& scene, const handey::Plan& plan);
  /// Asks a running planning or execution to stop at its next stage or operation.
  void cancel();
  /// Replaces the operator's world (e.g. the workcell changed): a plan made in another world
  /// is stale from then on and cannot be executed.
  void setWorld(const handey::Scene& scene);
  /// The workcell model the operator's worlds are states of (the WorkcellController's): plans,
  /// their validation and the simulated robot use its arm and worlds instead of building them.
  /// Null, or a world that does not fit it: they are built for the world.
  void setModel(handey::WorkcellPtr model);
  /// The task as the operator states it now (after every edit): a plan made for another task
  /// loses its approval (approvalChanged(false), state Planned) and cannot be executed.
  void setTask(const handey::Task& task);

  /// The robot execute() runs on: `driver` (null: a simulated robot of the world, made for each
  /// execution), its `description` for messages, and why it cannot execute now (`blocker`,
  /// "" when it can). Refused while executing.
  bool setRobot(std::shared_ptr<handey::RobotDriver> driver, const QString& description,
                const QString& blocker = {});
  /// Takes the arm's joints and gripper opening a robot controller reports into the world
  /// (after connecting or reconnecting): a plan made before is stale from then on. Returns
  /// whether the world changed; false without a world or for a vector of the wrong size.
  bool adoptRobotState(const Eigen::VectorXd& q, double opening);

  /// Puts the playhead at time t (clamped) and emits frameChanged(t).
  bool seek(double t);
  void play();
  void pause();
  /// To the next / previous operation boundary.
  bool stepForward();
  bool stepBackward();
  /// Playback speed factor (robot seconds per wall-clock second), in (0, 1000].
  bool setSpeed(double speed);

  /// The operator approves the plan as it is now (bound to its content).
  bool approve();
  /// The operator rejects the plan: it cannot be executed.
  bool reject();
  /// Runs the approved plan on a simulated robot of the world in a background thread; emits
  /// executed() when done. A refusal (no plan, failed, not approved, rejected, stale) emits
  /// errorOccurred and executed() with status Refused and the reason, and moves nothing.
  bool execute();

 signals:
  void stateChanged(handey::PlanController::State state);
  /// A stage of the interpreter began (queued from the planning thread).
  void stageStarted(const QString& stage, int step);
  /// Planning is over: ok or not (a failed plan also emits failed()).
  void planned(bool ok);
  /// The plan failed at `stage` for `reason`; `rejected` lists every candidate and why.
  void failed(const QString& stage, const QString& reason, const QStringList& rejected);
  void frameChanged(double t);
  void playingChanged(bool playing);
  /// Playback reached the end.
  void playbackFinished();
  void approvalChanged(bool approved);
  /// An operation was executed (queued from the execution thread).
  void executionProgress(int index, int count);
  void executed(const handey::ExecutionReport& report);
  /// An execution ended with the robot's state unknown (the link dropped): the approval is
  /// withdrawn, nothing runs on that robot until it reconnects and a new plan is approved.
  void robotStateLost(const QString& reason);
  /// The operator's world changed (an execution moved things, or setWorld()).
  void worldChanged();
  void statusChanged(const QString& message);
  void errorOccurred(const QString& message);

 private:
  struct PlanJob;
  struct ExecJob;

  void setState(State state);
  void onPlanningDone();
  /// A new plan (planned here or taken from outside) to the playback and the operator:
  /// timeline, playhead at 0, state Planned, "<verb>: N operations" or the failure.
  void presentPlan(const char* verb);
  void onExecutionDone();
  void buildTimeline();
  void onTick();
  void refuse(const QString& reason);

  InterpreterOptions options_;
  std::shared_ptr<RobotDriver> driver_;
  QString robot_description_ = "simulated robot";
  QString robot_blocker_;
  std::optional<Scene> world_;
  WorkcellPtr model_;
  std::string world_fingerprint_;  ///< sceneFingerprint(*world_), kept to test staleness cheaply
  std::string task_fingerprint_;   ///< taskFingerprint of the task stated now, "" before any
  std::optional<Plan> plan_;
  ArmModelPtr arm_;  ///< kinematics of the world's arm, for playback
  Approval approval_;
  State state_ = State::Empty;
  std::vector<std::pair<QString, int>> stages_;
  std::vector<double> stage_start_ms_;  ///< per entry of stages_, from the planning's start
  double planning_ms_ = -1.0;
  int planned_steps_ = 0;
  std::optional<ExecutionReport> execution_;

  BackgroundJob background_;  // the planning or the execution
  std::shared_ptr<PlanJob> plan_job_;
  std::shared_ptr<ExecJob> exec_job_;

  // Playback: the timeline and the playhead; the timer and the clock drive it while it plays.
  PlanPlayback playback_;
  std::vector<PlanMarker> markers_;  ///< playback_.markers() with their labels as QString
  QTimer timer_;
  QElapsedTimer clock_;
};

}  // namespace handey

Q_DECLARE_METATYPE(handey::ExecutionReport)
Q_DECLARE_METATYPE(handey::PlanController::State)
