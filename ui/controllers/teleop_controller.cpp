#include "ui/controllers/teleop_controller.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <exception>
#include <utility>

#include "core/common/error.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/partial.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

QString qs(const std::string& text) { return QString::fromStdString(text); }

}  // namespace

TeleopController::TeleopController(WorkcellController* workcell, QObject* parent)
    : QObject(parent), workcell_(workcell) {
  qRegisterMetaType<handey::JogResult>("handey::JogResult");
  qRegisterMetaType<handey::Alarm>("handey::Alarm");
  timer_.setInterval(1000 / kRateHz);
  connect(&timer_, &QTimer::timeout, this, [this] {
    if (!stepOnce()) stopJog();
  });
}

TeleopController::~TeleopController() = default;

const Scene* TeleopController::world() const { return jogger_ ? &jogger_->world() : nullptr; }

int TeleopController::dof() const { return jogger_ ? static_cast<int>(jogger_->q().size()) : 0; }

bool TeleopController::fail(const QString& message) {
  emit errorOccurred(message);
  return false;
}

bool TeleopController::setScene(const Scene& scene) {
  stopJog();
  try {
    auto jogger = std::make_unique<Jogger>(scene);
    const ArmModelPtr arm = loadSceneArm(scene, false);
    QStringList names;
    for (int i = 0; i < arm->dof(); ++i) {
      const std::string& name = arm->joints()[static_cast<std::size_t>(i)].name;
      names << (name.empty() ? QString("joint %1").arg(i + 1) : qs(name));
    }
    jogger_ = std::move(jogger);
    joint_names_ = names;
  } catch (const std::exception& e) {
    return fail(QString("Cannot teleoperate in this workcell: %1").arg(e.what()));
  }
  last_ = jogger_->current();
  clock_ = 0.0;
  restartMonitor();
  emit sceneChanged();
  emit jogged(*last_);
  return true;
}

void TeleopController::setTask(const Task& task) {
  task_ = task;
  restartMonitor();
}

void TeleopController::clearTask() {
  task_.reset();
  restartMonitor();
}

void TeleopController::setMonitoring(bool on) {
  if (monitoring_ == on) return;
  monitoring_ = on;
  restartMonitor();
  emit monitoringChanged(on);
  emit statusChanged(on ? "Monitoring on" : "Monitoring off");
}

void TeleopController::clearTimeline() {
  timeline_.clear();
  emit alarmsChanged();
}

void TeleopController::restartMonitor() {
  monitor_.reset();
  const bool had_alarms = !active_.empty();
  for (const Alarm& alarm : active_) {
    timeline_.push_back({AlarmEvent::Type::Cleared, clock_, alarm});
    emit alarmCleared(alarm);
  }
  active_.clear();
  monitor_blocker_.clear();
  if (!monitoring_) {
    if (had_alarms) emit alarmsChanged();
    return;
  }
  if (!jogger_) {
    monitor_blocker_ = "no workcell";
  } else if (!task_ || task_->steps.empty()) {
    monitor_blocker_ = "no task stated";
  } else {
    try {
      monitor_ = std::make_unique<Monitor>(jogger_->world(), *task_);
    } catch (const std::exception& e) {
      monitor_blocker_ = QString("the task cannot be monitored: %1").arg(e.what());
    }
  }
  if (monitor_ && last_) {
    feedMonitor(*last_);
  } else if (had_alarms) {
    emit alarmsChanged();
  }
  if (!monitor_blocker_.isEmpty()) emit statusChanged("Monitor off: " + monitor_blocker_);
}

void TeleopController::feedMonitor(const JogResult& result) {
  if (!monitor_) return;
  TeleopSample sample;
  sample.time = clock_;
  sample.q = result.q;
  sample.opening = jogger_->opening();
  std::vector<AlarmEvent> events;
  try {
    events = monitor_->update(sample);
  } catch (const std::exception& e) {
    monitor_.reset();
    monitor_blocker_ = QString("the monitor stopped: %1").arg(e.what());
    emit errorOccurred("Monitor: " + QString(e.what()));
    return;
  }
  active_ = monitor_->active();
  for (const AlarmEvent& event : events) {
    timeline_.push_back(event);
    if (event.type == AlarmEvent::Type::Raised) {
      emit alarmRaised(event.alarm);
    } else {
      emit alarmCleared(event.alarm);
    }
  }
  if (!events.empty()) emit alarmsChanged();
}

bool TeleopController::apply(JogResult result) {
  clock_ += kStepS;
  last_ = std::move(result);
  if (workcell_ && workcell_->hasScene() && workcell_->configuration().size() == last_->q.size())
    workcell_->setConfiguration(last_->q);
  feedMonitor(*last_);
  emit jogged(*last_);
  return true;
}

QString TeleopController::statusText() const {
  if (!last_) return tr("No workcell");
  const JogResult& r = *last_;
  QString text = toString(r.status);
  if (!r.reason.empty()) {
    // The jogger's reason already starts with its status word ("stopped: ...").
    const QString reason = qs(r.reason);
    text = reason.startsWith(text) ? reason : text + ": " + reason;
  }
  const double limit = jogger_ ? jogger_->options().clearance_limit : 0.05;
  if (r.clearance >= limit - 1e-12) {
    text += QString(" · clearance > %1 mm").arg(limit * 1000.0, 0, 'f', 0);
  } else {
    text += QString(" · clearance %1 mm").arg(r.clearance * 1000.0, 0, 'f', 1);
    if (!r.nearest.second.empty()) text += QString(" (%1)").arg(qs(r.nearest.second));
  }
  if (r.held) text += QString(" · holding %1").arg(qs(*r.held));
  return text;
}

bool TeleopController::startJog(const JogCommand& command) {
  if (!jogger_) return fail("Cannot jog: no workcell loaded");
  if (command.kind == JogCommand::Kind::None || (command.direction != 1 && command.direction != -1))
    return fail("Cannot jog: no direction");
  if (command.kind == JogCommand::Kind::Joint && (command.index < 0 || command.index >= dof()))
    return fail(
        QString("Cannot jog joint %1: the arm has %2 joints").arg(command.index + 1).arg(dof()));
  if (command.kind != JogCommand::Kind::Joint && (command.index < 0 || command.index > 2))
    return fail(QString("Cannot jog: axis %1 is not x, y or z").arg(command.index));
  command_ = command;
  const bool was = timer_.isActive();
  // The first step at the press, so a short click still moves the arm one step.
  if (!stepOnce()) return false;
  if (!was) {
    timer_.start();
    emit joggingChanged(true);
  }
  return true;
}

bool TeleopController::startJointJog(int joint, int direction) {
  return startJog({JogCommand::Kind::Joint, joint, direction});
}

bool TeleopController::startCartesianJog(bool rotate, int axis, int direction) {
  return startJog(
      {rotate ? JogCommand::Kind::Rotate : JogCommand::Kind::Translate, axis, direction});
}

void TeleopController::stopJog() {
  command_ = {};
  if (!timer_.isActive()) return;
  timer_.stop();
  emit joggingChanged(false);
}

void TeleopController::setSpeed(double speed) {
  if (!std::isfinite(speed)) return;
  speed_ = std::clamp(speed, 0.05, 1.0);
}

void TeleopController::setFrame(JogFrame frame) { frame_ = frame; }

bool TeleopController::stepOnce() {
  if (!jogger_) return fail("Cannot jog: no workcell loaded");
  try {
    switch (command_.kind) {
      case JogCommand::Kind::None:
        return false;
      case JogCommand::Kind::Joint:
        return apply(jogger_->jogJoint(command_.index, command_.direction * speed_, kStepS));
      case JogCommand::Kind::Translate:
      case JogCommand::Kind::Rotate: {
        JogTwist twist;
        twist.frame = frame_;
        const Eigen::Vector3d axis = Eigen::Vector3d::Unit(command_.index) * command_.direction;
        if (command_.kind == JogCommand::Kind::Translate) {
          twist.linear = axis * kMaxLinear * speed_;
        } else {
          twist.angular = axis * kMaxAngular * speed_;
        }
        return apply(jogger_->jogCartesian(twist, kStepS));
      }
    }
  } catch (const std::exception& e) {
    stopJog();
    return fail(QString("Jog refused: %1").arg(e.what()));
  }
  return false;
}

bool TeleopController::openGripper() {
  if (!jogger_) return fail("Cannot open the gripper: no workcell loaded");
  try {
    const bool held = jogger_->world().held().has_value();
    apply(jogger_->openGripper());
    emit statusChanged(held ? "Gripper opened: part released" : "Gripper opened");
  } catch (const std::exception& e) {
    return fail(QString("Cannot open the gripper: %1").arg(e.what()));
  }
  return true;
}

bool TeleopController::closeGripper() {
  if (!jogger_) return fail("Cannot close the gripper: no workcell loaded");
  try {
    apply(jogger_->closeGripper());
    const auto& held = jogger_->world().held();
    emit statusChanged(held ? QString("Gripper closed on %1").arg(qs(*held))
                            : QString("Gripper closed: nothing between the fingers"));
  } catch (const std::exception& e) {
    return fail(QString("Cannot close the gripper: %1").arg(e.what()));
  }
  return true;
}

// --- partially automatic requests ---

std::optional<Plan> TeleopController::planAlign(const QString& part, int face, double standoff) {
  if (!jogger_) {
    fail("Cannot align: no workcell loaded");
    return std::nullopt;
  }
  try {
    const Scene& scene = jogger_->world();
    AlignRequest request;
    const Pose grip = Gripper(scene.gripper).gripPointInTool();
    request.tool_axis.point = grip.translation();
    request.tool_axis.direction = grip.linear().col(2);
    request.part = part.toStdString();
    request.part_axis = faceAxis(scene, request.part, face);
    request.standoff = standoff;
    request.facing = true;
    return handey::planAlign(scene, request);
  } catch (const std::exception& e) {
    fail(QString("Cannot align: %1").arg(e.what()));
  }
  return std::nullopt;
}

std::optional<Plan> TeleopController::planApproach(const QString& part, int grasp) {
  if (!jogger_) {
    fail("Cannot approach: no workcell loaded");
    return std::nullopt;
  }
  try {
    const Task* task = task_ && !task_->steps.empty() ? &*task_ : nullptr;
    return planApproachToGrasp(jogger_->world(), part.toStdString(), grasp, task);
  } catch (const std::exception& e) {
    fail(QString("Cannot approach the grasp: %1").arg(e.what()));
  }
  return std::nullopt;
}

std::optional<Plan> TeleopController::planToGoal(bool release) {
  if (!jogger_) {
    fail("Cannot move to the goal: no workcell loaded");
    return std::nullopt;
  }
  if (!task_ || task_->steps.empty()) {
    fail("Cannot move to the goal: no task stated");
    return std::nullopt;
  }
  try {
    return handey::planToGoal(jogger_->world(), *task_, -1, release);
  } catch (const std::exception& e) {
    fail(QString("Cannot move to the goal: %1").arg(e.what()));
  }
  return std::nullopt;
}

std::optional<Plan> TeleopController::planPutDown(int placement) {
  if (!jogger_) {
    fail("Cannot put down: no workcell loaded");
    return std::nullopt;
  }
  try {
    return handey::planPutDown(jogger_->world(), placement);
  } catch (const std::exception& e) {
    fail(QString("Cannot put down: %1").arg(e.what()));
  }
  return std::nullopt;
}

}  // namespace handey
