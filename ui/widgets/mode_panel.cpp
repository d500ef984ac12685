#include "ui/widgets/mode_panel.hpp"

#include <QGroupBox>
#include <QLabel>
#include <QStackedWidget>
#include <QVBoxLayout>
#include <QVariant>

#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

QWidget* placeholderPage(const QString& title, const QString& text, QWidget* parent) {
  auto* page = new QWidget(parent);
  auto* layout = new QVBoxLayout(page);
  auto* heading = new QLabel(QString("<b>%1</b>").arg(title), page);
  layout->addWidget(heading);
  auto* label = new QLabel(text, page);
  label->setWordWrap(true);
  label->setObjectName("ModePlaceholder");
  layout->addWidget(label);
  layout->addStretch(1);
  return page;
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
  pages_->addWidget(placeholderPage(
      tr("Partially automatic"),
      tr("Here: the operator guides the arm near the part by teleoperation and the system "
         "completes the grasp and the assembly (telerobotics, issue 11)."),
      pages_));
  pages_->addWidget(placeholderPage(
      tr("Monitoring"),
      tr("Here: the operator teleoperates the arm while the monitor raises alarms (collision "
         "ahead, joint limits, force) from the world model (telerobotics, issue 11)."),
      pages_));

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

}  // namespace handey
