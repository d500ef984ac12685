#pragma once
// The task and plan dock: the TaskEditor above, the PlanPanel below, each half scrolling in a
// splitter. It owns the relation commands both the editor and the window's menus use.

#include <QWidget>

#include "ui/widgets/plan_panel.hpp"
#include "ui/widgets/task_editor.hpp"

namespace handey {

class PlanController;
class RelationActions;
class RelationController;
class WorkcellController;

class TaskPanel : public QWidget {
  Q_OBJECT

 public:
  TaskPanel(WorkcellController& workcell, RelationController& relations, PlanController& plans,
            QWidget* parent = nullptr);

  /// The relation commands (the main window puts them in its menus and toolbar too).
  RelationActions& actions() { return *actions_; }
  TaskEditor& taskEditor() { return *editor_; }
  PlanPanel& planPanel() { return *plan_panel_; }

  // --- task ---
  QComboBox& partABox() { return editor_->partABox(); }
  QComboBox& partBBox() { return editor_->partBBox(); }
  QComboBox& stepBox() { return editor_->stepBox(); }
  QLabel& picksLabel() { return editor_->picksLabel(); }
  QPushButton& clearPicksButton() { return editor_->clearPicksButton(); }
  QComboBox& defaultSenseBox() { return editor_->defaultSenseBox(); }
  QDoubleSpinBox& defaultOffsetBox() { return editor_->defaultOffsetBox(); }
  QListWidget& relationList() { return editor_->relationList(); }
  QComboBox& editTypeBox() { return editor_->editTypeBox(); }
  QComboBox& editSenseBox() { return editor_->editSenseBox(); }
  QDoubleSpinBox& editOffsetBox() { return editor_->editOffsetBox(); }
  QLabel& solveLabel() { return editor_->solveLabel(); }
  /// A context menu for relation `row` (type, sense, offset, delete); the caller owns it.
  QMenu* relationMenu(int row, QWidget* parent = nullptr) {
    return editor_->relationMenu(row, parent);
  }

  // --- plan ---
  QPushButton& planButton() { return plan_panel_->planButton(); }
  QPushButton& cancelButton() { return plan_panel_->cancelButton(); }
  QProgressBar& progressBar() { return plan_panel_->progressBar(); }
  QLabel& planLabel() { return plan_panel_->planLabel(); }
  QTableWidget& stageTable() { return plan_panel_->stageTable(); }
  QListWidget& markerList() { return plan_panel_->markerList(); }
  QListWidget& rejectedList() { return plan_panel_->rejectedList(); }
  QLabel& failureLabel() { return plan_panel_->failureLabel(); }
  QTabWidget& planTabs() { return plan_panel_->planTabs(); }
  QToolButton& stepBackButton() { return plan_panel_->stepBackButton(); }
  QToolButton& playButton() { return plan_panel_->playButton(); }
  QToolButton& stepForwardButton() { return plan_panel_->stepForwardButton(); }
  QComboBox& speedBox() { return plan_panel_->speedBox(); }
  QLabel& timeLabel() { return plan_panel_->timeLabel(); }
  QLabel& operationLabel() { return plan_panel_->operationLabel(); }
  QSlider& timeline() { return plan_panel_->timeline(); }
  QPushButton& approveButton() { return plan_panel_->approveButton(); }
  QPushButton& rejectButton() { return plan_panel_->rejectButton(); }
  QPushButton& executeButton() { return plan_panel_->executeButton(); }
  QLabel& executeBlockerLabel() { return plan_panel_->executeBlockerLabel(); }

 public slots:
  void openTaskDialog() { editor_->openTaskDialog(); }
  /// Puts the playhead at marker `index` of the plan.
  void seekToMarker(int index) { plan_panel_->seekToMarker(index); }

 private:
  RelationActions* actions_ = nullptr;
  TaskEditor* editor_ = nullptr;
  PlanPanel* plan_panel_ = nullptr;
};

}  // namespace handey
