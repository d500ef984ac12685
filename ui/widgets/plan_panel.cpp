#include "ui/widgets/plan_panel.hpp"

#include <QComboBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QListWidget>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalBlocker>
#include <QStyle>
#include <QTabWidget>
#include <QTableWidget>
#include <QToolButton>
#include <QVBoxLayout>
#include <cmath>
#include <map>
#include <string>

#include "core/exec/execute.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/compact_combo.hpp"
#include "ui/widgets/relation_actions.hpp"
#include "ui/widgets/timeline_slider.hpp"

namespace handey {
namespace {

constexpr int kTimelineSteps = 1000;
constexpr double kSpeeds[] = {0.25, 0.5, 1.0, 2.0, 5.0, 10.0};
constexpr int kDefaultSpeed = 2;  // 1x

// A long reason cut for a label in a narrow dock; the label's tooltip has it whole.
QString shortened(const QString& text, int max = 140) {
  return text.size() <= max ? text : text.left(max - 1).trimmed() + QString::fromUtf8("\u2026");
}

QColor markerColor(PlanMarker::Kind kind) {
  switch (kind) {
    case PlanMarker::Kind::Grasp:
      return QColor(46, 125, 50);
    case PlanMarker::Kind::RegraspPlacement:
      return QColor(239, 108, 0);
    case PlanMarker::Kind::Placement:
      return QColor(21, 101, 192);
  }
  return Qt::black;
}

}  // namespace

QSlider& PlanPanel::timeline() { return *timeline_; }

PlanPanel::PlanPanel(WorkcellController& workcell, RelationController& relations,
                     PlanController& plans, QWidget* parent)
    : QGroupBox(tr("Plan"), parent), workcell_(workcell), relations_(relations), plans_(plans) {
  QGroupBox* box = this;
  auto* layout = new QVBoxLayout(box);

  auto* plan_row = new QHBoxLayout;
  plan_ = new QPushButton(tr("Plan"), box);
  plan_->setShortcut(QKeySequence("Ctrl+R"));
  plan_->setToolTip(withShortcut(
      tr("Plan the task in the background: where A goes, where it is, a grasp, the motions"),
      plan_->shortcut()));
  cancel_ = new QPushButton(tr("Cancel"), box);
  cancel_->setToolTip(tr("Stop the planning (or the execution) at its next stage"));
  progress_ = new QProgressBar(box);
  progress_->setObjectName("PlanProgress");
  progress_->setRange(0, 1000);
  progress_->setValue(0);
  progress_->setTextVisible(true);
  progress_->setFormat(tr("Not planned"));
  progress_->setToolTip(
      tr("Planning progress: the interpreter's stages seen out of those "
         "expected for the task's steps"));
  plan_row->addWidget(plan_);
  plan_row->addWidget(cancel_);
  layout->addLayout(plan_row);
  layout->addWidget(progress_);
  plan_label_ = new QLabel(box);
  plan_label_->setObjectName("PlanLabel");
  plan_label_->setWordWrap(true);
  layout->addWidget(plan_label_);

  plan_tabs_ = new QTabWidget(box);
  plan_tabs_->setObjectName("PlanTabs");
  stages_ = new QTableWidget(0, 4, plan_tabs_);
  stages_->setObjectName("StageTable");
  stages_->setHorizontalHeaderLabels({tr("Stage"), tr("Step"), tr("Time (ms)"), tr("Outcome")});
  stages_->horizontalHeader()->setStretchLastSection(true);
  stages_->verticalHeader()->setVisible(false);
  stages_->verticalHeader()->setDefaultSectionSize(stages_->fontMetrics().height() + 6);
  stages_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  stages_->setSelectionBehavior(QAbstractItemView::SelectRows);
  stages_->setToolTip(
      tr("The interpreter's stages as they ran: task step, wall-clock time and "
         "outcome (hover a time for the interpreter's own timing)"));
  plan_tabs_->addTab(stages_, tr("Stages"));
  markers_ = new QListWidget(plan_tabs_);
  markers_->setObjectName("MarkerList");
  markers_->setToolTip(
      tr("Grasps, regrasp placements and placements of the plan: click one to "
         "put the playhead there"));
  plan_tabs_->addTab(markers_, tr("Markers"));
  auto* failure = new QWidget(plan_tabs_);
  auto* failure_layout = new QVBoxLayout(failure);
  failure_layout->setContentsMargins(2, 2, 2, 2);
  failure_label_ = new QLabel(tr("No failure"), failure);
  failure_label_->setObjectName("FailureLabel");
  failure_label_->setWordWrap(true);
  failure_layout->addWidget(failure_label_);
  rejected_ = new QListWidget(failure);
  rejected_->setObjectName("RejectedList");
  rejected_->setWordWrap(true);
  rejected_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  rejected_->setResizeMode(QListView::Adjust);
  rejected_->setToolTip(tr("Every candidate the planner rejected, and why"));
  failure_layout->addWidget(rejected_, 1);
  plan_tabs_->addTab(failure, tr("Rejected"));

  auto* play_row = new QHBoxLayout;
  const auto tool = [box](QStyle::StandardPixmap icon, const QString& tip,
                          const QKeySequence& key) {
    auto* b = new QToolButton(box);
    b->setIcon(box->style()->standardIcon(icon));
    b->setShortcut(key);
    b->setToolTip(withShortcut(tip, key));
    b->setAutoRaise(true);
    return b;
  };
  step_back_ = tool(QStyle::SP_MediaSkipBackward, tr("Step back to the previous operation"),
                    QKeySequence("Ctrl+Left"));
  play_ = tool(QStyle::SP_MediaPlay, tr("Play or pause the plan in the 3-D view"),
               QKeySequence("Ctrl+Space"));
  step_forward_ = tool(QStyle::SP_MediaSkipForward, tr("Step on to the next operation"),
                       QKeySequence("Ctrl+Right"));
  speed_ = compactCombo(box);
  speed_->setMinimumContentsLength(5);
  for (double s : kSpeeds) speed_->addItem(QString("%1x").arg(s), s);
  speed_->setCurrentIndex(kDefaultSpeed);
  speed_->setToolTip(tr("Playback speed: robot seconds per second"));
  time_label_ = new QLabel(box);
  time_label_->setObjectName("TimeLabel");
  time_label_->setToolTip(tr("Playhead / duration of the plan's motion"));
  play_row->addWidget(step_back_);
  play_row->addWidget(play_);
  play_row->addWidget(step_forward_);
  play_row->addWidget(speed_);
  play_row->addStretch(1);
  play_row->addWidget(time_label_);
  layout->addLayout(play_row);
  timeline_ = new TimelineSlider(box);
  timeline_->setObjectName("Timeline");
  timeline_->setRange(0, kTimelineSteps);
  timeline_->setToolTip(
      tr("Scrub through the plan: the arm in the 3-D view follows. Ticks: "
         "grasps (green), regrasp placements (orange), placements (blue)"));
  layout->addWidget(timeline_);
  op_label_ = new QLabel(box);
  op_label_->setObjectName("OperationLabel");
  op_label_->setWordWrap(true);
  op_label_->setToolTip(tr("The operation at the playhead"));
  layout->addWidget(op_label_);

  auto* approve_row = new QHBoxLayout;
  approve_ = new QPushButton(tr("Approve"), box);
  approve_->setToolTip(tr("Approve the plan as it is: only an approved plan can be executed"));
  reject_ = new QPushButton(tr("Reject"), box);
  reject_->setToolTip(tr("Reject the plan: it cannot be executed"));
  execute_ = new QPushButton(tr("Execute"), box);
  execute_->setToolTip(
      tr("Run the approved plan on the robot (Robot menu: simulated or a "
         "controller over the robot link)"));
  for (QPushButton* b : {approve_, reject_, execute_}) approve_row->addWidget(b);
  layout->addLayout(approve_row);
  blocker_label_ = new QLabel(box);
  blocker_label_->setObjectName("ExecuteBlocker");
  blocker_label_->setWordWrap(true);
  blocker_label_->setStyleSheet("color: #6d6d6d;");
  layout->addWidget(blocker_label_);
  // The details last: the controls above stay in sight in a short dock.
  layout->addWidget(plan_tabs_, 1);
  // Every edit of the task reaches the plan: an approval given for another task is withdrawn.
  connect(&relations_, &RelationController::relationsChanged, this,
          [this] { plans_.setTask(relations_.task()); });
  connect(&relations_, &RelationController::historyChanged, this, &PlanPanel::refreshButtons);
  connectPlan();
  refreshButtons();
  refreshStages();
  refreshPlanResult();
  refreshPlayback();
}

void PlanPanel::connectPlan() {
  connect(plan_, &QPushButton::clicked, this, [this] {
    if (workcell_.hasScene()) plans_.plan(workcell_.scene(), relations_.toTask());
  });
  connect(cancel_, &QPushButton::clicked, &plans_, &PlanController::cancel);
  connect(&plans_, &PlanController::stageStarted, this, [this](const QString& stage, int step) {
    plan_label_->setText(tr("Planning: step %1, %2...").arg(step + 1).arg(stage));
    refreshStages();
  });
  connect(&plans_, &PlanController::planned, this, [this](bool ok) {
    if (ok) {
      plan_label_->setText(tr("Plan: %1 operations, %2 s of motion. Scrub or play it, then "
                              "approve.")
                               .arg(plans_.plan().ops.size())
                               .arg(plans_.duration(), 0, 'f', 1));
      plan_label_->setToolTip({});
    }
    refreshStages();
    refreshPlanResult();
    refreshPlayback();
  });
  connect(&plans_, &PlanController::failed, this,
          [this](const QString& stage, const QString& reason, const QStringList& rejected) {
            // The reason in full is under Rejected (and in the tooltip): it can be long.
            plan_label_->setText(
                rejected.isEmpty()
                    ? tr("No plan (%1): %2").arg(stage, shortened(reason))
                    : tr("No plan (%1): %2 See the %3 rejected candidate(s) under Rejected.")
                          .arg(stage, shortened(reason))
                          .arg(rejected.size()));
            plan_label_->setToolTip(reason + (rejected.isEmpty() ? QString() : "\n\n") +
                                    rejected.join("\n"));
          });
  connect(step_back_, &QToolButton::clicked, &plans_, &PlanController::stepBackward);
  connect(step_forward_, &QToolButton::clicked, &plans_, &PlanController::stepForward);
  connect(play_, &QToolButton::clicked, this,
          [this] { plans_.isPlaying() ? plans_.pause() : plans_.play(); });
  connect(&plans_, &PlanController::playingChanged, this, [this](bool playing) {
    play_->setIcon(style()->standardIcon(playing ? QStyle::SP_MediaPause : QStyle::SP_MediaPlay));
  });
  connect(speed_, QOverload<int>::of(&QComboBox::currentIndexChanged), this,
          [this] { plans_.setSpeed(speed_->currentData().toDouble()); });
  connect(timeline_, &QSlider::valueChanged, this, [this](int value) {
    if (plans_.hasPlan()) plans_.seek(plans_.duration() * value / kTimelineSteps);
  });
  connect(&plans_, &PlanController::frameChanged, this, [this](double t) {
    if (plans_.duration() > 0.0) {
      const QSignalBlocker block(timeline_);
      timeline_->setValue(static_cast<int>(std::lround(kTimelineSteps * t / plans_.duration())));
    }
    if (plans_.frame().q.size() > 0) workcell_.setConfiguration(plans_.frame().q);
    refreshPlayback();
  });
  connect(markers_, &QListWidget::itemClicked, this,
          [this](QListWidgetItem* item) { seekToMarker(markers_->row(item)); });
  connect(markers_, &QListWidget::itemActivated, this,
          [this](QListWidgetItem* item) { seekToMarker(markers_->row(item)); });
  connect(approve_, &QPushButton::clicked, &plans_, &PlanController::approve);
  connect(reject_, &QPushButton::clicked, &plans_, &PlanController::reject);
  connect(execute_, &QPushButton::clicked, &plans_, &PlanController::execute);
  connect(&plans_, &PlanController::executionProgress, this, [this](int index, int count) {
    progress_->setValue(count > 0 ? kTimelineSteps * (index + 1) / count : 0);
    progress_->setFormat(tr("Executing %1 of %2").arg(index + 1).arg(count));
    op_label_->setText(tr("Executing %1").arg(plans_.operationText(index)));
  });
  connect(&plans_, &PlanController::executed, this, [this](const ExecutionReport& report) {
    plan_label_->setText(tr("Executed: %1 (%2 operations)")
                             .arg(QString::fromStdString(toString(report.status)))
                             .arg(report.ops_executed));
  });
  connect(&plans_, &PlanController::stateChanged, this, [this] {
    if (plans_.state() == PlanController::State::Planning) {
      refreshStages();
      refreshPlanResult();
    }
    refreshButtons();
  });
  connect(&plans_, &PlanController::approvalChanged, this, &PlanPanel::refreshButtons);
  connect(&plans_, &PlanController::worldChanged, this, &PlanPanel::refreshButtons);
}

void PlanPanel::seekToMarker(int index) {
  const auto& markers = plans_.markers();
  if (index < 0 || index >= static_cast<int>(markers.size())) return;
  plans_.pause();
  plans_.seek(markers[index].time);
}

void PlanPanel::refreshStages() {
  const auto& seen = plans_.stagesSeen();
  const bool planning = plans_.state() == PlanController::State::Planning;
  std::map<std::string, double> interpreter_ms;
  if (plans_.hasPlan() && !planning) {
    for (const auto& [stage, ms] : plans_.plan().timing_ms) interpreter_ms[stage] = ms;
  }
  const int rows = static_cast<int>(seen.size());
  const bool total = !planning && plans_.planningTimeMs() >= 0.0 && rows > 0;
  stages_->setRowCount(rows + (total ? 1 : 0));
  const auto set = [this](int row, int column, const QString& text, const QString& tip = {}) {
    auto* item = new QTableWidgetItem(text);
    if (column > 0 && column < 3) item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
    if (!tip.isEmpty()) item->setToolTip(tip);
    stages_->setItem(row, column, item);
  };
  for (int i = 0; i < rows; ++i) {
    const auto& [stage, step] = seen[i];
    const double ms = plans_.stageTimeMs(i);
    const auto found = interpreter_ms.find(stage.toStdString());
    set(i, 0, stage);
    set(i, 1, QString::number(step + 1));
    set(i, 2, ms < 0.0 ? QString("...") : QString::number(ms, 'f', 1),
        found == interpreter_ms.end() ? QString()
                                      : tr("The interpreter's time for %1 over all steps: %2 ms")
                                            .arg(stage)
                                            .arg(found->second, 0, 'f', 1));
    const QString outcome = plans_.stageOutcome(i);
    set(i, 3, outcome);
    if (outcome == "failed" || outcome == "cancelled") {
      stages_->item(i, 3)->setForeground(QColor(198, 40, 40));
      if (plans_.hasPlan()) {
        stages_->item(i, 3)->setToolTip(QString::fromStdString(plans_.plan().failed_stage + ": " +
                                                               plans_.plan().failure_reason));
      }
    }
  }
  if (total) {
    const auto found = interpreter_ms.find("total");
    set(rows, 0, tr("total"));
    set(rows, 1, QString());
    set(rows, 2, QString::number(plans_.planningTimeMs(), 'f', 1),
        found == interpreter_ms.end()
            ? QString()
            : tr("The interpreter's total: %1 ms").arg(found->second, 0, 'f', 1));
    set(rows, 3,
        plans_.hasPlan() ? QString::fromStdString(toString(plans_.plan().status)) : tr("no plan"));
  }
  stages_->resizeColumnsToContents();
  if (rows > 0) stages_->scrollToItem(stages_->item(rows - 1, 0));

  if (planning) {
    progress_->setValue(static_cast<int>(std::lround(kTimelineSteps * plans_.planningProgress())));
    progress_->setFormat(
        rows == 0 ? tr("Starting...")
                  : tr("%p% · step %1: %2").arg(seen.back().second + 1).arg(seen.back().first));
  } else if (plans_.hasPlan()) {
    progress_->setValue(kTimelineSteps);
    progress_->setFormat(
        plans_.plan().status == Plan::Status::Ok
            ? tr("Planned in %1 ms").arg(plans_.planningTimeMs(), 0, 'f', 0)
            : tr("Failed at %1").arg(QString::fromStdString(plans_.plan().failed_stage)));
  } else if (plans_.planningTimeMs() >= 0.0) {
    progress_->setValue(0);
    progress_->setFormat(tr("No plan"));
  }
}

void PlanPanel::refreshPlanResult() {
  markers_->clear();
  rejected_->clear();
  std::vector<TimelineSlider::Tick> ticks;
  if (!plans_.hasPlan() || plans_.state() == PlanController::State::Planning) {
    failure_label_->setText(tr("No failure"));
    plan_tabs_->setTabText(2, tr("Rejected"));
    timeline_->setTicks({});
    return;
  }
  const Plan& plan = plans_.plan();
  for (const PlanMarker& m : plans_.markers()) {
    auto* item =
        new QListWidgetItem(QString("%1 s  %2").arg(m.time, 6, 'f', 2).arg(m.label), markers_);
    item->setForeground(markerColor(m.kind));
    item->setToolTip(tr("%1 at %2 s (operation %3, step %4): click to go there")
                         .arg(QString::fromStdString(toString(m.kind)))
                         .arg(m.time, 0, 'f', 2)
                         .arg(m.op + 1)
                         .arg(m.task_step + 1));
    const double duration = plans_.duration();
    ticks.push_back(
        {duration > 0.0 ? static_cast<int>(std::lround(kTimelineSteps * m.time / duration)) : 0,
         markerColor(m.kind), m.label});
  }
  timeline_->setTicks(std::move(ticks));
  const QStringList rejected = plans_.rejectedText();
  rejected_->addItems(rejected);
  plan_tabs_->setTabText(
      2, rejected.isEmpty() ? tr("Rejected") : tr("Rejected (%1)").arg(rejected.size()));
  if (plan.status == Plan::Status::Ok) {
    failure_label_->setText(rejected.isEmpty()
                                ? tr("No failure")
                                : tr("The plan is ok; candidates rejected on the way:"));
  } else {
    failure_label_->setText(tr("<b>Failed at %1:</b> %2")
                                .arg(QString::fromStdString(plan.failed_stage).toHtmlEscaped(),
                                     QString::fromStdString(plan.failure_reason).toHtmlEscaped()));
    plan_tabs_->setCurrentIndex(2);
  }
}

void PlanPanel::refreshPlayback() {
  const bool has = plans_.hasPlan() && !plans_.isBusy();
  time_label_->setText(
      has ? tr("%1 / %2 s").arg(plans_.currentTime(), 0, 'f', 2).arg(plans_.duration(), 0, 'f', 2)
          : tr("— / — s"));
  if (!plans_.hasPlan()) {
    op_label_->setText(tr("No plan"));
  } else if (plans_.plan().ops.empty()) {
    op_label_->setText(tr("The plan has no operations"));
  } else {
    const int op = plans_.frame().op;
    op_label_->setText(op < 0 ? tr("At the start")
                              : tr("Operation %1").arg(plans_.operationText(op)));
  }
}

void PlanPanel::refreshButtons() {
  const bool busy = plans_.isBusy();
  plan_->setEnabled(!busy && relations_.relationCount() > 0 && workcell_.hasScene());
  cancel_->setEnabled(busy);
  const bool has = plans_.hasPlan() && !busy;
  const bool motion = has && plans_.duration() > 0.0;
  for (QWidget* w : {static_cast<QWidget*>(play_), static_cast<QWidget*>(step_back_),
                     static_cast<QWidget*>(step_forward_), static_cast<QWidget*>(timeline_)}) {
    w->setEnabled(motion);
  }
  approve_->setEnabled(has && plans_.plan().status == Plan::Status::Ok && !plans_.isApproved() &&
                       !plans_.isStale());
  reject_->setEnabled(has);
  const QString blocker = plans_.executeBlocker();
  execute_->setEnabled(!busy && blocker.isEmpty());
  const QString robot = plans_.robotDescription();
  execute_->setToolTip(blocker.isEmpty() ? tr("Run the approved plan on the %1").arg(robot)
                                         : tr("Cannot execute: %1").arg(blocker));
  blocker_label_->setText(blocker.isEmpty() ? tr("Ready to execute on the %1").arg(robot)
                                            : tr("Execute: %1").arg(shortened(blocker)));
  blocker_label_->setToolTip(blocker.isEmpty() ? tr("Execute runs the approved plan")
                                               : tr("Why Execute is disabled: %1").arg(blocker));
  refreshPlayback();
}

}  // namespace handey
