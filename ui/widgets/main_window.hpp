#pragma once
// The operator's main window: the 3-D workcell view in the centre; menus and toolbars for
// files, relations, views and the operating mode; the task and plan, perception, mode and log
// docks; the status area. It only binds the controllers' signals to widgets; the behaviour
// lives in ui/controllers. Messages reach the status area and the log dock through the
// MessageLog, which follows the controllers (see MessageLog::follow).

#include <QMainWindow>
#include <QPointer>

class QAction;
class QComboBox;
class QLabel;
class QMenu;
class QPlainTextEdit;

namespace handey {

class AutosaveController;
class DepthView;
class MessageLog;
class ModeController;
class ModePanel;
class PerceptionController;
class PlanController;
class RobotConnectionController;
class RelationController;
class TaskPanel;
class RecentFiles;
class WorkcellController;
class WorkcellTree;
class WorkcellView;
struct LogEntry;

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  struct Options {
    /// Restore and save the window layout and the recent files (off for --screenshot).
    bool persist_settings = true;
    /// Autosave the session every few seconds and offer to restore one that crashed (the
    /// interactive workstation; off for --screenshot and in tests).
    bool autosave = false;
    /// Where the recovery files go ("": "recovery" in the application's data folder).
    QString recovery_folder = QString();
    /// Closing with unsaved relations asks Save / Discard / Cancel (the interactive
    /// workstation; a test's window closes without a dialog).
    bool ask_before_closing = false;
  };

  MainWindow(WorkcellController& workcell, MessageLog& log, Options options,
             QWidget* parent = nullptr);
  ~MainWindow() override;

  WorkcellView& view() { return *view_; }
  PerceptionController& perception() { return *perception_; }
  DepthView& depthView() { return *depth_view_; }
  RelationController& relations() { return *relations_; }
  PlanController& plans() { return *plans_; }
  /// The robot plans execute on: simulated, or a controller over the robot link.
  RobotConnectionController& robot() { return *robot_; }
  TaskPanel& taskPanel() { return *task_panel_; }
  ModeController& modes() { return *modes_; }
  ModePanel& modePanel() { return *mode_panel_; }
  /// Null unless Options::autosave.
  AutosaveController* autosave() { return autosave_; }
  /// Against, Parallel, Coplanar and Clear picks: the same actions as the Relation menu, for a
  /// context menu on a face in the 3-D view (see showRelationMenu).
  QMenu* relationMenu() { return relation_menu_; }
  /// Renders the whole window (menus, docks and the 3-D view) into an image file;
  /// false (with the reason in the log) when it cannot be written.
  bool saveScreenshot(const QString& path);

 public slots:
  void openSceneDialog();
  void openScene(const QString& path);
  void saveSceneAsDialog();
  /// Saves the operator's current world (see WorkcellController::saveScene).
  bool saveSceneAs(const QString& path);
  /// Shows the controller's current workcell (called on sceneLoaded()).
  void showWorkcell();
  /// Pops the relation actions up at a global screen position (a click on a face).
  void showRelationMenu(const QPoint& global);

  void openTaskDialog();
  bool openTask(const QString& path);
  /// To the task's file, or through saveTaskAs() when it has none.
  bool saveTask();
  bool saveTaskAs();
  bool saveTaskTo(const QString& path);
  bool savePlanAs();
  /// The last plan as handey-plan/1, written atomically.
  bool savePlanTo(const QString& path);

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  void createActions();
  /// Binds the 3-D view to the controllers: face picks, the solver's ghost, playback, markers,
  /// the located part.
  void connectView();
  void createDocks();
  void createPerceptionDock();
  void createTaskDock();
  void createModeDock();
  void createModeActions(QMenu* view);
  void updateTitle();
  void rebuildRecentMenu();
  void appendLog(const LogEntry& entry);
  /// Autosave and crash recovery: starts the autosave and, when a crashed
  /// session is found, shows the recovery bar.
  void setupAutosave();
  void offerRecovery();

  WorkcellController& workcell_;
  MessageLog& log_;
  Options options_;
  WorkcellView* view_ = nullptr;
  WorkcellTree* tree_ = nullptr;
  RecentFiles* recent_ = nullptr;
  QMenu* recent_menu_ = nullptr;
  QPlainTextEdit* log_text_ = nullptr;
  QLabel* status_label_ = nullptr;
  QLabel* scene_label_ = nullptr;
  PerceptionController* perception_ = nullptr;
  DepthView* depth_view_ = nullptr;
  RelationController* relations_ = nullptr;
  PlanController* plans_ = nullptr;
  TaskPanel* task_panel_ = nullptr;
  QComboBox* part_box_ = nullptr;
  QString located_part_;
  QLabel* perception_status_ = nullptr;
  ModeController* modes_ = nullptr;
  ModePanel* mode_panel_ = nullptr;
  QComboBox* mode_box_ = nullptr;
  QLabel* mode_label_ = nullptr;
  QMenu* relation_menu_ = nullptr;
  QString plan_path_;
  AutosaveController* autosave_ = nullptr;
  RobotConnectionController* robot_ = nullptr;
  QLabel* robot_label_ = nullptr;
  QAction* reconnect_action_ = nullptr;
  void createRobotMenu();
  void showRobotState();
};

}  // namespace handey
