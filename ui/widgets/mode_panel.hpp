#pragma once
// The Mode dock: one page per operating mode, switched with ModeController::modeChanged. The
// autonomous page lists what the plan-approve-execute loop still needs; the partially
// automatic and monitoring pages hold the places issue 11 fills (teleoperation, alarms).

#include <QWidget>

class QLabel;
class QStackedWidget;

namespace handey {

class ModeController;
class PlanController;
class RelationController;
class WorkcellController;

class ModePanel : public QWidget {
  Q_OBJECT

 public:
  ModePanel(ModeController& modes, WorkcellController& workcell, RelationController& relations,
            PlanController& plans, QWidget* parent = nullptr);

  QStackedWidget& pages() { return *pages_; }
  /// The autonomous page's "next action" line.
  QLabel& nextAction() { return *next_; }
  /// The checklist item labels of the autonomous page, in order (scene, task, solved,
  /// planned, approved, executable).
  QLabel& checkItem(int index) { return *checks_[index]; }
  static constexpr int kCheckCount = 6;

 public slots:
  void refresh();

 private:
  ModeController& modes_;
  WorkcellController& workcell_;
  RelationController& relations_;
  PlanController& plans_;
  QStackedWidget* pages_ = nullptr;
  QLabel* title_ = nullptr;
  QLabel* checks_[kCheckCount] = {};
  QLabel* next_ = nullptr;
};

}  // namespace handey
