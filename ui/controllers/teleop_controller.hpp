#pragma once
// The teleoperation panel's logic: jogs the arm at 20 Hz in the
// operator's model (a joint or the tool in Cartesian directions, gripper open and close),
// moves the workcell's arm after every step, and with a task stated and monitoring on feeds
// every step to the Monitor and keeps its active alarms and their timeline. The Monitor
// evaluates on a worker thread, so a slow path check never holds up the jog. Also makes the
// partially automatic requests' plans from the arm's current state (in the background for the
// panel). Nothing throws out.

#include <QMetaType>
#include <QObject>
#include <QString>
#include <QTimer>
#include <chrono>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/exec/jog.hpp"
#include "core/exec/monitor.hpp"
#include "core/exec/network_robot.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"
#include "ui/controllers/background_job.hpp"

namespace handey {

class WorkcellController;
class MonitorWorker;
class NetworkRobot;
class RobotDriver;
class RobotJogStream;

/// A partially automatic request, planned from the arm's current state.
struct PartialRequest {
  enum class Kind {
    Align,     ///< the gripper's approach axis against face `face` of `part`, `standoff` off
    Approach,  ///< the hand to the approach pose of grasp `grasp` of `part`
    ToGoal,    ///< the held part to its final place (`release`: and let go)
    PutDown,   ///< the held part down at regrasp placement `placement`
  };
  /// The line of the tool an Align turns: the gripper's approach axis (z through the grip
  /// point), its closing axis (y through the grip point), or `tool_axis_text`
  /// "px,py,pz,dx,dy,dz" in the tool link's frame (m), e.g. a drill held in the gripper.
  enum class ToolAxis { Approach, Closing, Custom };
  Kind kind = Kind::Align;
  ToolAxis tool_axis = ToolAxis::Approach;
  QString tool_axis_text;
  QString part;
  int face = 0;
  double standoff = 0.05;
  int grasp = 0;
  bool release = false;
  int placement = 0;
  QString title;  ///< for messages: "Align with face 3 of B"
};

/// What the operator is holding down: a joint, or a Cartesian axis of translation or rotation.
struct JogCommand {
  enum class Kind { None, Joint, Translate, Rotate };
  Kind kind = Kind::None;
  int index = 0;      ///< joint (0-based) or axis (0 x, 1 y, 2 z)
  int direction = 1;  ///< +1 or -1
};

class TeleopController : public QObject {
  Q_OBJECT

 public:
  static constexpr int kRateHz = 20;
  static constexpr double kStepS = 1.0 / kRateHz;
  /// Jogging a connected controller: the steps are streamed at this rate (its deadman stops
  /// the arm 0.1 s after the last one).
  static constexpr int kRobotRateHz = 50;
  static constexpr double kRobotStepS = 1.0 / kRobotRateHz;
  /// Full-speed Cartesian jog (speed setting 1): m/s and rad/s.
  static constexpr double kMaxLinear = 0.10;
  static constexpr double kMaxAngular = 0.5;

  /// `workcell` (may be null) gets the arm's configuration after every step.
  explicit TeleopController(WorkcellController* workcell = nullptr, QObject* parent = nullptr);
  ~TeleopController() override;

  bool hasScene() const { return jogger_ != nullptr; }
  /// The operator's model as the jogs left it; null without a scene.
  const Scene* world() const;
  int dof() const;
  /// Names of the arm's joints ("joint 1" ... when the model has none).
  QStringList jointNames() const { return joint_names_; }

  const JogCommand& command() const { return command_; }
  bool isJogging() const { return timer_.isActive(); }
  double speed() const { return speed_; }
  JogFrame frame() const { return frame_; }
  /// The last step's outcome (also the state right after setScene).
  const std::optional<JogResult>& lastResult() const { return last_; }
  /// "moved", "slowed: ...", "stopped: ..." with the clearance, for the status line.
  QString statusText() const;
  /// Teleoperation time (s): the steps taken so far times their length.
  double clock() const { return clock_; }

  /// Jogs drive a connected controller (setRobot): each step is streamed to it as servo
  /// speeds, and the model follows the arm it reports.
  bool jogsRobot() const { return robot_ != nullptr; }
  /// Watching the connected controller: with monitoring running, no jog and no execution, its
  /// reported states, asked for at kRobotRateHz on a connection of their own that never takes
  /// the arm, move the model (and the 3-D view) and feed the monitor; a state that does not
  /// come within 0.1 s raises the critical robot_state_unknown alarm and ends the watch.
  bool isWatchingRobot() const { return watch_timer_.isActive(); }
  /// Median time (ms) from a state's arrival (a jog step or a watched state) to the monitor's
  /// verdict on it, over the last 500 samples; -1 before any.
  double monitorLatencyMs() const;
  /// States the watch has received.
  int watchedStates() const { return watched_; }
  /// Jogging the robot: where the last step's look-ahead commanded the arm (lastResult() is
  /// the arm the controller reports); empty otherwise.
  const Eigen::VectorXd& commandedQ() const { return commanded_q_; }

  bool isMonitoring() const { return monitoring_; }
  /// Monitoring runs: on, a task stated and a Monitor made for it.
  bool monitorActive() const { return monitoring_ && monitor_ != nullptr; }
  /// Why the monitor does not run ("" when it does or monitoring is off).
  const QString& monitorBlocker() const { return monitor_blocker_; }
  const std::vector<Alarm>& activeAlarms() const { return active_; }
  /// Every raised and cleared event since the monitor started, in order.
  const std::vector<AlarmEvent>& timeline() const { return timeline_; }

  // --- partially automatic requests (plans from the current state, not executed) ---
  /// Aligns the gripper's approach axis (z through the grip point) against the outward normal
  /// of face `face` of `part`, `standoff` m from it.
  std::optional<Plan> planAlign(const QString& part, int face, double standoff = 0.05);
  std::optional<Plan> planApproach(const QString& part, int grasp);
  std::optional<Plan> planToGoal(bool release = false);
  std::optional<Plan> planPutDown(int placement);
  /// Any of the four, planned here and now (errorOccurred and nullopt on bad input).
  std::optional<Plan> planPartial(const PartialRequest& request);
  /// Plans `request` on a worker thread from a copy of the world; returns at once. Emits
  /// partialPlanned() with the world it was planned in, or partialFailed(). Rejected while
  /// another request is being planned. A plan whose world has since changed (the arm was
  /// jogged meanwhile) is dropped with partialFailed().
  bool requestPartial(const PartialRequest& request);
  bool isPlanningPartial() const { return partial_background_.running(); }

  /// Monitor samples sent to the worker whose result has not come back yet.
  int pendingMonitorSamples() const { return pending_; }
  /// Runs the event loop until every sample sent to the monitor has been evaluated and its
  /// alarms delivered, or `timeout_ms` passed; true when nothing is pending.
  bool waitForMonitor(int timeout_ms = 10000);

 public slots:
  /// Jogs in a copy of `scene` (its state: arm, gripper, held part); stops a running jog,
  /// restarts the monitor. Rejected (errorOccurred) for a scene whose arm cannot be loaded.
  bool setScene(const handey::Scene& scene);
  /// The task the monitor watches (e.g. RelationController::task()); an incomplete or
  /// inconsistent one leaves the monitor off with the reason in monitorBlocker().
  void setTask(const handey::Task& task);
  void clearTask();
  void setMonitoring(bool on);
  /// Clears the timeline (the active alarms stay).
  void clearTimeline();
  /// An alarm the workstation raises itself (the robot link lost): active and on the timeline
  /// until clearAlarm() of its kind, independent of the monitor and of monitoring being on.
  void raiseAlarm(const handey::Alarm& alarm);
  void clearAlarm(handey::AlarmKind kind);
  /// The robot the jogs drive: a controller over the robot link (a NetworkRobot) makes every
  /// jog stream to it; null or the simulated robot: the jogs move the operator's model only.
  /// Stops a running jog.
  /// `link`: how to reach it, for the watch's own connection (null: no watch).
  void setRobot(std::shared_ptr<handey::RobotDriver> robot,
                const handey::NetworkRobotOptions* link = nullptr);
  /// While true (a plan executes on the robot) jogs of the robot are refused and the watch
  /// pauses (the execution reports the arm).
  void setRobotBusy(bool busy);

  bool startJog(const handey::JogCommand& command);
  bool startJointJog(int joint, int direction);
  bool startCartesianJog(bool rotate, int axis, int direction);
  void stopJog();
  /// Share of full speed, clamped into [0.05, 1].
  void setSpeed(double speed);
  void setFrame(handey::JogFrame frame);
  /// One step of the active command without the timer (tests, single clicks).
  bool stepOnce();
  bool openGripper();
  bool closeGripper();

 signals:
  void jogged(const handey::JogResult& result);
  void joggingChanged(bool jogging);
  void alarmRaised(const handey::Alarm& alarm);
  void alarmCleared(const handey::Alarm& alarm);
  /// Active alarms or the timeline changed.
  void alarmsChanged();
  void monitoringChanged(bool on);
  void sceneChanged();
  void statusChanged(const QString& message);
  void errorOccurred(const QString& message);
  void partialPlanned(const QString& title, const handey::Scene& world, const handey::Plan& plan);
  void partialFailed(const QString& title, const QString& message);
  void partialBusyChanged(bool busy);
  /// After a jog of the connected robot, the model has taken where its arm came to rest.
  void robotSettled();

 private:
  struct PartialJob;
  bool apply(JogResult result);
  bool stepRobot();
  bool gripRobot();
  JogTwist commandTwist() const;
  bool modelAtReported(const Eigen::VectorXd& q);
  void settleFromRobot();
  void updateWatch();
  void watchTick();
  void restartMonitor();
  void feedMonitor(const JogResult& result);
  void onMonitorResult(unsigned generation, const std::vector<AlarmEvent>& events,
                       const std::vector<Alarm>& active, const QString& error);
  /// active_ = the monitor's alarms and the workstation's own, most severe first.
  void mergeActive();
  void onPartialDone();
  bool fail(const QString& message);

  WorkcellController* workcell_ = nullptr;
  std::unique_ptr<Jogger> jogger_;
  std::shared_ptr<Monitor> monitor_;  ///< evaluated only on the worker once made
  /// What the range finder sees of the clutter in the workcell (simulated when the scene is
  /// set): the monitor's collision and clearance alarms count it.
  SensedOccupancy sensed_;
  std::unique_ptr<MonitorWorker> worker_;
  unsigned generation_ = 0;  ///< bumped when the monitor is remade: late results are dropped
  int pending_ = 0;
  std::vector<Alarm> monitor_active_;
  std::vector<Alarm> own_alarms_;
  BackgroundJob partial_background_;
  std::shared_ptr<PartialJob> partial_job_;
  std::optional<Task> task_;
  QStringList joint_names_;
  JogCommand command_;
  double speed_ = 0.5;
  JogFrame frame_ = JogFrame::Tool;
  std::optional<JogResult> last_;
  double clock_ = 0.0;
  bool monitoring_ = false;
  QString monitor_blocker_;
  std::vector<Alarm> active_;
  std::vector<AlarmEvent> timeline_;
  QTimer timer_;
  std::shared_ptr<NetworkRobot> robot_;     ///< the controller the jogs drive, if any
  std::unique_ptr<RobotJogStream> stream_;  ///< made at the first jog of the robot
  bool robot_busy_ = false;
  std::unique_ptr<NetworkRobotOptions> link_;  ///< the watch's way to the controller
  std::unique_ptr<NetworkRobot> observer_;     ///< the watch's connection (no lease)
  QTimer watch_timer_;
  int watched_ = 0;
  int settle_polls_ = 0;
  Eigen::VectorXd commanded_q_;
  std::deque<std::chrono::steady_clock::time_point> posted_;  ///< arrival of samples in flight
  std::deque<double> latencies_ms_;
};

}  // namespace handey

Q_DECLARE_METATYPE(handey::JogResult)
Q_DECLARE_METATYPE(handey::Alarm)
Q_DECLARE_METATYPE(handey::Scene)
Q_DECLARE_METATYPE(handey::Plan)
