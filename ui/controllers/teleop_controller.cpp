#include "ui/controllers/teleop_controller.hpp"

#include <Eigen/Geometry>
#include <QCoreApplication>
#include <QElapsedTimer>
#include <QStringList>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

#include "core/common/error.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_jog.hpp"
#include "core/perception/occupancy.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/partial.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

QString qs(const std::string& text) { return QString::fromStdString(text); }

std::string key(const QString& text) { return text.toStdString(); }

// "px,py,pz,dx,dy,dz" in the tool link's frame; throws InputError naming the field.
Axis parseToolAxis(const QString& text) {
  const QStringList words = text.split(',', Qt::SkipEmptyParts);
  if (words.size() != 6)
    throw InputError("", "tool axis",
                     "'" + key(text) + "' is not px,py,pz,dx,dy,dz (six numbers, metres)");
  double v[6];
  for (int i = 0; i < 6; ++i) {
    bool ok = false;
    v[i] = words[i].trimmed().toDouble(&ok);
    if (!ok || !std::isfinite(v[i]))
      throw InputError("", "tool axis", "'" + key(words[i]) + "' is not a finite number");
  }
  Axis axis;
  axis.point = Eigen::Vector3d(v[0], v[1], v[2]);
  axis.direction = Eigen::Vector3d(v[3], v[4], v[5]);
  if (axis.direction.norm() < 1e-9)
    throw InputError("", "tool axis", "the direction (dx,dy,dz) is zero");
  axis.direction.normalize();
  return axis;
}

// The plan of a partially automatic request in `world`; throws InputError for bad input.
Plan makePartialPlan(const Scene& world, const std::optional<Task>& task,
                     const PartialRequest& request) {
  const Task* stated = task && !task->steps.empty() ? &*task : nullptr;
  switch (request.kind) {
    case PartialRequest::Kind::Align: {
      AlignRequest align;
      const Pose grip = Gripper(world.gripper).gripPointInTool();
      align.tool_axis.point = grip.translation();
      align.tool_axis.direction =
          grip.linear().col(request.tool_axis == PartialRequest::ToolAxis::Closing ? 1 : 2);
      if (request.tool_axis == PartialRequest::ToolAxis::Custom) {
        align.tool_axis = parseToolAxis(request.tool_axis_text);
      }
      align.part = key(request.part);
      align.part_axis = faceAxis(world, align.part, request.face);
      align.standoff = request.standoff;
      align.facing = true;
      return planAlign(world, align);
    }
    case PartialRequest::Kind::Approach:
      return planApproachToGrasp(world, key(request.part), request.grasp, stated);
    case PartialRequest::Kind::ToGoal:
      if (!stated) throw InputError("", "task", "no task stated");
      return planToGoal(world, *stated, -1, request.release);
    case PartialRequest::Kind::PutDown:
      return planPutDown(world, request.placement);
  }
  throw InputError("", "request", "unknown request");
}

QString verbOf(const PartialRequest& request) {
  switch (request.kind) {
    case PartialRequest::Kind::Align:
      return "Cannot align";
    case PartialRequest::Kind::Approach:
      return "Cannot approach the grasp";
    case PartialRequest::Kind::ToGoal:
      return "Cannot move to the goal";
    case PartialRequest::Kind::PutDown:
      return "Cannot put down";
  }
  return "Cannot plan";
}

}  // namespace

// Evaluates monitor samples in order on its own thread. A sample that only moves the arm
// replaces one still waiting with the same gripper state, so a slow evaluation (a path being
// planned) makes the monitor skip to the newest arm pose instead of falling behind; every
// gripper change is still evaluated, so grasps and releases are never missed.
class MonitorWorker {
 public:
  using Deliver = std::function<void(unsigned generation, std::vector<AlarmEvent> events,
                                     std::vector<Alarm> active, QString error)>;

  explicit MonitorWorker(Deliver deliver)
      : deliver_(std::move(deliver)), thread_([this] { run(); }) {}
  ~MonitorWorker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  MonitorWorker(const MonitorWorker&) = delete;
  MonitorWorker& operator=(const MonitorWorker&) = delete;

  /// True when the sample was queued as a new item; false when it replaced a waiting one.
  bool post(unsigned generation, std::shared_ptr<Monitor> monitor, TeleopSample sample) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!queue_.empty() && queue_.back().generation == generation &&
          queue_.back().sample.opening == sample.opening) {
        queue_.back().sample = std::move(sample);
        return false;
      }
      queue_.push_back({generation, std::move(monitor), std::move(sample)});
    }
    wake_.notify_one();
    return true;
  }

 private:
  struct Item {
    unsigned generation = 0;
    std::shared_ptr<Monitor> monitor;
    TeleopSample sample;
  };

  void run() {
    for (;;) {
      Item item;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
        if (stop_) return;
        item = std::move(queue_.front());
        queue_.pop_front();
      }
      try {
        std::vector<AlarmEvent> events = item.monitor->update(item.sample);
        deliver_(item.generation, std::move(events), item.monitor->active(), {});
      } catch (const std::exception& e) {
        deliver_(item.generation, {}, {}, QString::fromStdString(e.what()));
      }
    }
  }

  Deliver deliver_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Item> queue_;
  bool stop_ = false;
  std::thread thread_;
};

struct TeleopController::PartialJob {
  PartialRequest request;
  Scene world;
  std::optional<Task> task;
  std::string fingerprint;  ///< of the world it was planned in
  std::optional<Plan> plan;
  std::string error;
};

TeleopController::TeleopController(WorkcellController* workcell, QObject* parent)
    : QObject(parent), workcell_(workcell) {
  qRegisterMetaType<handey::JogResult>("handey::JogResult");
  qRegisterMetaType<handey::Alarm>("handey::Alarm");
  qRegisterMetaType<handey::Scene>("handey::Scene");
  qRegisterMetaType<handey::Plan>("handey::Plan");
  timer_.setInterval(1000 / kRateHz);
  connect(&timer_, &QTimer::timeout, this, [this] {
    if (!stepOnce()) stopJog();
  });
  watch_timer_.setInterval(1000 / kRobotRateHz);
  connect(&watch_timer_, &QTimer::timeout, this, &TeleopController::watchTick);
  worker_ =
      std::make_unique<MonitorWorker>([this](unsigned generation, std::vector<AlarmEvent> events,
                                             std::vector<Alarm> active, QString error) {
        QMetaObject::invokeMethod(
            this,
            [this, generation, events = std::move(events), active = std::move(active), error] {
              onMonitorResult(generation, events, active, error);
            },
            Qt::QueuedConnection);
      });
}

TeleopController::~TeleopController() {
  worker_.reset();  // joins: no evaluation runs or reports after this
  partial_background_.wait();
}

const Scene* TeleopController::world() const { return jogger_ ? &jogger_->world() : nullptr; }

int TeleopController::dof() const { return jogger_ ? static_cast<int>(jogger_->q().size()) : 0; }

bool TeleopController::fail(const QString& message) {
  emit errorOccurred(message);
  return false;
}

bool TeleopController::setScene(const Scene& scene) {
  stopJog();
  try {
    JogOptions jog;
    jog.model = Workcell::forScene(scene, workcell_ ? workcell_->model() : nullptr);
    auto jogger = std::make_unique<Jogger>(scene, jog);
    const ArmModelPtr arm = jog.model->armPtr();
    QStringList names;
    for (int i = 0; i < arm->dof(); ++i) {
      const std::string& name = arm->joints()[static_cast<std::size_t>(i)].name;
      names << (name.empty() ? QString("joint %1").arg(i + 1) : qs(name));
    }
    jogger_ = std::move(jogger);
    joint_names_ = names;
    sensed_ = SensedOccupancy{};
    try {
      sensed_ = senseOccupancy(scene, 1, {});
    } catch (const std::exception&) {
      // No view of the V-area to simulate: the monitor watches the modelled bodies alone.
    }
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
  ++generation_;
  const bool had_alarms = !monitor_active_.empty();
  for (const Alarm& alarm : monitor_active_) {
    timeline_.push_back({AlarmEvent::Type::Cleared, clock_, alarm});
    emit alarmCleared(alarm);
  }
  monitor_active_.clear();
  mergeActive();
  monitor_blocker_.clear();
  if (!monitoring_) {
    if (had_alarms) emit alarmsChanged();
    updateWatch();
    return;
  }
  if (!jogger_) {
    monitor_blocker_ = "no workcell";
  } else if (!task_ || task_->steps.empty()) {
    monitor_blocker_ = "no task stated";
  } else {
    try {
      Scene watched = jogger_->world();
      watched.sensed = sensed_;
      MonitorOptions options;
      options.model = workcell_ ? workcell_->model() : nullptr;
      monitor_ = std::make_shared<Monitor>(watched, *task_, options);
    } catch (const std::exception& e) {
      monitor_blocker_ = QString("the task cannot be monitored: %1").arg(e.what());
    }
  }
  if (monitor_ && last_) feedMonitor(*last_);
  if (had_alarms) emit alarmsChanged();
  if (!monitor_blocker_.isEmpty()) emit statusChanged("Monitor off: " + monitor_blocker_);
  updateWatch();
}

void TeleopController::feedMonitor(const JogResult& result) {
  if (!monitor_) return;
  TeleopSample sample;
  sample.time = clock_;
  sample.q = result.q;
  sample.opening = jogger_->opening();
  if (worker_->post(generation_, monitor_, std::move(sample))) {
    ++pending_;
    posted_.push_back(std::chrono::steady_clock::now());
  }
}

void TeleopController::onMonitorResult(unsigned generation, const std::vector<AlarmEvent>& events,
                                       const std::vector<Alarm>& active, const QString& error) {
  --pending_;
  if (!posted_.empty()) {
    latencies_ms_.push_back(std::chrono::duration<double, std::milli>(
                                std::chrono::steady_clock::now() - posted_.front())
                                .count());
    posted_.pop_front();
    if (latencies_ms_.size() > 500) latencies_ms_.pop_front();
  }
  if (generation != generation_) return;  // a monitor since replaced
  if (!error.isEmpty()) {
    monitor_.reset();
    ++generation_;
    monitor_blocker_ = QString("the monitor stopped: %1").arg(error);
    emit errorOccurred("Monitor: " + error);
    return;
  }
  monitor_active_ = active;
  mergeActive();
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

bool TeleopController::waitForMonitor(int timeout_ms) {
  QElapsedTimer clock;
  clock.start();
  while (pending_ > 0 && clock.elapsed() < timeout_ms) {
    QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
    if (pending_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  QCoreApplication::processEvents();
  return pending_ == 0;
}

void TeleopController::mergeActive() {
  active_ = own_alarms_;
  active_.insert(active_.end(), monitor_active_.begin(), monitor_active_.end());
  std::stable_sort(active_.begin(), active_.end(), [](const Alarm& a, const Alarm& b) {
    return static_cast<int>(a.severity) > static_cast<int>(b.severity);
  });
}

void TeleopController::raiseAlarm(const Alarm& alarm) {
  clearAlarm(alarm.kind);
  Alarm raised = alarm;
  raised.raised_at = clock_;
  own_alarms_.push_back(raised);
  mergeActive();
  timeline_.push_back({AlarmEvent::Type::Raised, clock_, raised});
  emit alarmRaised(raised);
  emit alarmsChanged();
}

void TeleopController::clearAlarm(AlarmKind kind) {
  bool any = false;
  for (auto it = own_alarms_.begin(); it != own_alarms_.end();) {
    if (it->kind != kind) {
      ++it;
      continue;
    }
    timeline_.push_back({AlarmEvent::Type::Cleared, clock_, *it});
    emit alarmCleared(*it);
    it = own_alarms_.erase(it);
    any = true;
  }
  if (!any) return;
  mergeActive();
  emit alarmsChanged();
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
    updateWatch();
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
  if (stream_) {
    // The key released: the controller stops the arm now (its deadman would, 0.1 s later).
    try {
      stream_->stop();
      settle_polls_ = 50;  // then the model takes where the arm comes to rest (up to 1 s)
      QTimer::singleShot(20, this, &TeleopController::settleFromRobot);
    } catch (const std::exception& e) {
      stream_.reset();
      emit errorOccurred(
          QString("The robot did not take the stop: %1 (its deadman stops it)").arg(e.what()));
    }
  }
  if (!timer_.isActive()) return;
  timer_.stop();
  emit joggingChanged(false);
  updateWatch();
}

void TeleopController::setSpeed(double speed) {
  if (!std::isfinite(speed)) return;
  speed_ = std::clamp(speed, 0.05, 1.0);
}

void TeleopController::setFrame(JogFrame frame) { frame_ = frame; }

void TeleopController::setRobot(std::shared_ptr<RobotDriver> robot,
                                const NetworkRobotOptions* link) {
  stopJog();
  commanded_q_.resize(0);
  stream_.reset();
  observer_.reset();
  robot_ = std::dynamic_pointer_cast<NetworkRobot>(robot);
  link_.reset();
  if (robot_ && link) link_ = std::make_unique<NetworkRobotOptions>(*link);
  timer_.setInterval(1000 / (robot_ ? kRobotRateHz : kRateHz));
  emit statusChanged(robot_ ? tr("Jogs drive the connected robot") : tr("Jogs move the model"));
  updateWatch();
}

void TeleopController::setRobotBusy(bool busy) {
  robot_busy_ = busy;
  updateWatch();
}

void TeleopController::updateWatch() {
  const bool watch = robot_ && link_ && monitorActive() && !timer_.isActive() && !robot_busy_;
  if (watch && !watch_timer_.isActive()) watch_timer_.start();
  if (!watch && watch_timer_.isActive()) watch_timer_.stop();
}

// One state of the watched controller: the model and the view follow it, the monitor judges
// it. No state within 0.1 s: the arm's state is unknown.
void TeleopController::watchTick() {
  if (!jogger_ || !link_) return;
  try {
    if (!observer_) {
      NetworkRobotOptions o = *link_;
      o.observer = true;
      o.reply_timeout = std::chrono::milliseconds(100);
      o.connect_timeout = std::chrono::milliseconds(500);
      observer_ = std::make_unique<NetworkRobot>(o);
    }
    observer_->refreshState();
  } catch (const std::exception& e) {
    observer_.reset();
    watch_timer_.stop();
    Alarm alarm;
    alarm.kind = AlarmKind::RobotStateUnknown;
    alarm.severity = AlarmSeverity::Critical;
    alarm.subject = "robot";
    alarm.message = std::string("the controller stopped reporting its state (") + e.what() +
                    "): where the arm is and what it holds are unknown";
    raiseAlarm(alarm);
    return;
  }
  ++watched_;
  if (!modelAtReported(observer_->currentJoints())) {
    watch_timer_.stop();
    return;
  }
  clock_ += kRobotStepS - kStepS;  // apply() counts a model step
  apply(jogger_->current());
}

// After a jog of the robot: the arm brakes for a moment after the stop; once the controller
// reports it at rest, the model (and what a partial request plans from) is put there.
void TeleopController::settleFromRobot() {
  if (!robot_ || !jogger_ || timer_.isActive() || robot_busy_ || settle_polls_ <= 0) return;
  --settle_polls_;
  try {
    robot_->refreshState();
  } catch (const std::exception& e) {
    settle_polls_ = 0;
    fail(QString("Cannot read where the robot stopped: %1").arg(e.what()));
    return;
  }
  const Eigen::VectorXd& v = robot_->reportedVelocity();
  if (v.size() > 0 && v.cwiseAbs().maxCoeff() > 0.0 && settle_polls_ > 0) {
    QTimer::singleShot(20, this, &TeleopController::settleFromRobot);
    return;
  }
  settle_polls_ = 0;
  if (!modelAtReported(robot_->currentJoints())) return;
  commanded_q_.resize(0);
  clock_ -= kStepS;  // not a step: apply() counts one
  apply(jogger_->current());
  emit robotSettled();
}

// The model's arm where the controller reports it; false (errorOccurred) for joints the
// model cannot take.
bool TeleopController::modelAtReported(const Eigen::VectorXd& q) {
  try {
    jogger_->moveModelTo(q);
  } catch (const std::exception& e) {
    return fail(QString("The controller reports joints the model cannot take: %1").arg(e.what()));
  }
  return true;
}

double TeleopController::monitorLatencyMs() const {
  if (latencies_ms_.empty()) return -1.0;
  std::vector<double> v(latencies_ms_.begin(), latencies_ms_.end());
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// One period of a jog of the connected robot: the look-ahead decides the step from where the
// controller reports the arm, the step goes to the controller as servo speeds, and the model
// follows the arm the controller then reports.
bool TeleopController::stepRobot() {
  if (robot_busy_) {
    stopJog();
    return fail("Cannot jog the robot: a plan is executing on it");
  }
  try {
    if (!stream_)
      stream_ = std::make_unique<RobotJogStream>(jogger_->world(), *robot_, jogger_->options());
    RobotJogTick tick;
    if (command_.kind == JogCommand::Kind::Joint) {
      tick = stream_->jogJoint("joint " + std::to_string(command_.index + 1),
                               command_.direction * speed_, kRobotStepS);
    } else {
      tick = stream_->jogCartesian(commandTwist(), kRobotStepS);
    }
    jogger_->moveModelTo(tick.reported_q);
    commanded_q_ = tick.look_ahead.q;
    JogResult result = std::move(tick.look_ahead);
    result.q = tick.reported_q;  // the arm as the controller reports it
    if (result.reason.empty() && !tick.controller_note.empty()) {
      result.reason = "controller: " + tick.controller_note;
      if (result.status == JogResult::Status::Moved) result.status = JogResult::Status::Slowed;
    }
    clock_ += kRobotStepS - kStepS;  // apply() counts a model step
    return apply(std::move(result));
  } catch (const std::exception& e) {
    command_ = {};
    timer_.stop();
    emit joggingChanged(false);
    stream_.reset();
    return fail(QString("Jog of the robot stopped: %1").arg(e.what()));
  }
}

// The held Cartesian command as a twist of the tool point, at the speed setting.
JogTwist TeleopController::commandTwist() const {
  JogTwist twist;
  twist.frame = frame_;
  const Eigen::Vector3d axis = Eigen::Vector3d::Unit(command_.index) * command_.direction;
  if (command_.kind == JogCommand::Kind::Translate) {
    twist.linear = axis * kMaxLinear * speed_;
  } else {
    twist.angular = axis * kMaxAngular * speed_;
  }
  return twist;
}

bool TeleopController::stepOnce() {
  if (!jogger_) return fail("Cannot jog: no workcell loaded");
  if (robot_ && command_.kind != JogCommand::Kind::None) return stepRobot();
  try {
    switch (command_.kind) {
      case JogCommand::Kind::None:
        return false;
      case JogCommand::Kind::Joint:
        return apply(jogger_->jogJoint(command_.index, command_.direction * speed_, kStepS));
      case JogCommand::Kind::Translate:
      case JogCommand::Kind::Rotate:
        return apply(jogger_->jogCartesian(commandTwist(), kStepS));
    }
  } catch (const std::exception& e) {
    stopJog();
    return fail(QString("Jog refused: %1").arg(e.what()));
  }
  return false;
}

// Connected: the gripper command the model's step ended at goes to the controller, which
// decides whether its fingers hold something; a model that disagrees is reported.
bool TeleopController::gripRobot() {
  if (!robot_) return true;
  if (robot_busy_) return fail("Cannot move the robot's gripper: a plan is executing on it");
  try {
    robot_->setGripper(jogger_->opening());
  } catch (const std::exception& e) {
    return fail(QString("The robot's gripper refused: %1").arg(e.what()));
  }
  const std::optional<bool> holds = robot_->holding();
  if (holds && *holds != jogger_->world().held().has_value()) {
    emit errorOccurred(*holds ? tr("The robot's gripper holds something the model does not")
                              : tr("The robot's gripper holds nothing, the model a part"));
  }
  return true;
}

bool TeleopController::openGripper() {
  if (!jogger_) return fail("Cannot open the gripper: no workcell loaded");
  if (robot_ && robot_busy_)
    return fail("Cannot open the robot's gripper: a plan is executing on it");
  try {
    const bool held = jogger_->world().held().has_value();
    apply(jogger_->openGripper());
    if (!gripRobot()) return false;
    emit statusChanged(held ? "Gripper opened: part released" : "Gripper opened");
  } catch (const std::exception& e) {
    return fail(QString("Cannot open the gripper: %1").arg(e.what()));
  }
  return true;
}

bool TeleopController::closeGripper() {
  if (!jogger_) return fail("Cannot close the gripper: no workcell loaded");
  if (robot_ && robot_busy_)
    return fail("Cannot close the robot's gripper: a plan is executing on it");
  try {
    apply(jogger_->closeGripper());
    if (!gripRobot()) return false;
    const auto& held = jogger_->world().held();
    emit statusChanged(held ? QString("Gripper closed on %1").arg(qs(*held))
                            : QString("Gripper closed: nothing between the fingers"));
  } catch (const std::exception& e) {
    return fail(QString("Cannot close the gripper: %1").arg(e.what()));
  }
  return true;
}

// --- partially automatic requests ---

std::optional<Plan> TeleopController::planPartial(const PartialRequest& request) {
  if (!jogger_) {
    fail(verbOf(request) + ": no workcell loaded");
    return std::nullopt;
  }
  try {
    return makePartialPlan(jogger_->world(), task_, request);
  } catch (const std::exception& e) {
    fail(QString("%1: %2").arg(verbOf(request), e.what()));
  }
  return std::nullopt;
}

std::optional<Plan> TeleopController::planAlign(const QString& part, int face, double standoff) {
  PartialRequest request;
  request.kind = PartialRequest::Kind::Align;
  request.part = part;
  request.face = face;
  request.standoff = standoff;
  return planPartial(request);
}

std::optional<Plan> TeleopController::planApproach(const QString& part, int grasp) {
  PartialRequest request;
  request.kind = PartialRequest::Kind::Approach;
  request.part = part;
  request.grasp = grasp;
  return planPartial(request);
}

std::optional<Plan> TeleopController::planToGoal(bool release) {
  PartialRequest request;
  request.kind = PartialRequest::Kind::ToGoal;
  request.release = release;
  return planPartial(request);
}

std::optional<Plan> TeleopController::planPutDown(int placement) {
  PartialRequest request;
  request.kind = PartialRequest::Kind::PutDown;
  request.placement = placement;
  return planPartial(request);
}

bool TeleopController::requestPartial(const PartialRequest& request) {
  const QString title = request.title.isEmpty() ? verbOf(request) : request.title;
  if (partial_background_.running()) {
    emit partialFailed(title, tr("another request is being planned"));
    return false;
  }
  if (!jogger_) {
    emit partialFailed(title, tr("no workcell loaded"));
    return false;
  }
  auto job = std::make_shared<PartialJob>();
  job->request = request;
  job->request.title = title;
  job->world = jogger_->world();
  job->task = task_;
  job->fingerprint = sceneFingerprint(job->world);
  partial_job_ = job;
  partial_background_.start(
      this,
      [job] {
        try {
          job->plan = makePartialPlan(job->world, job->task, job->request);
        } catch (const std::exception& e) {
          job->error = e.what();
        }
      },
      [this] { onPartialDone(); });
  emit statusChanged(tr("%1: planning ...").arg(title));
  emit partialBusyChanged(true);
  return true;
}

void TeleopController::onPartialDone() {
  const std::shared_ptr<PartialJob> job = std::move(partial_job_);
  const QString title = job->request.title;
  emit partialBusyChanged(false);
  if (!job->plan) {
    emit partialFailed(title, qs(job->error.empty() ? "the planner returned nothing" : job->error));
    return;
  }
  if (!jogger_ || sceneFingerprint(jogger_->world()) != job->fingerprint) {
    emit partialFailed(title, tr("the arm or the parts moved while it was planned: ask again"));
    return;
  }
  emit partialPlanned(title, job->world, *job->plan);
}

}  // namespace handey
