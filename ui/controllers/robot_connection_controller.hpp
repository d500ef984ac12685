#pragma once
// The workstation's robot: the simulated robot of the operator's world, or a
// robot controller over the robot link (handey-robotd, a cell's bridge). Connecting and
// reconnecting run off the GUI thread. When an execution loses the link, the robot's state is
// unknown: the controller says so, raises the alarm, and nothing runs until it has reconnected,
// read where the arm is, and the operator has approved a new plan.

#include <Eigen/Core>
#include <QMetaType>
#include <QObject>
#include <QString>
#include <memory>

#include "core/exec/network_robot.hpp"
#include "ui/controllers/background_job.hpp"

namespace handey {

class RobotDriver;
class PlanController;
class TeleopController;
class WorkcellController;

class RobotConnectionController : public QObject {
  Q_OBJECT

 public:
  enum class State {
    Simulated,   ///< plans run on a simulated robot of the operator's world
    Connecting,  ///< a connection or reconnection is being made
    Connected,   ///< a controller over the robot link
    Lost,        ///< the link dropped: where the arm is and what it holds are unknown
  };

  explicit RobotConnectionController(QObject* parent = nullptr);
  /// Waits for a connection still being made.
  ~RobotConnectionController() override;

  State state() const { return state_; }
  /// The driver executions use: null for the simulated robot (the plan controller makes one of
  /// its world for each execution), else the link's driver, also while Lost.
  std::shared_ptr<RobotDriver> driver() const;
  /// "simulated robot", "robot controller at 127.0.0.1:30100 (simulated puma560)", ...
  QString description() const;
  /// Why the robot cannot execute now ("" when it can): connecting, or the link lost.
  QString blocker() const;
  /// The link's settings of the last connect (the token is kept for reconnecting).
  const NetworkRobotOptions& linkOptions() const { return options_; }

 public slots:
  /// Connects to a controller in the background; emits connected() with the robot's state, or
  /// errorOccurred() and stays as it was. Rejected while connecting or while `busy` is set
  /// (an execution is running on the current driver).
  bool connectTo(const handey::NetworkRobotOptions& options);
  /// `host:port` and a token file, as handey-cli execute takes them. Rejected (errorOccurred,
  /// naming the field) for a bad address or an unreadable token file.
  bool connectTo(const QString& address, const QString& token_file, bool allow_remote = false,
                 double time_scale = 1.0);
  /// After a lost link: connects again and reads the arm's state; emits connected().
  bool reconnect();
  /// Back to the simulated robot (drops the link).
  bool useSimulated();
  /// An execution reported that the driver no longer knows the robot's state.
  void markLost(const QString& reason);
  /// While true (an execution runs on the driver) connect, reconnect and disconnect are refused.
  void setBusy(bool busy) { busy_ = busy; }

 signals:
  void stateChanged(handey::RobotConnectionController::State state);
  /// The link is up; `q` and `opening` are where the controller says the arm is.
  void connected(const Eigen::VectorXd& q, double opening);
  /// The link dropped with the robot's state unknown (the alarm).
  void linkLost(const QString& reason);
  /// The link was given up for the simulated robot.
  void disconnected();
  void statusChanged(const QString& message);
  void errorOccurred(const QString& message);

 private:
  struct Job;
  void setState(State state);
  bool start(std::shared_ptr<Job> job);
  void onJobDone();

  State state_ = State::Simulated;
  State before_connecting_ = State::Simulated;
  NetworkRobotOptions options_;
  std::shared_ptr<NetworkRobot> robot_;
  std::shared_ptr<Job> job_;
  BackgroundJob background_;
  QString lost_reason_;
  bool busy_ = false;
};

const char* toString(RobotConnectionController::State state);

/// Wires the robot connection into the workstation, as the main window does:
/// * the plan controller executes on the connection's robot, and says why it cannot;
/// * no connect or disconnect while a plan executes;
/// * an execution that loses the link marks the robot lost, withdraws the approval, and raises
///   the critical robot_state_unknown alarm in `teleop` (may be null);
/// * a (re)connection clears that alarm and takes the arm's state the controller reports into
///   the world (`workcell`, may be null, shows it), so a plan made before is stale.
void bindRobotConnection(RobotConnectionController& robot, PlanController& plans,
                         TeleopController* teleop, WorkcellController* workcell);

}  // namespace handey

Q_DECLARE_METATYPE(handey::RobotConnectionController::State)
Q_DECLARE_METATYPE(Eigen::VectorXd)
