#include "ui/controllers/mode_controller.hpp"

#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"

namespace handey {

const char* toString(OperatingMode mode) {
  switch (mode) {
    case OperatingMode::Autonomous:
      return "autonomous";
    case OperatingMode::PartiallyAutomatic:
      return "partially_automatic";
    case OperatingMode::Monitoring:
      return "monitoring";
  }
  return "?";
}

std::optional<OperatingMode> operatingModeFromString(const QString& text) {
  for (OperatingMode mode :
       {OperatingMode::Autonomous, OperatingMode::PartiallyAutomatic, OperatingMode::Monitoring}) {
    if (text == toString(mode)) return mode;
  }
  return std::nullopt;
}

QString modeLabel(OperatingMode mode) {
  switch (mode) {
    case OperatingMode::Autonomous:
      return QObject::tr("Autonomous");
    case OperatingMode::PartiallyAutomatic:
      return QObject::tr("Partially automatic");
    case OperatingMode::Monitoring:
      return QObject::tr("Monitoring");
  }
  return "?";
}

ModeController::ModeController(QObject* parent) : QObject(parent) {
  qRegisterMetaType<handey::OperatingMode>("handey::OperatingMode");
}

void ModeController::setMode(OperatingMode mode) {
  if (mode == mode_) return;
  mode_ = mode;
  emit modeChanged(mode_);
  emit statusChanged(tr("Mode: %1").arg(modeLabel(mode_)));
}

bool ModeController::setModeByName(const QString& name) {
  const std::optional<OperatingMode> mode = operatingModeFromString(name);
  if (!mode) {
    emit errorOccurred(
        tr("Unknown mode '%1' (autonomous, partially_automatic or monitoring)").arg(name));
    return false;
  }
  setMode(*mode);
  return true;
}

AutonomousReadiness ModeController::readiness(bool has_scene, const RelationController& relations,
                                              const PlanController& plans) {
  AutonomousReadiness r;
  r.scene = has_scene;
  r.task =
      !relations.partA().isEmpty() && !relations.partB().isEmpty() && relations.relationCount() > 0;
  const StepSolution::Status solved = relations.solution().status;
  r.solved = solved == StepSolution::Status::Ok || solved == StepSolution::Status::Underconstrained;
  r.planned = plans.hasPlan() && plans.plan().status == Plan::Status::Ok;
  r.approved = plans.isApproved();
  r.executable = plans.canExecute();
  r.executed = plans.state() == PlanController::State::Executed;
  if (!r.scene) {
    r.next = tr("Open a workcell scene (File > Open scene)");
  } else if (relations.partA().isEmpty() || relations.partB().isEmpty()) {
    r.next = tr("Choose the part A to place and the part B it goes on");
  } else if (relations.relationCount() == 0) {
    r.next = tr("Pick a face of A and a face of B, then Against, Parallel or Coplanar");
  } else if (!r.solved) {
    r.next = tr("Fix the relations: %1").arg(relations.solution().summary);
  } else if (plans.state() == PlanController::State::Planning) {
    r.next = tr("Wait for the planner (or Cancel)");
  } else if (plans.state() == PlanController::State::Executing) {
    r.next = tr("The simulated robot is executing the plan");
  } else if (r.executed) {
    r.next = tr("Done: state the next task, or plan again");
  } else if (!r.planned) {
    r.next = plans.hasPlan() ? tr("The plan failed: change the task or the workcell, plan again")
                             : tr("Plan the task");
  } else if (plans.taskEdited()) {
    r.next = tr("The task was edited since the plan was made: plan again");
  } else if (plans.isStale()) {
    r.next = tr("The workcell changed since the plan was made: plan again");
  } else if (plans.state() == PlanController::State::Rejected) {
    r.next = tr("The plan was rejected: change the task and plan again");
  } else if (!r.approved) {
    r.next = tr("Preview the plan (play, step, scrub), then approve or reject it");
  } else {
    r.next = tr("Execute the plan on the simulated robot");
  }
  return r;
}

}  // namespace handey
