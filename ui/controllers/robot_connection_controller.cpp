#include "ui/controllers/robot_connection_controller.hpp"

#include <exception>
#include <string>
#include <tuple>
#include <utility>

#include "core/exec/monitor.hpp"
#include "core/exec/robot_link.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {

namespace {

QString qs(const std::string& s) { return QString::fromStdString(s); }

QString addressOf(const NetworkRobotOptions& options) {
  return QString("%1:%2").arg(qs(options.host)).arg(options.port);
}

}  // namespace

const char* toString(RobotConnectionController::State state) {
  switch (state) {
    case RobotConnectionController::State::Simulated:
      return "simulated";
    case RobotConnectionController::State::Connecting:
      return "connecting";
    case RobotConnectionController::State::Connected:
      return "connected";
    case RobotConnectionController::State::Lost:
      return "lost";
  }
  return "simulated";
}

// One connect or reconnect, made on a worker thread; read back on the GUI thread once done.
struct RobotConnectionController::Job {
  NetworkRobotOptions options;
  std::shared_ptr<NetworkRobot> robot;  ///< set for a reconnect; the new one for a connect
  bool reconnect = false;
  std::string error;
  Eigen::VectorXd q;
  double opening = 0.0;
};

RobotConnectionController::RobotConnectionController(QObject* parent) : QObject(parent) {
  qRegisterMetaType<RobotConnectionController::State>();
  qRegisterMetaType<Eigen::VectorXd>();
}

RobotConnectionController::~RobotConnectionController() { background_.wait(); }

std::shared_ptr<RobotDriver> RobotConnectionController::driver() const {
  if (state_ == State::Simulated) return nullptr;
  return robot_;
}

QString RobotConnectionController::description() const {
  switch (state_) {
    case State::Simulated:
      return tr("simulated robot");
    case State::Connecting:
      return tr("connecting to %1").arg(addressOf(options_));
    case State::Connected:
      return tr("robot controller at %1 (%2)")
          .arg(addressOf(options_), robot_ ? qs(robot_->name()) : QString());
    case State::Lost:
      return tr("robot controller at %1: link lost").arg(addressOf(options_));
  }
  return {};
}

QString RobotConnectionController::blocker() const {
  switch (state_) {
    case State::Simulated:
    case State::Connected:
      return {};
    case State::Connecting:
      return tr("the robot link is being connected");
    case State::Lost:
      return tr("the robot's state is unknown (%1): reconnect, check the world and approve a "
                "new plan")
          .arg(lost_reason_.isEmpty() ? tr("the link was lost") : lost_reason_);
  }
  return {};
}

void RobotConnectionController::setState(State state) {
  if (state == state_) return;
  state_ = state;
  emit stateChanged(state);
}

bool RobotConnectionController::connectTo(const NetworkRobotOptions& options) {
  if (busy_ || state_ == State::Connecting) {
    emit errorOccurred(tr("Cannot connect now: %1")
                           .arg(busy_ ? tr("a plan is executing") : tr("already connecting")));
    return false;
  }
  auto job = std::make_shared<Job>();
  job->options = options;
  return start(std::move(job));
}

bool RobotConnectionController::connectTo(const QString& address, const QString& token_file,
                                          bool allow_remote, double time_scale) {
  NetworkRobotOptions options;
  try {
    std::tie(options.host, options.port) = parseRobotAddress(address.toStdString(), "address");
    options.token = readLinkToken(token_file.toStdString(), "token file");
  } catch (const std::exception& e) {
    emit errorOccurred(tr("Cannot connect: %1").arg(e.what()));
    return false;
  }
  options.allow_remote = allow_remote;
  options.motion_time_scale = time_scale;
  return connectTo(options);
}

bool RobotConnectionController::reconnect() {
  if (!robot_ || state_ == State::Simulated) {
    emit errorOccurred(tr("Cannot reconnect: there is no robot link (connect first)"));
    return false;
  }
  if (busy_ || state_ == State::Connecting) {
    emit errorOccurred(tr("Cannot reconnect now: %1")
                           .arg(busy_ ? tr("a plan is executing") : tr("already connecting")));
    return false;
  }
  auto job = std::make_shared<Job>();
  job->options = options_;
  job->robot = robot_;
  job->reconnect = true;
  return start(std::move(job));
}

bool RobotConnectionController::start(std::shared_ptr<Job> job) {
  before_connecting_ = state_;
  job_ = job;
  const QString address = addressOf(job->options);
  setState(State::Connecting);
  emit statusChanged(job->reconnect ? tr("Reconnecting to %1 ...").arg(address)
                                    : tr("Connecting to %1 ...").arg(address));
  background_.start(
      this,
      [job] {
        try {
          if (job->reconnect) {
            job->robot->reconnect();
          } else {
            job->robot = std::make_shared<NetworkRobot>(job->options);
          }
          job->q = job->robot->currentJoints();
          job->opening = job->robot->currentOpening();
        } catch (const std::exception& e) {
          job->error = e.what();
          if (!job->reconnect) job->robot.reset();
        }
      },
      [this] { onJobDone(); });
  return true;
}

void RobotConnectionController::onJobDone() {
  const std::shared_ptr<Job> job = std::move(job_);
  const QString address = addressOf(job->options);
  if (!job->error.empty()) {
    // A failed connect leaves what was there; a failed reconnect leaves the link lost.
    setState(job->reconnect ? State::Lost : before_connecting_);
    emit errorOccurred(tr("%1 %2 failed: %3")
                           .arg(job->reconnect ? tr("Reconnecting to") : tr("Connecting to"),
                                address, qs(job->error)));
    return;
  }
  robot_ = job->robot;
  options_ = job->options;
  lost_reason_.clear();
  setState(State::Connected);
  emit statusChanged(tr("Connected to %1 (%2)").arg(address, qs(robot_->name())));
  emit connected(job->q, job->opening);
}

bool RobotConnectionController::useSimulated() {
  if (busy_ || state_ == State::Connecting) {
    emit errorOccurred(tr("Cannot switch to the simulated robot now: %1")
                           .arg(busy_ ? tr("a plan is executing") : tr("connecting")));
    return false;
  }
  if (state_ == State::Simulated) return true;
  robot_.reset();
  lost_reason_.clear();
  setState(State::Simulated);
  emit statusChanged(tr("Using the simulated robot"));
  emit disconnected();
  return true;
}

void RobotConnectionController::markLost(const QString& reason) {
  if (state_ == State::Simulated) return;
  lost_reason_ = reason;
  setState(State::Lost);
  emit errorOccurred(tr("Robot state unknown: %1").arg(reason));
  emit linkLost(reason);
}

void bindRobotConnection(RobotConnectionController& robot, PlanController& plans,
                         TeleopController* teleop, WorkcellController* workcell) {
  const auto sync = [&robot, &plans] {
    plans.setRobot(robot.driver(), robot.description(), robot.blocker());
  };
  sync();
  QObject::connect(&robot, &RobotConnectionController::stateChanged, &plans, sync);
  QObject::connect(&plans, &PlanController::stateChanged, &robot,
                   [&robot](PlanController::State state) {
                     robot.setBusy(state == PlanController::State::Executing);
                   });
  QObject::connect(&plans, &PlanController::robotStateLost, &robot,
                   &RobotConnectionController::markLost);
  if (teleop) {
    QObject::connect(&robot, &RobotConnectionController::linkLost, teleop,
                     [teleop, &robot](const QString& reason) {
                       Alarm alarm;
                       alarm.kind = AlarmKind::RobotStateUnknown;
                       alarm.severity = AlarmSeverity::Critical;
                       alarm.subject = "robot";
                       alarm.message =
                           QObject::tr(
                               "%1: where the arm is and what it holds are unknown (%2). "
                               "Reconnect, check the world, and approve a new plan.")
                               .arg(robot.description(), reason)
                               .toStdString();
                       teleop->raiseAlarm(alarm);
                     });
    // Jogs drive the connected controller; the simulated robot, or a lost link: the model.
    QObject::connect(&robot, &RobotConnectionController::stateChanged, teleop,
                     [teleop, &robot](RobotConnectionController::State state) {
                       const bool up = state == RobotConnectionController::State::Connected;
                       teleop->setRobot(up ? robot.driver() : nullptr,
                                        up ? &robot.linkOptions() : nullptr);
                     });
    QObject::connect(&plans, &PlanController::stateChanged, teleop,
                     [teleop](PlanController::State state) {
                       teleop->setRobotBusy(state == PlanController::State::Executing);
                     });
    const auto clear = [teleop] { teleop->clearAlarm(AlarmKind::RobotStateUnknown); };
    QObject::connect(&robot, &RobotConnectionController::connected, teleop, clear);
    QObject::connect(&robot, &RobotConnectionController::disconnected, teleop, clear);
  }
  QObject::connect(
      &robot, &RobotConnectionController::connected, &plans,
      [&plans, workcell](const Eigen::VectorXd& q, double opening) {
        if (!plans.adoptRobotState(q, opening)) return;
        if (workcell && workcell->hasScene() && workcell->configuration().size() == q.size()) {
          workcell->setConfiguration(q);
        }
      });
}

}  // namespace handey
