#pragma once
// The Mode dock: one page per operating mode, switched with ModeController::modeChanged. The
// autonomous page lists what the plan-approve-execute loop still needs; the partially automatic
// page holds the teleoperation controls and the four partial requests, whose plans go to the
// PlanController for preview, approval and execution; the monitoring page holds the
// teleoperation controls and the alarms. The pages own their TeleopController.

#include <QWidget>
#include <optional>

#include "core/task/plan.hpp"

class QCheckBox;
class QComboBox;
class QLineEdit;
class QLabel;
class QPushButton;
class QSpinBox;
class QStackedWidget;

namespace handey {

class ModeController;
class PlanController;
class RelationController;
class TeleopController;
struct PartialRequest;
class TeleopPanel;
class AlarmPanel;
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

  /// The jogging, gripper and monitor logic both teleoperation pages share.
  TeleopController& teleop() { return *teleop_; }
  TeleopPanel& partialTeleop() { return *partial_teleop_; }
  TeleopPanel& monitorTeleop() { return *monitor_teleop_; }
  AlarmPanel& alarms() { return *alarms_; }
  /// The partially automatic requests: align, approach grasp, to the goal, put down.
  QPushButton& alignButton() { return *align_; }
  QPushButton& approachButton() { return *approach_; }
  QPushButton& toGoalButton() { return *to_goal_; }
  QPushButton& putDownButton() { return *put_down_; }
  QSpinBox& graspIndex() { return *grasp_; }
  QSpinBox& placementIndex() { return *placement_; }
  /// The tool line Align turns: approach (z), closing (y) or custom; the custom line's text.
  QComboBox& toolAxis() { return *tool_axis_; }
  QLineEdit& toolAxisText() { return *tool_axis_text_; }
  /// What the last partial request gave ("... planned ..." or why not); requests are planned
  /// in the background, so after one, wait for TeleopController::partialBusyChanged(false).
  QLabel& partialResult() { return *partial_result_; }

 public slots:
  bool requestAlign();
  bool requestApproach();
  bool requestToGoal();
  bool requestPutDown();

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

  QWidget* partialPage();
  QWidget* monitoringPage();
  void syncTask();
  /// Sends a request to be planned in the background (the buttons wait meanwhile).
  bool ask(handey::PartialRequest request, const QString& what);
  /// A request's plan goes to the plan panel for preview and approval.
  bool handOver(const handey::Scene& world, const handey::Plan& plan, const QString& what);

  TeleopController* teleop_ = nullptr;
  TeleopPanel* partial_teleop_ = nullptr;
  TeleopPanel* monitor_teleop_ = nullptr;
  AlarmPanel* alarms_ = nullptr;
  QPushButton* align_ = nullptr;
  QPushButton* approach_ = nullptr;
  QPushButton* to_goal_ = nullptr;
  QPushButton* put_down_ = nullptr;
  QSpinBox* grasp_ = nullptr;
  QSpinBox* placement_ = nullptr;
  QSpinBox* standoff_ = nullptr;
  QComboBox* tool_axis_ = nullptr;
  QLineEdit* tool_axis_text_ = nullptr;
  QCheckBox* release_ = nullptr;
  QLabel* partial_result_ = nullptr;
};

}  // namespace handey
