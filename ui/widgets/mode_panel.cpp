#include "ui/widgets/mode_panel.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QScrollArea>
#include <QSpinBox>
#include <QStackedWidget>
#include <QVBoxLayout>
#include <QVariant>

#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/alarm_panel.hpp"
#include "ui/widgets/teleop_panel.hpp"

namespace handey {
namespace {

QString qs(const std::string& text) { return QString::fromStdString(text); }

// The teleoperation pages are tall; scrolled, they do not force the Mode dock (and with it
// the main window) to their height.
QWidget* scrolled(QWidget* page, QWidget* parent) {
  auto* area = new QScrollArea(parent);
  area->setWidgetResizable(true);
  area->setFrameShape(QFrame::NoFrame);
  area->setWidget(page);
  return area;
}

}  // namespace

ModePanel::ModePanel(ModeController& modes, WorkcellController& workcell,
                     RelationController& relations, PlanController& plans, QWidget* parent)
    : QWidget(parent), modes_(modes), workcell_(workcell), relations_(relations), plans_(plans) {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel(this);
  title_->setObjectName("ModeTitle");
  layout->addWidget(title_);
  pages_ = new QStackedWidget(this);
  pages_->setObjectName("ModePages");
  layout->addWidget(pages_, 1);

  // Page order follows OperatingMode.
  auto* autonomous = new QWidget(pages_);
  auto* auto_layout = new QVBoxLayout(autonomous);
  auto* box = new QGroupBox(tr("Before the robot moves"), autonomous);
  box->setToolTip(
      tr("The autonomous mode plans the whole task; the operator previews, approves "
         "and executes it"));
  auto* form = new QVBoxLayout(box);
  const QString items[kCheckCount] = {
      tr("Workcell loaded"),  tr("Task stated (parts A and B, relations)"),
      tr("A's place solved"), tr("Plan made"),
      tr("Plan approved"),    tr("Ready to execute (approved, not stale)"),
  };
  for (int i = 0; i < kCheckCount; ++i) {
    checks_[i] = new QLabel(items[i], box);
    checks_[i]->setProperty("item", items[i]);
    form->addWidget(checks_[i]);
  }
  auto_layout->addWidget(box);
  next_ = new QLabel(autonomous);
  next_->setObjectName("ModeNextAction");
  next_->setWordWrap(true);
  next_->setToolTip(tr("What to do next in the autonomous mode"));
  auto_layout->addWidget(next_);
  auto_layout->addStretch(1);
  pages_->addWidget(autonomous);
  teleop_ = new TeleopController(&workcell_, this);
  pages_->addWidget(scrolled(partialPage(), pages_));
  pages_->addWidget(scrolled(monitoringPage(), pages_));

  connect(&workcell_, &WorkcellController::sceneLoaded, teleop_,
          [this] { teleop_->setScene(workcell_.scene()); });
  connect(&workcell_, &WorkcellController::worldChanged, teleop_,
          [this] { teleop_->setScene(workcell_.scene()); });
  // An execution (or a new world) moves the operator's model: jog on from where it left it.
  connect(&plans_, &PlanController::worldChanged, teleop_, [this] {
    if (plans_.world()) teleop_->setScene(*plans_.world());
  });
  connect(&relations_, &RelationController::relationsChanged, this, &ModePanel::syncTask);
  connect(&relations_, &RelationController::taskLoaded, this, &ModePanel::syncTask);
  if (workcell_.hasScene()) teleop_->setScene(workcell_.scene());
  syncTask();

  connect(&modes_, &ModeController::modeChanged, this, &ModePanel::refresh);
  connect(&workcell_, &WorkcellController::sceneLoaded, this, &ModePanel::refresh);
  connect(&relations_, &RelationController::relationsChanged, this, &ModePanel::refresh);
  connect(&relations_, &RelationController::solved, this, &ModePanel::refresh);
  connect(&plans_, &PlanController::stateChanged, this, &ModePanel::refresh);
  connect(&plans_, &PlanController::approvalChanged, this, &ModePanel::refresh);
  connect(&plans_, &PlanController::worldChanged, this, &ModePanel::refresh);
  refresh();
}

void ModePanel::refresh() {
  const OperatingMode mode = modes_.mode();
  pages_->setCurrentIndex(static_cast<int>(mode));
  if (mode == OperatingMode::Autonomous) teleop_->stopJog();
  teleop_->setMonitoring(mode == OperatingMode::Monitoring);
  title_->setText(tr("<b>Mode:</b> %1").arg(modeLabel(mode)));
  if (mode != OperatingMode::Autonomous) return;
  const AutonomousReadiness r = ModeController::readiness(workcell_.hasScene(), relations_, plans_);
  const bool done[kCheckCount] = {r.scene, r.task, r.solved, r.planned, r.approved, r.executable};
  for (int i = 0; i < kCheckCount; ++i) {
    // A check mark or an empty box, so the list reads without colour.
    checks_[i]->setText(QString("%1  %2")
                            .arg(done[i] ? QChar(0x2611) : QChar(0x2610))
                            .arg(checks_[i]->property("item").toString()));
    checks_[i]->setProperty("done", done[i]);
  }
  next_->setText(tr("<b>Next:</b> %1").arg(r.next.toHtmlEscaped()));
}

void ModePanel::syncTask() {
  const Task& task = relations_.task();
  bool complete = !task.steps.empty();
  for (const TaskStep& step : task.steps)
    complete = complete && !step.place.empty() && !step.on.empty() && !step.relations.empty();
  if (complete) {
    teleop_->setTask(task);
  } else {
    teleop_->clearTask();
  }
}

QWidget* ModePanel::partialPage() {
  auto* page = new QWidget(pages_);
  auto* layout = new QVBoxLayout(page);
  auto* intro = new QLabel(tr("Teleoperate the arm, or ask for a portion of the task: it is "
                              "planned from here and shown in the plan panel to preview, "
                              "approve and execute."),
                           page);
  intro->setWordWrap(true);
  layout->addWidget(intro);
  partial_teleop_ = new TeleopPanel(*teleop_, page);
  partial_teleop_->setObjectName("PartialTeleop");
  layout->addWidget(partial_teleop_);

  auto* box = new QGroupBox(tr("Plan a portion"), page);
  auto* form = new QFormLayout(box);
  align_ = new QPushButton(tr("Align tool with B's face"), box);
  align_->setObjectName("PartialAlign");
  align_->setToolTip(
      tr("Point the gripper's approach axis against the outward normal of the "
         "face of B picked in the 3-D view (the paper's drill), at the "
         "standoff"));
  standoff_ = new QSpinBox(box);
  standoff_->setRange(0, 500);
  standoff_->setValue(50);
  standoff_->setSuffix(" mm");
  standoff_->setToolTip(tr("Distance of the grip point from the face along its normal"));
  auto* align_row = new QHBoxLayout();
  align_row->addWidget(align_, 1);
  align_row->addWidget(standoff_);
  form->addRow(align_row);
  tool_axis_ = new QComboBox(box);
  tool_axis_->setObjectName("PartialToolAxis");
  tool_axis_->addItem(tr("gripper approach (z)"));
  tool_axis_->addItem(tr("gripper closing (y)"));
  tool_axis_->addItem(tr("line in the tool frame"));
  tool_axis_->setToolTip(
      tr("The line of the tool Align turns onto the face normal: the "
         "gripper's approach or closing axis through the grip point, or a "
         "line of a held tool such as a drill"));
  tool_axis_text_ = new QLineEdit(box);
  tool_axis_text_->setObjectName("PartialToolAxisText");
  tool_axis_text_->setPlaceholderText(tr("px,py,pz,dx,dy,dz"));
  tool_axis_text_->setToolTip(
      tr("The tool line: a point and a direction in the tool link's frame (m), e.g. a drill's "
         "axis"));
  tool_axis_text_->setEnabled(false);
  connect(tool_axis_, qOverload<int>(&QComboBox::currentIndexChanged), tool_axis_text_,
          [this](int index) { tool_axis_text_->setEnabled(index == 2); });
  auto* axis_row = new QHBoxLayout();
  axis_row->addWidget(tool_axis_);
  axis_row->addWidget(tool_axis_text_, 1);
  form->addRow(tr("Tool line"), axis_row);

  approach_ = new QPushButton(tr("Approach grasp"), box);
  approach_->setObjectName("PartialApproach");
  approach_->setToolTip(
      tr("Bring the opened hand to the approach pose of grasp N of part A "
         "(grasps of A where it is, the task's goal back-projected)"));
  grasp_ = new QSpinBox(box);
  grasp_->setObjectName("PartialGrasp");
  grasp_->setRange(0, 9999);
  grasp_->setToolTip(tr("Grasp index"));
  auto* approach_row = new QHBoxLayout();
  approach_row->addWidget(approach_, 1);
  approach_row->addWidget(grasp_);
  form->addRow(approach_row);

  to_goal_ = new QPushButton(tr("Held part to its goal"), box);
  to_goal_->setObjectName("PartialToGoal");
  to_goal_->setToolTip(
      tr("Move the part in the gripper to its final place from the task's "
         "relations (above it, then straight in)"));
  release_ = new QCheckBox(tr("and release"), box);
  release_->setToolTip(tr("Also open the gripper, let go and retreat"));
  auto* goal_row = new QHBoxLayout();
  goal_row->addWidget(to_goal_, 1);
  goal_row->addWidget(release_);
  form->addRow(goal_row);

  put_down_ = new QPushButton(tr("Put down at placement"), box);
  put_down_->setObjectName("PartialPutDown");
  put_down_->setToolTip(
      tr("Put the held part down in the regrasp area on its stable "
         "placement N and release it"));
  placement_ = new QSpinBox(box);
  placement_->setObjectName("PartialPlacement");
  placement_->setRange(0, 999);
  placement_->setToolTip(tr("Placement index"));
  auto* put_row = new QHBoxLayout();
  put_row->addWidget(put_down_, 1);
  put_row->addWidget(placement_);
  form->addRow(put_row);
  layout->addWidget(box);

  partial_result_ = new QLabel(page);
  partial_result_->setObjectName("PartialResult");
  partial_result_->setWordWrap(true);
  layout->addWidget(partial_result_);
  layout->addStretch(1);

  connect(align_, &QPushButton::clicked, this, &ModePanel::requestAlign);
  connect(approach_, &QPushButton::clicked, this, &ModePanel::requestApproach);
  connect(to_goal_, &QPushButton::clicked, this, &ModePanel::requestToGoal);
  connect(put_down_, &QPushButton::clicked, this, &ModePanel::requestPutDown);
  connect(teleop_, &TeleopController::errorOccurred, partial_result_, &QLabel::setText);
  connect(teleop_, &TeleopController::partialPlanned, this,
          [this](const QString& title, const Scene& world, const Plan& plan) {
            handOver(world, plan, title);
          });
  connect(teleop_, &TeleopController::partialFailed, this,
          [this](const QString& title, const QString& message) {
            partial_result_->setText(tr("%1: %2").arg(title, message));
          });
  connect(teleop_, &TeleopController::partialBusyChanged, this, [this](bool busy) {
    for (QPushButton* b : {align_, approach_, to_goal_, put_down_}) b->setEnabled(!busy);
    if (busy) partial_result_->setText(tr("Planning the request ..."));
  });
  return page;
}

QWidget* ModePanel::monitoringPage() {
  auto* page = new QWidget(pages_);
  auto* layout = new QVBoxLayout(page);
  alarms_ = new AlarmPanel(*teleop_, page);
  alarms_->setObjectName("AlarmPanel");
  layout->addWidget(alarms_, 1);
  monitor_teleop_ = new TeleopPanel(*teleop_, page);
  monitor_teleop_->setObjectName("MonitorTeleop");
  layout->addWidget(monitor_teleop_);
  return page;
}

bool ModePanel::ask(PartialRequest request, const QString& what) {
  request.title = what;
  return teleop_->requestPartial(request);
}

bool ModePanel::handOver(const Scene& world, const Plan& plan, const QString& what) {
  if (!plans_.setPlan(world, plan)) {
    partial_result_->setText(tr("%1: the plan panel is busy").arg(what));
    return false;
  }
  if (plan.status == Plan::Status::Ok) {
    partial_result_->setText(tr("%1: planned, %2 operations; preview, approve and execute it in "
                                "the plan panel")
                                 .arg(what)
                                 .arg(plan.ops.size()));
    return true;
  }
  partial_result_->setText(
      tr("%1 failed at %2: %3").arg(what, qs(plan.failed_stage), qs(plan.failure_reason)));
  return false;
}

bool ModePanel::requestAlign() {
  const auto face = relations_.pickedFaceB();
  const QString part = relations_.partB();
  if (part.isEmpty() || !face) {
    partial_result_->setText(tr("Align: choose part B and pick one of its faces first"));
    return false;
  }
  PartialRequest request;
  request.kind = PartialRequest::Kind::Align;
  request.part = part;
  request.face = *face;
  request.standoff = standoff_->value() / 1000.0;
  request.tool_axis = static_cast<PartialRequest::ToolAxis>(tool_axis_->currentIndex());
  request.tool_axis_text = tool_axis_text_->text();
  return ask(request, tr("Align with face %1 of %2").arg(*face).arg(part));
}

bool ModePanel::requestApproach() {
  const QString part = relations_.partA();
  if (part.isEmpty()) {
    partial_result_->setText(tr("Approach: choose part A first"));
    return false;
  }
  PartialRequest request;
  request.kind = PartialRequest::Kind::Approach;
  request.part = part;
  request.grasp = grasp_->value();
  return ask(request, tr("Approach grasp %1 of %2").arg(grasp_->value()).arg(part));
}

bool ModePanel::requestToGoal() {
  PartialRequest request;
  request.kind = PartialRequest::Kind::ToGoal;
  request.release = release_->isChecked();
  return ask(request, tr("Held part to its goal"));
}

bool ModePanel::requestPutDown() {
  PartialRequest request;
  request.kind = PartialRequest::Kind::PutDown;
  request.placement = placement_->value();
  return ask(request, tr("Put down at placement %1").arg(placement_->value()));
}

}  // namespace handey
