#include "ui/controllers/plan_controller.hpp"

#include <QFileInfo>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <utility>

#include "core/exec/simulated_robot.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

QString qs(const std::string& text) { return QString::fromStdString(text); }

constexpr int kFrameIntervalMs = 30;

}  // namespace

struct PlanController::PlanJob {
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double elapsed_ms = 0.0;
  Scene scene;
  WorkcellPtr model;  // the window's workcell model, when the scene is a state of it
  Task task;
  InterpreterOptions options;
  std::atomic<bool> cancel{false};
  std::optional<Plan> plan;
  ArmModelPtr arm;
  std::string error;
};

struct PlanController::ExecJob {
  Plan plan;
  Approval approval;
  Scene world;
  WorkcellPtr model;  // the window's workcell model (the simulated robot takes its worlds)
  ArmModelPtr arm;
  std::shared_ptr<RobotDriver> driver;  ///< null: a simulated robot of the world
  std::atomic<bool> cancel{false};
  std::optional<ExecutionReport> report;
  std::string error;
};

PlanController::PlanController(QObject* parent) : QObject(parent) {
  qRegisterMetaType<handey::ExecutionReport>("handey::ExecutionReport");
  qRegisterMetaType<handey::PlanController::State>("handey::PlanController::State");
  timer_.setInterval(kFrameIntervalMs);
  connect(&timer_, &QTimer::timeout, this, &PlanController::onTick);
}

PlanController::~PlanController() {
  if (background_.running()) {
    if (plan_job_) plan_job_->cancel = true;
    if (exec_job_) exec_job_->cancel = true;
    background_.wait();
  }
}

void PlanController::setState(State state) {
  if (state_ == state) return;
  state_ = state;
  emit stateChanged(state_);
}

// --- planning ---

bool PlanController::plan(const Scene& scene, const Task& task) {
  if (isBusy()) {
    emit errorOccurred(state_ == State::Planning ? "Cannot plan: planning is already running"
                                                 : "Cannot plan while the plan is executing");
    return false;
  }
  pause();
  const bool was_approved = isApproved();
  task_fingerprint_ = taskFingerprint(task);
  plan_.reset();
  approval_ = {};
  execution_.reset();
  markers_.clear();
  playback_.unload();
  stages_.clear();
  stage_start_ms_.clear();
  planning_ms_ = -1.0;
  planned_steps_ = static_cast<int>(task.steps.size());
  world_ = scene;
  world_fingerprint_ = sceneFingerprint(scene);
  if (was_approved) emit approvalChanged(false);

  auto job = std::make_shared<PlanJob>();
  job->scene = scene;
  job->model = model_;
  job->task = task;
  job->options = options_;
  job->options.stop = StopCondition::after(0.0, &job->cancel);
  // Called in the planning thread; the signal is delivered in this object's thread. The job
  // outlives the planning thread, so a raw pointer (not a shared_ptr cycle) is safe here.
  PlanJob* raw = job.get();
  job->options.progress = [this, raw](const std::string& stage, int step) {
    const double at_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - raw->start)
            .count();
    QMetaObject::invokeMethod(
        this,
        [this, name = qs(stage), step, at_ms] {
          stages_.emplace_back(name, step);
          stage_start_ms_.push_back(at_ms);
          emit stageStarted(name, step);
        },
        Qt::QueuedConnection);
  };
  plan_job_ = job;
  setState(State::Planning);
  emit statusChanged(QString("Planning %1 step(s) ...").arg(task.steps.size()));
  background_.start(
      this,
      [job] {
        try {
          // The model is built here, off the window's thread, only when the scene is not a
          // state of the window's.
          const WorkcellPtr model = Workcell::forScene(job->scene, job->model);
          job->plan = planTask(model, job->scene, job->task, job->options, job->scene.source,
                               job->task.source);
          job->elapsed_ms = std::chrono::duration<double, std::milli>(
                                std::chrono::steady_clock::now() - job->start)
                                .count();
          job->arm = model->armPtr();
          job->model = model;
        } catch (const std::exception& e) {
          job->error = e.what();
        }
      },
      [this] { onPlanningDone(); });
  return true;
}

bool PlanController::setPlan(const Scene& scene, const Plan& plan) {
  if (isBusy()) {
    emit errorOccurred("Cannot take the plan while planning or executing");
    return false;
  }
  ArmModelPtr arm;
  try {
    arm = model_ && model_->fits(scene) ? model_->armPtr() : loadSceneArm(scene, false);
  } catch (const std::exception& e) {
    emit errorOccurred(QString("Cannot take the plan: %1").arg(e.what()));
    return false;
  }
  pause();
  const bool was_approved = isApproved();
  approval_ = {};
  execution_.reset();
  stages_.clear();
  stage_start_ms_.clear();
  planning_ms_ = 0.0;
  planned_steps_ = 0;
  world_ = scene;
  world_fingerprint_ = sceneFingerprint(scene);
  plan_ = plan;
  arm_ = std::move(arm);
  if (was_approved) emit approvalChanged(false);
  presentPlan("Plan taken");
  return true;
}

void PlanController::presentPlan(const char* verb) {
  buildTimeline();
  seek(0.0);
  setState(State::Planned);
  if (plan_->status == Plan::Status::Ok) {
    emit statusChanged(QString("%1: %2 operations, %3 s of motion")
                           .arg(verb)
                           .arg(plan_->ops.size())
                           .arg(playback_.duration(), 0, 'f', 1));
    emit planned(true);
  } else {
    emit statusChanged(QString("Planning failed at %1: %2")
                           .arg(qs(plan_->failed_stage), qs(plan_->failure_reason)));
    emit failed(qs(plan_->failed_stage), qs(plan_->failure_reason), rejectedText());
    emit planned(false);
  }
}

void PlanController::cancel() {
  if (plan_job_) plan_job_->cancel = true;
  if (exec_job_) exec_job_->cancel = true;
}

void PlanController::onPlanningDone() {
  const std::shared_ptr<PlanJob> job = std::move(plan_job_);
  planning_ms_ = job->elapsed_ms;
  if (!job->error.empty() || !job->plan) {
    // Bad input (a missing part, inconsistent relations): there is no plan to show.
    const QString reason = qs(job->error.empty() ? "the interpreter returned nothing" : job->error);
    setState(State::Empty);
    emit errorOccurred("Cannot plan: " + reason);
    emit failed("input", reason, {});
    emit planned(false);
    return;
  }
  plan_ = std::move(*job->plan);
  arm_ = job->arm;
  presentPlan("Planned");
}

QStringList PlanController::rejectedText() const {
  QStringList list;
  if (!plan_) return list;
  for (const Rejection& r : plan_->rejected) {
    list << QString("%1 (%2): %3").arg(qs(r.candidate), qs(r.stage), qs(r.reason));
  }
  return list;
}

double PlanController::stageTimeMs(int index) const {
  if (index < 0 || index >= static_cast<int>(stage_start_ms_.size())) return -1.0;
  const std::size_t i = static_cast<std::size_t>(index);
  if (i + 1 < stage_start_ms_.size()) return stage_start_ms_[i + 1] - stage_start_ms_[i];
  return planning_ms_ < 0.0 ? -1.0 : std::max(0.0, planning_ms_ - stage_start_ms_[i]);
}

QString PlanController::stageOutcome(int index) const {
  const int count = static_cast<int>(stages_.size());
  if (index < 0 || index >= count) return {};
  if (index + 1 < count) return "ok";
  if (state_ == State::Planning) return "running";
  // The last stage seen is where a failed planning stopped: bad input, a cancel or a failure.
  if (!plan_) return "failed";
  if (plan_->status == Plan::Status::Ok) return "ok";
  return plan_->failed_stage == "cancelled" ? "cancelled" : "failed";
}

int PlanController::expectedStageCount() const {
  int regrasps = 0;
  for (const auto& [stage, step] : stages_) regrasps += stage == "regrasp";
  return 6 * std::max(planned_steps_, 1) + 1 + regrasps;
}

double PlanController::planningProgress() const {
  if (state_ != State::Planning) return 1.0;
  // A stage seen has started, not finished: count it as half done.
  const double done = std::max(0.0, static_cast<double>(stages_.size()) - 0.5);
  return std::clamp(done / expectedStageCount(), 0.0, 0.99);
}

QString PlanController::operationText(int op) const {
  if (!plan_ || op < 0 || op >= static_cast<int>(plan_->ops.size())) return {};
  const PlanOp& o = plan_->ops[static_cast<std::size_t>(op)];
  const QString part = qs(o.part);
  QString text;
  switch (o.kind) {
    case PlanOp::Kind::Sense:
      text = QString("sense: locate %1 in a depth map").arg(part);
      // Poses the map could not tell apart, and what a second look would do (plan.hpp).
      for (const PlannedStep& step : plan_->task_steps) {
        if (step.index == o.task_step && !step.located_note.empty()) {
          text += " (" + qs(step.located_note) + ")";
        }
      }
      break;
    case PlanOp::Kind::Move:
      text = o.purpose.empty() ? QString("move") : "move (" + qs(o.purpose) + ")";
      if (!o.part.empty()) text += ", holding " + part;
      break;
    case PlanOp::Kind::Open:
      text = QString("open the gripper to %1 mm").arg(o.opening * 1000.0, 0, 'f', 0);
      break;
    case PlanOp::Kind::Close:
      text = QString("close the gripper to %1 mm").arg(o.opening * 1000.0, 0, 'f', 0);
      break;
    case PlanOp::Kind::Affix:
      text = QString("grip %1").arg(part);
      break;
    case PlanOp::Kind::Unfix:
      text = QString("release %1").arg(part);
      break;
  }
  return QString("%1 of %2 (step %3): %4")
      .arg(op + 1)
      .arg(plan_->ops.size())
      .arg(o.task_step + 1)
      .arg(text);
}

bool PlanController::savePlan(const QString& path) {
  if (!plan_) {
    emit errorOccurred(QString("Cannot save the plan to %1: there is no plan").arg(path));
    return false;
  }
  try {
    handey::savePlan(*plan_, QFileInfo(path).absoluteFilePath().toStdString());
  } catch (const std::exception& e) {
    emit errorOccurred(QString("Cannot save the plan to %1: %2").arg(path, qs(e.what())));
    return false;
  }
  emit statusChanged(QString("Saved the plan to %1").arg(QFileInfo(path).fileName()));
  return true;
}

void PlanController::setModel(WorkcellPtr model) { model_ = std::move(model); }

void PlanController::setWorld(const Scene& scene) {
  world_ = scene;
  world_fingerprint_ = sceneFingerprint(scene);
  emit worldChanged();
  if (isStale()) emit statusChanged("The world has changed: the plan is stale");
}

bool PlanController::isApproved() const { return plan_ && !approval_.plan_digest.empty(); }

bool PlanController::isStale() const {
  return plan_ && world_ && plan_->scene_fingerprint != world_fingerprint_;
}

// --- playback ---

void PlanController::buildTimeline() {
  markers_.clear();
  if (!plan_ || !world_) {
    playback_.unload();
    return;
  }
  playback_.load(*plan_, *world_, arm_);
  for (const PlaybackMarker& m : playback_.markers()) {
    markers_.push_back({m.kind, m.time, m.op, m.task_step, m.part, m.pose, qs(m.label)});
  }
}

bool PlanController::seek(double t) {
  if (!plan_) {
    emit errorOccurred("Cannot seek: there is no plan");
    return false;
  }
  if (!std::isfinite(t)) {
    emit errorOccurred("Cannot seek to a time that is not a number");
    return false;
  }
  playback_.seek(t);
  emit frameChanged(playback_.currentTime());
  return true;
}

void PlanController::play() {
  if (!plan_ || playback_.duration() <= 0.0) {
    emit errorOccurred("Nothing to play: there is no plan with motion");
    return;
  }
  if (playback_.isPlaying()) return;
  if (playback_.play()) emit frameChanged(playback_.currentTime());  // back to the start
  clock_.start();
  timer_.start();
  emit playingChanged(true);
}

void PlanController::pause() {
  if (!playback_.isPlaying()) return;
  playback_.pause();
  timer_.stop();
  emit playingChanged(false);
}

void PlanController::onTick() {
  const bool finished = playback_.advance(static_cast<double>(clock_.restart()) / 1000.0);
  emit frameChanged(playback_.currentTime());
  if (finished) {  // the playback has stopped at the end
    timer_.stop();
    emit playingChanged(false);
    emit playbackFinished();
  }
}

bool PlanController::stepForward() {
  if (!plan_) {
    emit errorOccurred("Cannot step: there is no plan");
    return false;
  }
  return seek(playback_.nextBoundary());
}

bool PlanController::stepBackward() {
  if (!plan_) {
    emit errorOccurred("Cannot step: there is no plan");
    return false;
  }
  return seek(playback_.previousBoundary());
}

bool PlanController::setSpeed(double speed) {
  if (!playback_.setSpeed(speed)) {
    emit errorOccurred(
        QString("Rejected playback speed %1: it must be above 0 and at most 1000").arg(speed));
    return false;
  }
  return true;
}

// --- approval and execution ---

bool PlanController::approve() {
  QString why;
  if (!plan_)
    why = "there is no plan";
  else if (isBusy())
    why = "planning or execution is running";
  else if (plan_->status != Plan::Status::Ok)
    why = QString("the plan failed at %1").arg(qs(plan_->failed_stage));
  else if (isStale())
    why = "the world has changed since the plan was made: plan again";
  else if (taskEdited())
    why = "the task was edited since the plan was made: plan again";
  if (!why.isEmpty()) {
    emit errorOccurred("Cannot approve: " + why);
    return false;
  }
  approval_ = handey::approve(*plan_);
  setState(State::Approved);
  emit approvalChanged(true);
  emit statusChanged("Plan approved");
  return true;
}

bool PlanController::reject() {
  if (!plan_ || isBusy()) {
    emit errorOccurred(plan_ ? "Cannot reject while planning or executing"
                             : "Cannot reject: there is no plan");
    return false;
  }
  const bool was = isApproved();
  approval_ = {};
  setState(State::Rejected);
  if (was) emit approvalChanged(false);
  emit statusChanged("Plan rejected");
  return true;
}

QString PlanController::executeBlocker() const {
  if (!plan_) return "there is no plan";
  if (isBusy()) return "planning or execution is running";
  if (!robot_blocker_.isEmpty()) return robot_blocker_;
  if (driver_ && !driver_->stateKnown())
    return "the robot's state is unknown (the link was lost): reconnect, check the world and "
           "approve a new plan";
  if (plan_->status != Plan::Status::Ok)
    return QString("the plan failed at %1: %2")
        .arg(qs(plan_->failed_stage), qs(plan_->failure_reason));
  if (state_ == State::Rejected) return "the operator rejected the plan";
  if (state_ == State::Executed) return "the plan has been executed already";
  if (taskEdited())
    return "the task was edited since the plan was made: plan it again and approve that plan";
  if (!isApproved()) return "the plan is not approved: review it and approve it first";
  if (isStale()) return "the plan is stale: the world has changed since it was made";
  return {};
}

bool PlanController::taskEdited() const {
  return plan_ && !plan_->task_fingerprint.empty() && !task_fingerprint_.empty() &&
         plan_->task_fingerprint != task_fingerprint_;
}

void PlanController::setTask(const Task& task) {
  task_fingerprint_ = taskFingerprint(task);
  if (!taskEdited() || isBusy()) return;
  if (isApproved()) {
    approval_ = {};
    setState(State::Planned);
    emit approvalChanged(false);
    emit statusChanged("The task was edited since the plan was made: its approval is withdrawn");
  }
}

void PlanController::refuse(const QString& reason) {
  ExecutionReport report;
  report.status = ExecutionReport::Status::Refused;
  report.reason = reason.toStdString();
  execution_ = report;
  emit errorOccurred("Execution refused: " + reason);
  emit executed(report);
}

bool PlanController::execute() {
  if (const QString why = executeBlocker(); !why.isEmpty()) {
    refuse(why);
    return false;
  }
  pause();
  auto job = std::make_shared<ExecJob>();
  job->plan = *plan_;
  job->approval = approval_;
  job->world = *world_;
  job->model = model_;
  job->arm = arm_;
  job->driver = driver_;
  exec_job_ = job;
  const int count = static_cast<int>(plan_->ops.size());
  setState(State::Executing);
  emit statusChanged(QString("Executing on the %1 ...").arg(robot_description_));
  background_.start(
      this,
      [job, this, count] {
        try {
          std::unique_ptr<SimulatedRobot> simulated;
          if (!job->driver) {
            SimulatedRobotOptions simulated_options;
            simulated_options.model = job->model;
            simulated = std::make_unique<SimulatedRobot>(job->world, simulated_options);
          }
          RobotDriver& robot = job->driver ? *job->driver : *simulated;
          ExecuteOptions options;
          options.arm = job->arm;
          options.cancel = &job->cancel;
          options.progress = [this, count](int index, int, const PlanOp&) {
            QMetaObject::invokeMethod(
                this, [this, index, count] { emit executionProgress(index, count); },
                Qt::QueuedConnection);
          };
          job->report = handey::execute(job->plan, job->approval, job->world, robot, options);
        } catch (const std::exception& e) {
          job->error = e.what();
        }
      },
      [this] { onExecutionDone(); });
  return true;
}

void PlanController::onExecutionDone() {
  const std::shared_ptr<ExecJob> job = std::move(exec_job_);
  ExecutionReport report;
  if (job->report) {
    report = *job->report;
  } else {
    report.status = ExecutionReport::Status::Failed;
    report.reason = job->error.empty() ? "the robot could not start" : job->error;
  }
  execution_ = report;
  const bool lost = job->driver && !job->driver->stateKnown();
  if (report.ops_executed > 0) {
    world_ = std::move(job->world);
  }
  // The link lost: the arm in the world is where the controller last said, not known to be.
  if (lost && world_) world_->state.known = false;
  if (world_) world_fingerprint_ = sceneFingerprint(*world_);
  setState(report.status == ExecutionReport::Status::Refused ? State::Approved : State::Executed);
  if (report.ops_executed > 0 || lost) emit worldChanged();
  if (report.status == ExecutionReport::Status::Completed) {
    emit statusChanged(QString("Executed %1 operations in %2 s of robot time")
                           .arg(report.ops_executed)
                           .arg(report.time_s, 0, 'f', 1));
  } else {
    emit errorOccurred(QString("Execution %1 after %2 operation(s): %3")
                           .arg(toString(report.status))
                           .arg(report.ops_executed)
                           .arg(qs(report.reason)));
  }
  if (lost) {
    const bool was = isApproved();
    approval_ = {};
    if (was) emit approvalChanged(false);
    emit robotStateLost(qs(report.reason));
  }
  emit executed(report);
}

bool PlanController::setRobot(std::shared_ptr<RobotDriver> driver, const QString& description,
                              const QString& blocker) {
  if (state_ == State::Executing) {
    emit errorOccurred("Cannot change the robot while a plan is executing");
    return false;
  }
  driver_ = std::move(driver);
  robot_description_ = description.isEmpty() ? QString("simulated robot") : description;
  robot_blocker_ = blocker;
  emit stateChanged(state_);  // what Execute says depends on the robot
  return true;
}

bool PlanController::adoptRobotState(const Eigen::VectorXd& q, double opening) {
  if (!world_ || isBusy()) return false;
  if (arm_ && q.size() != arm_->dof()) {
    emit errorOccurred(QString("The robot reports %1 joints, the world's arm has %2")
                           .arg(q.size())
                           .arg(arm_->dof()));
    return false;
  }
  std::vector<double> joints(q.data(), q.data() + q.size());
  // The world's arm where it is now (an empty state means at home).
  Eigen::VectorXd now;
  if (arm_) {
    now = sceneConfiguration(*world_, *arm_);
  } else {
    now = Eigen::Map<const Eigen::VectorXd>(world_->state.q.data(),
                                            static_cast<Eigen::Index>(world_->state.q.size()));
  }
  bool same = now.size() == q.size() && (q.size() == 0 || (now - q).cwiseAbs().maxCoeff() <= 1e-9);
  // An unset opening in the world means fully open.
  const double world_opening = world_->state.gripper_opening < 0 ? world_->gripper.opening_max
                                                                 : world_->state.gripper_opening;
  same = same && std::abs(world_opening - opening) <= 1e-9 && world_->state.known;
  if (same) return false;
  world_->state.known = true;  // read from the controller again
  world_->state.q = std::move(joints);
  world_->state.gripper_opening = opening;
  world_fingerprint_ = sceneFingerprint(*world_);
  emit worldChanged();
  emit statusChanged(plan_ ? "The world now has the arm where the robot controller says it is: "
                             "the plan is stale, plan again"
                           : "The world now has the arm where the robot controller says it is");
  return true;
}

}  // namespace handey
