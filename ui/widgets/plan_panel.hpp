#pragma once
// The plan half of the task and plan dock: Plan with a progress bar and Cancel, the stages with
// times and outcomes, the markers, a failed plan's rejected candidates, playback (step, play,
// speed, the timeline with marker ticks, the operation in words), Approve, Reject and Execute.
// Binds PlanController to widgets; no behaviour of its own.

#include <QGroupBox>

class QComboBox;
class QLabel;
class QListWidget;
class QProgressBar;
class QPushButton;
class QSlider;
class QTableWidget;
class QTabWidget;
class QToolButton;

namespace handey {

class PlanController;
class RelationController;
class TimelineSlider;
class WorkcellController;

class PlanPanel : public QGroupBox {
  Q_OBJECT

 public:
  /// It plans the task `relations` holds in `workcell`'s scene, and hands it every edit.
  PlanPanel(WorkcellController& workcell, RelationController& relations, PlanController& plans,
            QWidget* parent = nullptr);

  QPushButton& planButton() { return *plan_; }
  QPushButton& cancelButton() { return *cancel_; }
  QProgressBar& progressBar() { return *progress_; }
  QLabel& planLabel() { return *plan_label_; }
  QTableWidget& stageTable() { return *stages_; }
  QListWidget& markerList() { return *markers_; }
  QListWidget& rejectedList() { return *rejected_; }
  QLabel& failureLabel() { return *failure_label_; }
  QTabWidget& planTabs() { return *plan_tabs_; }
  QToolButton& stepBackButton() { return *step_back_; }
  QToolButton& playButton() { return *play_; }
  QToolButton& stepForwardButton() { return *step_forward_; }
  QComboBox& speedBox() { return *speed_; }
  QLabel& timeLabel() { return *time_label_; }
  QLabel& operationLabel() { return *op_label_; }
  QSlider& timeline();
  QPushButton& approveButton() { return *approve_; }
  QPushButton& rejectButton() { return *reject_; }
  QPushButton& executeButton() { return *execute_; }
  QLabel& executeBlockerLabel() { return *blocker_label_; }

 public slots:
  /// Puts the playhead at marker `index` of the plan.
  void seekToMarker(int index);
  /// Which of Plan, Cancel, playback, Approve, Reject and Execute can be used now.
  void refreshButtons();

 private:
  void connectPlan();
  void refreshStages();
  void refreshPlanResult();
  void refreshPlayback();

  WorkcellController& workcell_;
  RelationController& relations_;
  PlanController& plans_;

  QPushButton* plan_ = nullptr;
  QPushButton* cancel_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* plan_label_ = nullptr;
  QTabWidget* plan_tabs_ = nullptr;
  QTableWidget* stages_ = nullptr;
  QListWidget* markers_ = nullptr;
  QListWidget* rejected_ = nullptr;
  QLabel* failure_label_ = nullptr;
  QToolButton* step_back_ = nullptr;
  QToolButton* play_ = nullptr;
  QToolButton* step_forward_ = nullptr;
  QComboBox* speed_ = nullptr;
  QLabel* time_label_ = nullptr;
  QLabel* op_label_ = nullptr;
  TimelineSlider* timeline_ = nullptr;
  QPushButton* approve_ = nullptr;
  QPushButton* reject_ = nullptr;
  QPushButton* execute_ = nullptr;
  QLabel* blocker_label_ = nullptr;
};

}  // namespace handey
