#pragma once
// The task and plan dock. Top: the task (parts A and B, the picked faces, Against / Parallel /
// Coplanar with a default sense and offset, the relations in words with an edit row and a
// context menu, the solver's verdict). Bottom: Plan with a progress bar and Cancel, the stages
// with times and outcomes, the markers, a failed plan's rejected candidates, playback (step,
// play, speed, the timeline with marker ticks, the operation in words), Approve, Reject and
// Execute. Binds RelationController and PlanController to widgets; no behaviour of its own.

#include <QWidget>

class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QListWidget;
class QMenu;
class QProgressBar;
class QPushButton;
class QSlider;
class QTableWidget;
class QTabWidget;
class QToolButton;

namespace handey {

class PlanController;
class RelationActions;
class RelationController;
class TimelineSlider;
class WorkcellController;

class TaskPanel : public QWidget {
  Q_OBJECT

 public:
  TaskPanel(WorkcellController& workcell, RelationController& relations, PlanController& plans,
            QWidget* parent = nullptr);

  /// The relation commands (the main window puts them in its menus and toolbar too).
  RelationActions& actions() { return *actions_; }

  // --- task ---
  QComboBox& partABox() { return *part_a_; }
  QComboBox& partBBox() { return *part_b_; }
  QComboBox& stepBox() { return *step_box_; }
  QLabel& picksLabel() { return *picks_label_; }
  QPushButton& clearPicksButton() { return *clear_picks_; }
  QComboBox& defaultSenseBox() { return *default_sense_; }
  QDoubleSpinBox& defaultOffsetBox() { return *default_offset_; }
  QListWidget& relationList() { return *list_; }
  QComboBox& editTypeBox() { return *edit_type_; }
  QComboBox& editSenseBox() { return *edit_sense_; }
  QDoubleSpinBox& editOffsetBox() { return *edit_offset_; }
  QLabel& solveLabel() { return *solve_label_; }
  /// A context menu for relation `row` (type, sense, offset, delete); the caller owns it.
  QMenu* relationMenu(int row, QWidget* parent = nullptr);

  // --- plan ---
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
  void openTaskDialog();
  /// Puts the playhead at marker `index` of the plan.
  void seekToMarker(int index);

 private:
  QWidget* createTaskSection();
  QWidget* createPlanSection();
  void connectTask();
  void connectPlan();
  void refillParts();
  void refreshRelations();
  void refreshPicks();
  void refreshEditRow();
  void refreshButtons();
  void refreshStages();
  void refreshPlanResult();
  void refreshPlayback();
  int selectedRelation() const;

  WorkcellController& workcell_;
  RelationController& relations_;
  PlanController& plans_;
  RelationActions* actions_ = nullptr;

  QComboBox* part_a_ = nullptr;
  QComboBox* part_b_ = nullptr;
  QComboBox* step_box_ = nullptr;
  QLabel* step_label_ = nullptr;
  QLabel* picks_label_ = nullptr;
  QPushButton* clear_picks_ = nullptr;
  QComboBox* default_sense_ = nullptr;
  QDoubleSpinBox* default_offset_ = nullptr;
  QListWidget* list_ = nullptr;
  QComboBox* edit_type_ = nullptr;
  QComboBox* edit_sense_ = nullptr;
  QDoubleSpinBox* edit_offset_ = nullptr;
  QLabel* solve_label_ = nullptr;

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
