#include "ui/widgets/task_panel.hpp"

#include <QFileDialog>
#include <QHBoxLayout>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSignalBlocker>
#include <QSlider>
#include <QVBoxLayout>

#include "core/exec/execute.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {
constexpr int kTimelineSteps = 1000;
}  // namespace

TaskPanel::TaskPanel(WorkcellController& workcell, RelationController& relations,
                     PlanController& plans, QWidget* parent)
    : QWidget(parent), workcell_(workcell), relations_(relations), plans_(plans) {
  auto* layout = new QVBoxLayout(this);
  auto* open = new QPushButton(tr("Open task..."), this);
  layout->addWidget(open);
  list_ = new QListWidget(this);
  list_->setToolTip(tr("The relations of the current step, in words"));
  layout->addWidget(list_, 1);
  auto* edit_row = new QHBoxLayout;
  remove_ = new QPushButton(tr("Delete"), this);
  undo_ = new QPushButton(tr("Undo"), this);
  redo_ = new QPushButton(tr("Redo"), this);
  for (QPushButton* b : {remove_, undo_, redo_}) edit_row->addWidget(b);
  layout->addLayout(edit_row);
  solve_label_ = new QLabel(tr("No task"), this);
  solve_label_->setWordWrap(true);
  layout->addWidget(solve_label_);

  auto* plan_row = new QHBoxLayout;
  plan_ = new QPushButton(tr("Plan"), this);
  cancel_ = new QPushButton(tr("Cancel"), this);
  plan_row->addWidget(plan_);
  plan_row->addWidget(cancel_);
  layout->addLayout(plan_row);
  plan_label_ = new QLabel(this);
  plan_label_->setWordWrap(true);
  layout->addWidget(plan_label_);
  auto* play_row = new QHBoxLayout;
  play_ = new QPushButton(tr("Play"), this);
  timeline_ = new QSlider(Qt::Horizontal, this);
  timeline_->setRange(0, kTimelineSteps);
  timeline_->setToolTip(tr("Scrub through the plan: the arm in the 3-D view follows"));
  play_row->addWidget(play_);
  play_row->addWidget(timeline_, 1);
  layout->addLayout(play_row);
  auto* approve_row = new QHBoxLayout;
  approve_ = new QPushButton(tr("Approve"), this);
  reject_ = new QPushButton(tr("Reject"), this);
  execute_ = new QPushButton(tr("Execute"), this);
  execute_->setToolTip(tr("Run the approved plan on the simulated robot"));
  for (QPushButton* b : {approve_, reject_, execute_}) approve_row->addWidget(b);
  layout->addLayout(approve_row);

  connect(open, &QPushButton::clicked, this, &TaskPanel::openTaskDialog);
  connect(remove_, &QPushButton::clicked, this, [this] {
    if (list_->currentRow() >= 0) relations_.removeRelation(list_->currentRow());
  });
  connect(undo_, &QPushButton::clicked, &relations_, &RelationController::undo);
  connect(redo_, &QPushButton::clicked, &relations_, &RelationController::redo);
  connect(&relations_, &RelationController::relationsChanged, this, &TaskPanel::refreshRelations);
  connect(&relations_, &RelationController::historyChanged, this, &TaskPanel::refreshButtons);
  connect(&relations_, &RelationController::solved, this,
          [this](const StepSolution& s) { solve_label_->setText(s.summary); });

  connect(plan_, &QPushButton::clicked, this, [this] {
    if (workcell_.hasScene()) plans_.plan(workcell_.scene(), relations_.toTask());
  });
  connect(cancel_, &QPushButton::clicked, &plans_, &PlanController::cancel);
  connect(&plans_, &PlanController::stageStarted, this, [this](const QString& stage, int step) {
    plan_label_->setText(tr("Planning: step %1, %2...").arg(step).arg(stage));
  });
  connect(&plans_, &PlanController::planned, this, [this](bool) {
    plan_label_->setText(tr("Plan: %1 s of motion. Scrub or play it, then approve.")
                             .arg(plans_.duration(), 0, 'f', 1));
  });
  connect(&plans_, &PlanController::failed, this,
          [this](const QString& stage, const QString& reason, const QStringList& rejected) {
            plan_label_->setText(tr("No plan (%1): %2").arg(stage, reason));
            plan_label_->setToolTip(rejected.join("\n"));
          });
  connect(play_, &QPushButton::clicked, this,
          [this] { plans_.isPlaying() ? plans_.pause() : plans_.play(); });
  connect(&plans_, &PlanController::playingChanged, this,
          [this](bool playing) { play_->setText(playing ? tr("Pause") : tr("Play")); });
  connect(timeline_, &QSlider::valueChanged, this, [this](int value) {
    if (plans_.hasPlan()) plans_.seek(plans_.duration() * value / kTimelineSteps);
  });
  connect(&plans_, &PlanController::frameChanged, this, [this](double t) {
    if (plans_.duration() > 0.0) {
      const QSignalBlocker block(timeline_);
      timeline_->setValue(static_cast<int>(kTimelineSteps * t / plans_.duration()));
    }
    if (plans_.frame().q.size() > 0) workcell_.setConfiguration(plans_.frame().q);
  });
  connect(approve_, &QPushButton::clicked, &plans_, &PlanController::approve);
  connect(reject_, &QPushButton::clicked, &plans_, &PlanController::reject);
  connect(execute_, &QPushButton::clicked, &plans_, &PlanController::execute);
  connect(&plans_, &PlanController::executed, this, [this](const ExecutionReport& report) {
    plan_label_->setText(tr("Executed: %1 (%2 operations)")
                             .arg(QString::fromStdString(toString(report.status)))
                             .arg(report.ops_executed));
  });
  connect(&plans_, &PlanController::stateChanged, this, &TaskPanel::refreshButtons);
  connect(&plans_, &PlanController::approvalChanged, this, &TaskPanel::refreshButtons);
  refreshRelations();
}

void TaskPanel::openTaskDialog() {
  const QString path = QFileDialog::getOpenFileName(this, tr("Open task"), QString(),
                                                    tr("Tasks (*.task.json);;All files (*)"));
  if (!path.isEmpty()) relations_.loadTask(path);
}

void TaskPanel::refreshRelations() {
  list_->clear();
  list_->addItems(relations_.descriptions());
  refreshButtons();
}

void TaskPanel::refreshButtons() {
  remove_->setEnabled(relations_.relationCount() > 0);
  undo_->setEnabled(relations_.canUndo());
  undo_->setToolTip(relations_.undoText());
  redo_->setEnabled(relations_.canRedo());
  redo_->setToolTip(relations_.redoText());
  const bool busy = plans_.isBusy();
  plan_->setEnabled(!busy && relations_.relationCount() > 0);
  cancel_->setEnabled(busy);
  const bool has = plans_.hasPlan() && !busy;
  play_->setEnabled(has);
  timeline_->setEnabled(has);
  approve_->setEnabled(has && !plans_.isApproved());
  reject_->setEnabled(has);
  execute_->setEnabled(!busy && plans_.canExecute());
  execute_->setToolTip(plans_.canExecute() ? tr("Run the approved plan on the simulated robot")
                                           : plans_.executeBlocker());
}

}  // namespace handey
