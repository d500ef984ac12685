#include "ui/widgets/main_window.hpp"

#include <QAction>
#include <QActionGroup>
#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QLabel>
#include <QMenu>
#include <QMenuBar>
#include <QMessageBox>
#include <QPixmap>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSaveFile>
#include <QSettings>
#include <QSignalBlocker>
#include <QStatusBar>
#include <QStyle>
#include <QToolBar>
#include <QVBoxLayout>
#include <cmath>

#include "ui/controllers/autosave_controller.hpp"
#include "ui/controllers/message_log.hpp"
#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/one_world.hpp"
#include "ui/controllers/perception_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/recent_files.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/resource_paths.hpp"
#include "ui/controllers/robot_connection_controller.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/depth_view.hpp"
#include "ui/widgets/icons.hpp"
#include "ui/widgets/mode_panel.hpp"
#include "ui/widgets/relation_actions.hpp"
#include "ui/widgets/robot_connect_dialog.hpp"
#include "ui/widgets/task_panel.hpp"
#include "ui/widgets/workcell_tree.hpp"
#include "ui/widgets/workcell_view.hpp"

namespace handey {
namespace {
// QSettings() is the application's settings file (see app/gui/main.cpp): Qt writes it under a
// lock file through a temporary renamed over it (QSettings::isAtomicSyncRequired, true by
// default), so a crash never leaves it half written.
constexpr const char* kGeometryKey = "main_window/geometry";
constexpr const char* kStateKey = "main_window/state";
constexpr const char* kModeKey = "main_window/mode";
constexpr const char* kTaskFilter = "Handey tasks (*.task.json);;JSON files (*.json)";
constexpr const char* kPlanFilter = "Handey plans (*.plan.json);;JSON files (*.json)";
}  // namespace

MainWindow::MainWindow(WorkcellController& workcell, MessageLog& log, Options options,
                       QWidget* parent)
    : QMainWindow(parent), workcell_(workcell), log_(log), options_(options) {
  setWindowTitle(tr("Handey"));
  setObjectName("MainWindow");
  view_ = new WorkcellView(this);
  view_->setObjectName("WorkcellView");
  setCentralWidget(view_);
  recent_ = new RecentFiles("recent/scenes", 8, this);
  perception_ = new PerceptionController(this);
  log_.follow(perception_);
  relations_ = new RelationController(this);
  plans_ = new PlanController(this);
  log_.follow(relations_);
  log_.follow(plans_);
  modes_ = new ModeController(this);
  log_.follow(modes_);
  if (options_.persist_settings) {
    const QString saved = QSettings().value(kModeKey).toString();
    if (const auto mode = operatingModeFromString(saved)) modes_->setMode(*mode);
  }

  createDocks();
  createTaskDock();
  createPerceptionDock();
  createModeDock();
  robot_ = new RobotConnectionController(this);
  log_.follow(robot_);
  bindRobotConnection(*robot_, *plans_, &mode_panel_->teleop(), &workcell_);
  createActions();
  connectView();

  status_label_ = new QLabel(this);
  status_label_->setObjectName("StatusArea");
  statusBar()->addWidget(status_label_, 1);
  scene_label_ = new QLabel(this);
  statusBar()->addPermanentWidget(scene_label_);
  mode_label_ = new QLabel(this);
  mode_label_->setObjectName("ModeStatus");
  mode_label_->setToolTip(tr("The operating mode (View > Mode, Ctrl+Alt+1/2/3)"));
  statusBar()->addPermanentWidget(mode_label_);
  robot_label_ = new QLabel(this);
  robot_label_->setObjectName("RobotStatus");
  robot_label_->setToolTip(tr("The robot plans execute on (Robot menu)"));
  statusBar()->addPermanentWidget(robot_label_);
  showRobotState();
  connect(robot_, &RobotConnectionController::stateChanged, this, &MainWindow::showRobotState);
  const auto show_mode = [this](OperatingMode mode) {
    mode_label_->setText(tr("Mode: %1").arg(modeLabel(mode)));
    if (options_.persist_settings) QSettings().setValue(kModeKey, toString(mode));
  };
  show_mode(modes_->mode());
  connect(modes_, &ModeController::modeChanged, this, show_mode);
  for (auto signal : {&RelationController::relationsChanged, &RelationController::historyChanged}) {
    connect(relations_, signal, this, &MainWindow::updateTitle);
  }
  connect(relations_, &RelationController::taskLoaded, this, &MainWindow::updateTitle);
  connect(relations_, &RelationController::taskSaved, this, &MainWindow::updateTitle);
  for (const LogEntry& entry : log_.entries()) appendLog(entry);

  connect(&workcell_, &WorkcellController::sceneLoaded, this, &MainWindow::showWorkcell);
  // One world after an execution: the world it left is every panel's (the 3-D view, the
  // perception dock, the next plan, partial requests, the monitor); a depth map of the world
  // before is of no use any more.
  shareExecutedWorld(workcell_, *plans_);
  connect(&workcell_, &WorkcellController::worldChanged, this, [this] {
    showWorkcell();
    perception_->clear();
    view_->clearLocatedPose();
    perception_status_->setText(
        tr("The world has changed (an execution): acquire a new depth map"));
  });
  connect(&workcell_, &WorkcellController::configurationChanged, this, [this] {
    view_->updateArm(workcell_);
    tree_->showWorkcell(workcell_);
  });
  connect(&log_, &MessageLog::entryAdded, this, &MainWindow::appendLog);
  connect(&log_, &MessageLog::cleared, log_text_, &QPlainTextEdit::clear);
  connect(recent_, &RecentFiles::changed, this, &MainWindow::rebuildRecentMenu);
  rebuildRecentMenu();

  resize(1280, 800);
  if (options_.persist_settings) {
    QSettings settings;
    restoreGeometry(settings.value(kGeometryKey).toByteArray());
    restoreState(settings.value(kStateKey).toByteArray());
  }
  if (log_.entries().isEmpty()) log_.info(tr("Ready"));
  if (options_.autosave) setupAutosave();
}

MainWindow::~MainWindow() = default;

void MainWindow::connectView() {
  // Pointing at faces: the relation controller takes the picks; the same actions as the
  // toolbar pop up on a right click.
  connect(view_, &WorkcellView::facePicked, this,
          [this](const QString& body, int face) { relations_->setPickedFace(body, face); });
  connect(view_, &WorkcellView::faceContextMenuRequested, this,
          [this](const QString& body, int face, const QPoint& global) {
            relations_->setPickedFace(body, face);
            showRelationMenu(global);
          });
  connect(view_, &WorkcellView::faceHovered, this, [this](const QString& body, int face) {
    if (!body.isEmpty()) {
      statusBar()->showMessage(
          tr("Face %1 of %2: click to pick it, right-click for the relations").arg(face).arg(body),
          3000);
    }
  });
  const auto show_parts = [this] {
    QStringList pickable;
    if (!relations_->partA().isEmpty()) pickable << relations_->partA();
    if (!relations_->partB().isEmpty()) pickable << relations_->partB();
    view_->setPickableBodies(pickable);
  };
  connect(relations_, &RelationController::relationsChanged, this, show_parts);
  const auto show_picks = [this] {
    view_->showPicks(relations_->partA(), relations_->pickedFaceA(), relations_->partB(),
                     relations_->pickedFaceB());
  };
  connect(relations_, &RelationController::pickChanged, this, show_picks);
  // After every change the solver's verdict: A's final place as a ghost, the free degrees of
  // freedom as arrows, or the conflicting faces in red.
  connect(relations_, &RelationController::solved, this,
          [this, show_parts, show_picks](const StepSolution& solution) {
            show_parts();
            view_->showSolution(solution, relations_->partA(), relations_->partB(),
                                relations_->relations());
            show_picks();
          });
  // The plan's playback in the view: arm, gripper opening, every part; grasps, placements
  // and regrasps marked.
  connect(plans_, &PlanController::frameChanged, this,
          [this] { view_->showPlaybackFrame(plans_->frame()); });
  connect(plans_, &PlanController::planned, this, [this](bool) {
    if (plans_->hasPlan()) {
      view_->showPlanMarkers(plans_->markers());
    } else {
      view_->clearPlanMarkers();
    }
  });
  connect(plans_, &PlanController::stateChanged, this, [this](PlanController::State state) {
    if (state == PlanController::State::Planning || state == PlanController::State::Empty)
      view_->clearPlanMarkers();
  });
  // Execution: the robot seen moving, operation by operation.
  connect(plans_, &PlanController::executionProgress, this, [this](int index, int) {
    const auto& starts = plans_->opStartTimes();
    const double end = index + 1 < static_cast<int>(starts.size())
                           ? starts[static_cast<std::size_t>(index) + 1]
                           : plans_->duration();
    const PlaybackFrame frame = plans_->frameAt(end);
    view_->showPlaybackFrame(frame);
    if (frame.q.size() > 0) workcell_.setConfiguration(frame.q);
  });
  // Teleoperation: the arm, the gripper and a held part follow every jog.
  connect(&mode_panel_->teleop(), &TeleopController::jogged, this, [this](const JogResult& r) {
    const Scene* world = mode_panel_->teleop().world();
    if (world == nullptr || r.q.size() == 0) return;
    PlaybackFrame frame;
    frame.q = r.q;
    frame.opening = world->state.gripper_opening;  // the jogger's simulated cell keeps it
    for (const Body& b : world->bodies()) {
      if (b.role == BodyRole::Part) frame.part_poses[b.name] = b.pose;
    }
    if (world->held()) {
      frame.held = *world->held();
      frame.held_pose = world->body(*world->held()).pose;
    }
    view_->showPlaybackFrame(frame);
    // Jogging a controller: the arm drawn is the one it reports; the one the jog commanded,
    // faint, where they differ.
    const Eigen::VectorXd& commanded = mode_panel_->teleop().commandedQ();
    if (mode_panel_->teleop().jogsRobot() && commanded.size() == r.q.size() &&
        (commanded - r.q).cwiseAbs().maxCoeff() > 1e-3) {
      view_->showCommandedArm(commanded, frame.opening);
    } else {
      view_->clearCommandedArm();
    }
  });
  // Perception: where the part was found.
  connect(perception_, &PerceptionController::locateFinished, this, [this](bool found, double) {
    if (found) {
      view_->showLocatedPose(located_part_, perception_->locatedPose());
    } else {
      view_->clearLocatedPose();
    }
  });
}

void MainWindow::createDocks() {
  auto* dock = new QDockWidget(tr("Log"), this);
  dock->setObjectName("LogDock");
  log_text_ = new QPlainTextEdit(dock);
  log_text_->setReadOnly(true);
  log_text_->setMaximumBlockCount(5000);
  log_text_->setToolTip(tr("Every status and error message of this session"));
  dock->setWidget(log_text_);
  addDockWidget(Qt::BottomDockWidgetArea, dock);
  resizeDocks({dock}, {110}, Qt::Vertical);

  auto* contents = new QDockWidget(tr("Workcell"), this);
  contents->setObjectName("WorkcellDock");
  tree_ = new WorkcellTree(contents);
  contents->setWidget(tree_);
  addDockWidget(Qt::LeftDockWidgetArea, contents);
  resizeDocks({contents}, {330}, Qt::Horizontal);
  connect(tree_, &WorkcellTree::bodyActivated, view_, &WorkcellView::focusOnBody);
}

void MainWindow::createPerceptionDock() {
  auto* dock = new QDockWidget(tr("Perception"), this);
  dock->setObjectName("PerceptionDock");
  auto* panel = new QWidget(dock);
  auto* layout = new QVBoxLayout(panel);
  depth_view_ = new DepthView(*perception_, panel);
  depth_view_->setObjectName("DepthView");
  layout->addWidget(depth_view_, 1);
  auto* row = new QHBoxLayout;
  auto* acquire = new QPushButton(tr("Acquire"), panel);
  acquire->setToolTip(tr("Take a depth map with the scene's range finder (simulated)"));
  part_box_ = new QComboBox(panel);
  part_box_->setToolTip(tr("The part to find"));
  auto* locate = new QPushButton(tr("Locate"), panel);
  locate->setToolTip(tr("Find the part in the depth map: matched edges green, the others magenta"));
  row->addWidget(acquire);
  row->addWidget(part_box_, 1);
  row->addWidget(locate);
  layout->addLayout(row);
  perception_status_ = new QLabel(tr("No depth map"), panel);
  perception_status_->setWordWrap(true);
  perception_status_->setObjectName("PerceptionStatus");
  layout->addWidget(perception_status_);
  dock->setWidget(panel);
  addDockWidget(Qt::RightDockWidgetArea, dock);
  // One column on the right: the task dock and this one as tabs.
  if (auto* task = findChild<QDockWidget*>("TaskDock")) {
    tabifyDockWidget(task, dock);
    task->raise();
  }
  resizeDocks({dock}, {390}, Qt::Horizontal);
  connect(acquire, &QPushButton::clicked, this, [this] {
    if (workcell_.hasScene() && perception_->acquire(workcell_.scene())) {
      perception_status_->setText(tr("Depth map %1 x %2, %3 to %4 m")
                                      .arg(perception_->map().width())
                                      .arg(perception_->map().height())
                                      .arg(perception_->minDepth(), 0, 'f', 2)
                                      .arg(perception_->maxDepth(), 0, 'f', 2));
    }
  });
  connect(locate, &QPushButton::clicked, this, [this] {
    if (!workcell_.hasScene()) return;
    located_part_ = part_box_->currentText();
    perception_->locate(workcell_.scene(), located_part_);
  });
  connect(
      perception_, &PerceptionController::locateFinished, this, [this](bool found, double score) {
        // A table out of place is said first: every pose read off such a map is off too.
        const QString calibration =
            perception_->calibrationWarning().isEmpty()
                ? QString()
                : tr("Calibration: %1. ").arg(perception_->calibrationWarning());
        if (!found) {
          perception_status_->setText(calibration +
                                      tr("Not found: %1").arg(perception_->notFoundReason()));
          perception_status_->setToolTip(QString());
          return;
        }
        // The located pose and every pose that explains the map as well (a symmetric part's
        // twins, a half-turn the map cannot tell), where and how far from the best.
        const auto describe = [](const Pose& p) {
          const double yaw = std::atan2(p.linear()(1, 0), p.linear()(0, 0)) * 180.0 / M_PI;
          return QString("(%1, %2, %3) m, yaw %4 deg")
              .arg(p.translation().x(), 0, 'f', 3)
              .arg(p.translation().y(), 0, 'f', 3)
              .arg(p.translation().z(), 0, 'f', 3)
              .arg(yaw, 0, 'f', 1);
        };
        const Pose best = perception_->locatedPose();
        const std::vector<Pose> others = perception_->alternatives();
        QString text =
            calibration +
            tr("Found %1 at %2, score %3").arg(located_part_, describe(best)).arg(score, 0, 'f', 2);
        if (others.empty()) {
          text += tr("; no alternative pose");
        } else {
          text += tr("; %1 alternative pose(s) that explain the map as well:").arg(others.size());
          for (const Pose& p : others) {
            const double moved = (p.translation() - best.translation()).norm() * 1000.0;
            const double turned =
                Eigen::AngleAxisd(best.linear().transpose() * p.linear()).angle() * 180.0 / M_PI;
            text += "\n  " + describe(p) +
                    tr(" (%1 mm, %2 deg from it)").arg(moved, 0, 'f', 1).arg(turned, 0, 'f', 1);
          }
          const QString advice = perception_->secondLookAdvice();
          if (!advice.isEmpty()) text += "\n" + advice;
        }
        perception_status_->setText(text);
        perception_status_->setToolTip(text);
      });
  connect(depth_view_, &DepthView::cursorTextChanged, this, [this](const QString& text) {
    if (!text.isEmpty()) statusBar()->showMessage(text, 3000);
  });
}

void MainWindow::createTaskDock() {
  auto* dock = new QDockWidget(tr("Task and plan"), this);
  dock->setObjectName("TaskDock");
  task_panel_ = new TaskPanel(workcell_, *relations_, *plans_, dock);
  task_panel_->setObjectName("TaskPanel");
  dock->setWidget(task_panel_);
  addDockWidget(Qt::RightDockWidgetArea, dock);
}

void MainWindow::createActions() {
  QMenu* file = menuBar()->addMenu(tr("&File"));
  QAction* open = file->addAction(style()->standardIcon(QStyle::SP_DialogOpenButton),
                                  tr("&Open scene..."), this, &MainWindow::openSceneDialog);
  open->setShortcut(QKeySequence::Open);
  open->setToolTip(withShortcut(tr("Open a workcell scene file (*.scene.json)"), open->shortcut()));
  recent_menu_ = file->addMenu(tr("Open &recent"));
  QAction* save_scene =
      file->addAction(tr("Save scene &as..."), this, &MainWindow::saveSceneAsDialog);
  save_scene->setToolTip(
      tr("Save the workcell as it is now (parts where an execution left them) as a scene file"));
  file->addSeparator();
  QAction* open_task = file->addAction(tr("Open &task..."), this, &MainWindow::openTaskDialog);
  open_task->setShortcut(QKeySequence("Ctrl+Shift+O"));
  open_task->setToolTip(
      withShortcut(tr("Open a task file (*.task.json) for this workcell"), open_task->shortcut()));
  QAction* save_task = file->addAction(style()->standardIcon(QStyle::SP_DialogSaveButton),
                                       tr("&Save task"), this, &MainWindow::saveTask);
  save_task->setShortcut(QKeySequence::Save);
  save_task->setToolTip(
      withShortcut(tr("Save the task to its file (the title shows * when it has changed)"),
                   save_task->shortcut()));
  QAction* save_task_as = file->addAction(tr("Save task &as..."), this, &MainWindow::saveTaskAs);
  save_task_as->setShortcut(QKeySequence::SaveAs);
  save_task_as->setToolTip(
      withShortcut(tr("Save the task to another file"), save_task_as->shortcut()));
  QAction* save_plan = file->addAction(tr("Save &plan as..."), this, &MainWindow::savePlanAs);
  save_plan->setShortcut(QKeySequence("Ctrl+Alt+S"));
  save_plan->setToolTip(withShortcut(
      tr("Save the last plan (ok or failed) as a plan file (*.plan.json)"), save_plan->shortcut()));
  for (QAction* a : {open, save_scene, open_task, save_task, save_task_as, save_plan}) {
    a->setStatusTip(a->toolTip());
  }
  file->addSeparator();
  QAction* quit = file->addAction(tr("&Quit"), this, &QWidget::close);
  quit->setShortcut(QKeySequence::Quit);
  quit->setToolTip(withShortcut(tr("Quit Handey"), quit->shortcut()));

  RelationActions& rel = task_panel_->actions();
  QMenu* edit = menuBar()->addMenu(tr("&Edit"));
  edit->setToolTipsVisible(true);
  edit->addAction(rel.undo());
  edit->addAction(rel.redo());
  edit->addSeparator();
  edit->addAction(rel.remove());
  edit->addAction(rel.clearPicks());
  relation_menu_ = menuBar()->addMenu(tr("&Relation"));
  relation_menu_->setToolTipsVisible(true);
  rel.addRelationActions(relation_menu_);

  QMenu* view = menuBar()->addMenu(tr("&View"));
  QToolBar* toolbar = addToolBar(tr("View"));
  toolbar->setObjectName("ViewToolBar");
  toolbar->setToolButtonStyle(Qt::ToolButtonTextBesideIcon);
  toolbar->setIconSize(QSize(22, 22));
  toolbar->addAction(open);
  toolbar->addAction(save_task);
  toolbar->addSeparator();
  struct ViewAction {
    QString text;
    QString key;
    StandardView view;
    QString tip;
  };
  QAction* fit = view->addAction(fitViewIcon(), tr("&Fit view"), view_, &WorkcellView::fitView);
  fit->setShortcut(QKeySequence("F"));
  fit->setToolTip(tr("Fit the whole workcell in the view (F)"));
  toolbar->addAction(fit);
  QAction* v_area = view->addAction(viewIcon(StandardView::VArea), tr("Zoom to &V-area"), view_,
                                    &WorkcellView::zoomToVArea);
  v_area->setShortcut(QKeySequence("V"));
  v_area->setToolTip(tr("Frame the V-area, the range finder's field on the table (V)"));
  toolbar->addAction(v_area);
  view->addSeparator();
  const ViewAction views[] = {
      {tr("&Home view"), "H", StandardView::Home, tr("Front-side view of the table")},
      {tr("F&ront"), "1", StandardView::Front, tr("Look along +y")},
      {tr("&Back"), "Ctrl+1", StandardView::Back, tr("Look along -y")},
      {tr("&Right side"), "3", StandardView::Right, tr("Look along -x")},
      {tr("&Left side"), "Ctrl+3", StandardView::Left, tr("Look along +x")},
      {tr("&Top"), "7", StandardView::Top, tr("Look down")},
      {tr("&Iso"), "9", StandardView::Iso, tr("Isometric view")},
  };
  for (const ViewAction& v : views) {
    const StandardView which = v.view;
    QAction* action = view->addAction(viewIcon(which), v.text, this,
                                      [this, which] { view_->setStandardView(which); });
    action->setShortcut(QKeySequence(v.key));
    action->setToolTip(QString("%1 (%2)").arg(v.tip, v.key));
    if (which != StandardView::Back && which != StandardView::Left) toolbar->addAction(action);
  }
  addToolBarBreak();
  QToolBar* relation_bar = addToolBar(tr("Relations"));
  relation_bar->setObjectName("RelationsToolBar");
  relation_bar->setToolButtonStyle(Qt::ToolButtonTextOnly);
  for (QAction* a : {rel.against(), rel.parallel(), rel.coplanar(), rel.clearPicks()}) {
    relation_bar->addAction(a);
  }
  relation_bar->addSeparator();
  relation_bar->addAction(rel.undo());
  relation_bar->addAction(rel.redo());
  view->addSeparator();
  createModeActions(view);
  view->addSeparator();
  for (QDockWidget* dock : findChildren<QDockWidget*>()) {
    QAction* toggle = dock->toggleViewAction();
    toggle->setToolTip(tr("Show or hide the %1 panel").arg(dock->windowTitle()));
    view->addAction(toggle);
  }
  for (QToolBar* bar : findChildren<QToolBar*>()) {
    QAction* toggle = bar->toggleViewAction();
    toggle->setToolTip(tr("Show or hide the %1 toolbar").arg(bar->windowTitle()));
    view->addAction(toggle);
  }
  view->setToolTipsVisible(true);
  file->setToolTipsVisible(true);

  createRobotMenu();

  QMenu* help = menuBar()->addMenu(tr("&Help"));
  help->setToolTipsVisible(true);
  help->addAction(tr("&About Handey"), this, [this] {
    QMessageBox::about(this, tr("About Handey"),
                       tr("<b>Handey</b> — a task-level robot programming workstation.<br>"
                          "State what the assembly should look like; Handey plans how."));
  });
}

void MainWindow::createRobotMenu() {
  QMenu* menu = menuBar()->addMenu(tr("R&obot"));
  menu->setToolTipsVisible(true);
  QAction* connect_action = menu->addAction(tr("&Connect to controller..."));
  connect_action->setObjectName("RobotConnect");
  connect_action->setToolTip(
      tr("Execute plans on a robot controller over the robot link (handey-robotd or the cell's "
         "bridge); a shared token is required"));
  connect(connect_action, &QAction::triggered, this, [this] {
    RobotConnectDialog dialog(this);
    QSettings settings;
    if (options_.persist_settings) {
      dialog.setAddress(settings.value("robot/address", dialog.address()).toString());
      dialog.setTokenFile(settings.value("robot/token_file").toString());
    }
    if (dialog.exec() != QDialog::Accepted) return;
    if (options_.persist_settings) {
      settings.setValue("robot/address", dialog.address());
      settings.setValue("robot/token_file", dialog.tokenFile());
    }
    robot_->connectTo(dialog.address(), dialog.tokenFile(), dialog.allowRemote(),
                      dialog.timeScale());
  });
  reconnect_action_ = menu->addAction(tr("&Reconnect"));
  reconnect_action_->setObjectName("RobotReconnect");
  reconnect_action_->setToolTip(
      tr("After a lost link: connect again and read where the arm is (a new plan and approval "
         "are needed)"));
  connect(reconnect_action_, &QAction::triggered, robot_, &RobotConnectionController::reconnect);
  QAction* simulated = menu->addAction(tr("Use the &simulated robot"));
  simulated->setObjectName("RobotSimulated");
  simulated->setToolTip(tr("Drop the robot link; plans execute on a simulated robot"));
  connect(simulated, &QAction::triggered, robot_, &RobotConnectionController::useSimulated);
}

void MainWindow::showRobotState() {
  const bool lost = robot_->state() == RobotConnectionController::State::Lost;
  robot_label_->setText(lost ? tr("Robot: STATE UNKNOWN")
                             : tr("Robot: %1").arg(robot_->description()));
  robot_label_->setStyleSheet(
      lost ? "QLabel { color: white; background: #c0392b; font-weight: bold; }" : QString());
  robot_label_->setToolTip(lost ? robot_->blocker()
                                : tr("The robot plans execute on (Robot menu)"));
  if (reconnect_action_) reconnect_action_->setEnabled(lost);
}

void MainWindow::createModeDock() {
  auto* dock = new QDockWidget(tr("Mode"), this);
  dock->setObjectName("ModeDock");
  mode_panel_ = new ModePanel(*modes_, workcell_, *relations_, *plans_, dock);
  mode_panel_->setObjectName("ModePanel");
  dock->setWidget(mode_panel_);
  addDockWidget(Qt::LeftDockWidgetArea, dock);
  if (auto* contents = findChild<QDockWidget*>("WorkcellDock")) {
    splitDockWidget(contents, dock, Qt::Vertical);
  }
}

void MainWindow::createModeActions(QMenu* view) {
  QMenu* mode_menu = view->addMenu(tr("&Mode"));
  mode_menu->setToolTipsVisible(true);
  auto* group = new QActionGroup(this);
  group->setExclusive(true);
  QToolBar* bar = addToolBar(tr("Mode"));
  bar->setObjectName("ModeToolBar");
  bar->addWidget(new QLabel(tr(" Mode "), bar));
  mode_box_ = new QComboBox(bar);
  mode_box_->setObjectName("ModeBox");
  mode_box_->setToolTip(
      tr("The operating mode: autonomous (Ctrl+Alt+1), partially automatic (Ctrl+Alt+2), "
         "monitoring (Ctrl+Alt+3)"));
  bar->addWidget(mode_box_);
  const struct {
    OperatingMode mode;
    const char* key;
    QString tip;
  } modes[] = {
      {OperatingMode::Autonomous, "Ctrl+Alt+1",
       tr("The system plans the whole task; preview, approve and execute it")},
      {OperatingMode::PartiallyAutomatic, "Ctrl+Alt+2",
       tr("The operator guides the arm, the system completes the operation")},
      {OperatingMode::Monitoring, "Ctrl+Alt+3",
       tr("The operator teleoperates, the system raises alarms")},
  };
  for (const auto& m : modes) {
    const OperatingMode mode = m.mode;
    QAction* action =
        mode_menu->addAction(modeLabel(mode), this, [this, mode] { modes_->setMode(mode); });
    action->setCheckable(true);
    action->setChecked(modes_->mode() == mode);
    action->setShortcut(QKeySequence(m.key));
    action->setToolTip(withShortcut(m.tip, action->shortcut()));
    action->setData(static_cast<int>(mode));
    group->addAction(action);
    mode_box_->addItem(modeLabel(mode), static_cast<int>(mode));
    mode_box_->setItemData(mode_box_->count() - 1, action->toolTip(), Qt::ToolTipRole);
  }
  mode_box_->setCurrentIndex(mode_box_->findData(static_cast<int>(modes_->mode())));
  connect(mode_box_, QOverload<int>::of(&QComboBox::activated), this, [this](int index) {
    modes_->setMode(static_cast<OperatingMode>(mode_box_->itemData(index).toInt()));
  });
  connect(modes_, &ModeController::modeChanged, this, [this, group](OperatingMode mode) {
    for (QAction* a : group->actions()) a->setChecked(a->data().toInt() == static_cast<int>(mode));
    const QSignalBlocker block(mode_box_);
    mode_box_->setCurrentIndex(mode_box_->findData(static_cast<int>(mode)));
  });
}

void MainWindow::rebuildRecentMenu() {
  recent_menu_->clear();
  const QStringList files = recent_->files();
  for (const QString& file : files) {
    recent_menu_->addAction(QFileInfo(file).fileName(), this, [this, file] { openScene(file); })
        ->setToolTip(file);
  }
  if (files.isEmpty()) recent_menu_->addAction(tr("(none)"))->setEnabled(false);
  recent_menu_->addSeparator();
  recent_menu_->addAction(tr("Clear list"), recent_, &RecentFiles::clear)
      ->setEnabled(!files.isEmpty());
}

void MainWindow::openSceneDialog() {
  const QString start = workcell_.scenePath().isEmpty()
                            ? QDir(modelsDir()).absoluteFilePath("scenes")
                            : QFileInfo(workcell_.scenePath()).absolutePath();
  const QString path = QFileDialog::getOpenFileName(
      this, tr("Open scene"), start, tr("Handey scenes (*.scene.json);;JSON files (*.json)"));
  if (!path.isEmpty()) openScene(path);
}

void MainWindow::saveSceneAsDialog() {
  if (!workcell_.hasScene()) {
    log_.error(tr("No scene to save: open one first"));
    return;
  }
  const QString path = QFileDialog::getSaveFileName(
      this, tr("Save scene as"), QFileInfo(workcell_.scenePath()).absolutePath(),
      tr("Handey scenes (*.scene.json);;JSON files (*.json)"));
  if (!path.isEmpty()) saveSceneAs(path);
}

bool MainWindow::saveSceneAs(const QString& path) {
  // The operator's world: after an execution, the plan controller's (parts moved).
  return workcell_.saveScene(path, plans_->world());
}

void MainWindow::openScene(const QString& path) { workcell_.loadScene(path); }

void MainWindow::showWorkcell() {
  view_->showWorkcell(workcell_);
  tree_->showWorkcell(workcell_);
  const Scene& scene = workcell_.scene();
  int parts = 0, clutter = 0;
  for (const Body& body : scene.bodies()) {
    parts += body.role == BodyRole::Part;
    clutter += body.role == BodyRole::Clutter;
  }
  scene_label_->setText(
      tr("%1 · %2 bodies (%3 parts, %4 clutter) · %5")
          .arg(QString::fromStdString(scene.name))
          .arg(scene.bodies().size())
          .arg(parts)
          .arg(clutter)
          .arg(workcell_.arm() ? QString::fromStdString(workcell_.arm()->name()) : tr("no robot")));
  relations_->setScene(scene);
  plans_->setModel(workcell_.model());
  plans_->setWorld(scene);
  part_box_->clear();
  for (const Body& body : scene.bodies()) {
    if (body.role == BodyRole::Part) part_box_->addItem(QString::fromStdString(body.name));
  }
  if (options_.persist_settings) recent_->add(workcell_.scenePath());
  updateTitle();
}

void MainWindow::updateTitle() {
  QString title = tr("Handey");
  if (workcell_.hasScene()) {
    title +=
        " — " + QFileInfo(workcell_.scenePath()).fileName() + (workcell_.isModified() ? "*" : "");
  }
  if (relations_->stepCount() > 0) {
    const QString task = relations_->taskPath().isEmpty()
                             ? tr("untitled task")
                             : QFileInfo(relations_->taskPath()).fileName();
    title += " — " + task + (relations_->isModified() ? "*" : "");
  }
  setWindowTitle(title);
}

void MainWindow::showRelationMenu(const QPoint& global) { relation_menu_->popup(global); }

void MainWindow::openTaskDialog() {
  const QString start = !relations_->taskPath().isEmpty()
                            ? QFileInfo(relations_->taskPath()).absolutePath()
                            : QDir(modelsDir()).absoluteFilePath("tasks");
  const QString path = QFileDialog::getOpenFileName(this, tr("Open task"), start, tr(kTaskFilter));
  if (!path.isEmpty()) openTask(path);
}

bool MainWindow::openTask(const QString& path) { return relations_->loadTask(path); }

bool MainWindow::saveTask() {
  if (relations_->taskPath().isEmpty()) return saveTaskAs();
  return saveTaskTo(relations_->taskPath());
}

bool MainWindow::saveTaskAs() {
  const QString start = !relations_->taskPath().isEmpty()
                            ? relations_->taskPath()
                            : QDir::current().absoluteFilePath("untitled.task.json");
  const QString path = QFileDialog::getSaveFileName(this, tr("Save task"), start, tr(kTaskFilter));
  return !path.isEmpty() && saveTaskTo(path);
}

bool MainWindow::saveTaskTo(const QString& path) { return relations_->saveTask(path); }

bool MainWindow::savePlanAs() {
  if (!plans_->hasPlan()) {
    log_.error(tr("Cannot save the plan: there is no plan yet (Plan in the task panel)"));
    return false;
  }
  QString start = plan_path_;
  if (start.isEmpty()) {
    const QFileInfo task(relations_->taskPath());
    start = relations_->taskPath().isEmpty()
                ? QDir::current().absoluteFilePath("untitled.plan.json")
                : task.absoluteDir().absoluteFilePath(task.fileName().replace(".task.json", "") +
                                                      ".plan.json");
  }
  const QString path = QFileDialog::getSaveFileName(this, tr("Save plan"), start, tr(kPlanFilter));
  return !path.isEmpty() && savePlanTo(path);
}

bool MainWindow::savePlanTo(const QString& path) {
  if (!plans_->savePlan(path)) return false;
  plan_path_ = path;
  return true;
}

void MainWindow::appendLog(const LogEntry& entry) {
  // The status area shows the latest message; errors stand out in red until the next one.
  status_label_->setText(entry.text);
  status_label_->setToolTip(entry.text);
  status_label_->setStyleSheet(
      entry.level == LogEntry::Level::Error ? "color: #c62828; font-weight: bold;" : "");
  const QString line = MessageLog::format(entry).toHtmlEscaped();
  switch (entry.level) {
    case LogEntry::Level::Error:
      log_text_->appendHtml(QString("<span style='color:#c62828'>%1</span>").arg(line));
      break;
    case LogEntry::Level::Warning:
      log_text_->appendHtml(QString("<span style='color:#b26a00'>%1</span>").arg(line));
      break;
    case LogEntry::Level::Info:
      log_text_->appendHtml(line);
      break;
  }
}

bool MainWindow::saveScreenshot(const QString& path) {
  view_->refresh();
  const QPixmap pixmap = grab();
  QSaveFile file(path);
  if (pixmap.isNull() || !file.open(QIODevice::WriteOnly) || !pixmap.save(&file, "PNG") ||
      !file.commit()) {
    log_.error(tr("Cannot write the screenshot %1: %2").arg(path, file.errorString()));
    return false;
  }
  log_.info(tr("Screenshot written to %1").arg(path));
  return true;
}

void MainWindow::closeEvent(QCloseEvent* event) {
  // The interactive workstation asks before unsaved relations are lost (the clean exit below
  // also removes the recovery file that would otherwise bring them back).
  if (options_.ask_before_closing && relations_->isModified() &&
      (relations_->relationCount() > 0 || relations_->stepCount() > 1)) {
    const auto answer = QMessageBox::question(
        this, tr("Unsaved task"),
        tr("The task has relations that are not saved. Save them before closing?"),
        QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel, QMessageBox::Save);
    if (answer == QMessageBox::Cancel || (answer == QMessageBox::Save && !saveTask())) {
      event->ignore();
      return;
    }
  }
  if (autosave_) autosave_->cleanExit();  // a clean exit: nothing to recover next time
  if (options_.persist_settings) {
    QSettings settings;
    settings.setValue(kGeometryKey, saveGeometry());
    settings.setValue(kStateKey, saveState());
  }
  event->accept();
}

// --- Autosave and crash recovery ---

void MainWindow::setupAutosave() {
  autosave_ = new AutosaveController(workcell_, *relations_, *plans_, *modes_,
                                     options_.recovery_folder, this);
  autosave_->setObjectName("Autosave");
  log_.follow(autosave_);
  if (autosave_->scan()) offerRecovery();
  autosave_->start();
}

void MainWindow::offerRecovery() {
  // A bar, not a dialog: the operator may look at the window (or start over) before choosing.
  auto* bar = new QToolBar(tr("Recovery"), this);
  bar->setObjectName("RecoveryBar");
  bar->setMovable(false);
  bar->setToolButtonStyle(Qt::ToolButtonTextOnly);
  auto* text = new QLabel(tr("  The last session did not end cleanly: %1. Restore it?  ")
                              .arg(autosave_->recoveryInfo().summary),
                          bar);
  text->setObjectName("RecoveryText");
  text->setStyleSheet("color: #b26a00; font-weight: bold;");
  bar->addWidget(text);
  QAction* restore = bar->addAction(tr("Restore"));
  restore->setObjectName("RestoreSession");
  restore->setToolTip(
      tr("Load its scene, relations and mode; an approved plan comes back for preview only and "
         "must be approved again"));
  QAction* discard = bar->addAction(tr("Discard"));
  discard->setObjectName("DiscardSession");
  discard->setToolTip(tr("Forget that session and delete its recovery file"));
  addToolBarBreak();
  addToolBar(Qt::TopToolBarArea, bar);
  connect(restore, &QAction::triggered, this, [this, bar] {
    autosave_->restore();
    bar->deleteLater();
  });
  connect(discard, &QAction::triggered, this, [this, bar] {
    autosave_->discard();
    bar->deleteLater();
  });
}

}  // namespace handey
