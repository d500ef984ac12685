#pragma once
// The task and plan dock: the relations of the task in words (delete, undo, redo), the solver's
// verdict, then Plan (progress by stage, Cancel), the plan's timeline with play and pause (the
// arm in the 3-D view follows), Approve, Reject and Execute on the simulated robot. Binds
// RelationController and PlanController to widgets; no behaviour of its own.

#include <QWidget>

class QLabel;
class QListWidget;
class QPushButton;
class QSlider;

namespace handey {

class PlanController;
class RelationController;
class WorkcellController;

class TaskPanel : public QWidget {
  Q_OBJECT

 public:
  TaskPanel(WorkcellController& workcell, RelationController& relations, PlanController& plans,
            QWidget* parent = nullptr);

  QListWidget& relationList() { return *list_; }
  QPushButton& planButton() { return *plan_; }
  QPushButton& approveButton() { return *approve_; }
  QPushButton& executeButton() { return *execute_; }
  QSlider& timeline() { return *timeline_; }
  QLabel& solveLabel() { return *solve_label_; }
  QLabel& planLabel() { return *plan_label_; }

 public slots:
  void openTaskDialog();

 private:
  void refreshRelations();
  void refreshButtons();

  WorkcellController& workcell_;
  RelationController& relations_;
  PlanController& plans_;
  QListWidget* list_ = nullptr;
  QLabel* solve_label_ = nullptr;
  QLabel* plan_label_ = nullptr;
  QPushButton* remove_ = nullptr;
  QPushButton* undo_ = nullptr;
  QPushButton* redo_ = nullptr;
  QPushButton* plan_ = nullptr;
  QPushButton* cancel_ = nullptr;
  QPushButton* play_ = nullptr;
  QPushButton* approve_ = nullptr;
  QPushButton* reject_ = nullptr;
  QPushButton* execute_ = nullptr;
  QSlider* timeline_ = nullptr;
};

}  // namespace handey
