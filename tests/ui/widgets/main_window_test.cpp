// MainWindow wiring: a loaded scene reaches the view, the title, the status area, the log
// and the recent files; a failed load shows in the status area without a dialog and keeps
// the workcell; the window layout is kept between runs; the relation actions in the menus;
// task and plan files with the modified mark; the mode selector, its dock and its setting;
// shortcuts in tooltips. Needs an X display with OpenGL.

#include "ui/widgets/main_window.hpp"

#include <QVTKOpenGLNativeWidget.h>
#include <gtest/gtest.h>
#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkRenderer.h>

#include <QAbstractButton>
#include <QAbstractItemView>
#include <QAbstractSpinBox>
#include <QAction>
#include <QApplication>
#include <QComboBox>
#include <QDockWidget>
#include <QElapsedTimer>
#include <QLabel>
#include <QMap>
#include <QMenu>
#include <QMouseEvent>
#include <QPlainTextEdit>
#include <QSettings>
#include <QSignalSpy>
#include <QSlider>
#include <QStackedWidget>
#include <QSurfaceFormat>
#include <QTabBar>
#include <QToolBar>
#include <QToolButton>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>

#include "core/exec/execute.hpp"
#include "core/task/plan.hpp"
#include "core/task/task.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/message_log.hpp"
#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/recent_files.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/robot_connection_controller.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/mode_panel.hpp"
#include "ui/widgets/task_panel.hpp"
#include "ui/widgets/workcell_view.hpp"

namespace handey {
namespace {

class MainWindowTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY") || !*std::getenv("DISPLAY")) {
      GTEST_SKIP() << "no X display (DISPLAY unset): run under xvfb-run";
    }
    test::qtApp(QVTKOpenGLNativeWidget::defaultFormat());
    QCoreApplication::setOrganizationName("HandeyTest");
    QCoreApplication::setApplicationName("main_window_test");
    QSettings::setDefaultFormat(QSettings::IniFormat);
    QSettings::setPath(QSettings::IniFormat, QSettings::UserScope,
                       QString::fromStdString(test::tempDir()));
    QSettings().clear();
    log_.follow(&workcell_);
  }

  QLabel* statusArea(MainWindow& window) { return window.findChild<QLabel*>("StatusArea"); }

  static QAction* actionFor(QWidget& window, const QKeySequence& key) {
    for (QAction* action : window.findChildren<QAction*>()) {
      if (action->shortcut() == key) return action;
    }
    return nullptr;
  }

  const QString figure1_ = QString::fromStdString(test::modelPath("scenes/figure1.scene.json"));
  MessageLog log_;
  WorkcellController workcell_;
};

TEST_F(MainWindowTest, ALoadedSceneReachesViewTitleStatusLogAndRecentFiles) {
  MainWindow window(workcell_, log_, {});
  window.show();
  QApplication::processEvents();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  EXPECT_TRUE(window.windowTitle().contains("figure1.scene.json"))
      << window.windowTitle().toStdString();
  EXPECT_EQ(window.view().sceneRenderer().bodyActorCount(),
            static_cast<int>(workcell_.scene().bodies().size()));
  ASSERT_NE(statusArea(window), nullptr);
  EXPECT_TRUE(statusArea(window)->text().contains("bodies"));
  auto* log_text = window.findChild<QPlainTextEdit*>();
  ASSERT_NE(log_text, nullptr);
  EXPECT_TRUE(log_text->toPlainText().contains("Loaded figure1.scene.json"));
  EXPECT_EQ(RecentFiles("recent/scenes").files().value(0), workcell_.scenePath());
}

TEST_F(MainWindowTest, LocatingAPartShowsWhereItIsInThePanelAndAsAGhostInTheView) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  auto* dock = window.findChild<QDockWidget*>("PerceptionDock");
  ASSERT_NE(dock, nullptr);
  QAbstractButton* acquire = nullptr;
  QAbstractButton* locate = nullptr;
  for (QAbstractButton* b : dock->findChildren<QAbstractButton*>()) {
    if (b->text() == "Acquire") acquire = b;
    if (b->text() == "Locate") locate = b;
  }
  ASSERT_TRUE(acquire && locate);
  acquire->click();
  locate->click();  // the part box holds A first
  QApplication::processEvents();
  auto* status = window.findChild<QLabel*>("PerceptionStatus");
  ASSERT_NE(status, nullptr);
  EXPECT_TRUE(status->text().startsWith("Found A at")) << status->text().toStdString();
  EXPECT_TRUE(status->text().contains("score")) << status->text().toStdString();
  // The located pose in the 3-D view: a ghost of A within a few millimetres of where A is.
  ASSERT_NE(window.view().sceneRenderer().ghostActor("located"), nullptr);
  double b[6];
  window.view().sceneRenderer().ghostActor("located")->GetBounds(b);
  const Eigen::Vector3d centre(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]));
  const Body& a = workcell_.scene().body("A");
  EXPECT_LT((centre - a.pose * a.geometry->bounds().center()).norm(), 0.01);
}

TEST_F(MainWindowTest, TheRobotMenuAndStatusFollowTheRobotLink) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  auto* status = window.findChild<QLabel*>("RobotStatus");
  ASSERT_NE(status, nullptr);
  EXPECT_EQ(status->text(), "Robot: simulated robot");
  auto* reconnect = window.findChild<QAction*>("RobotReconnect");
  ASSERT_NE(reconnect, nullptr);
  EXPECT_FALSE(reconnect->isEnabled()) << "nothing to reconnect to";
  ASSERT_NE(window.findChild<QAction*>("RobotConnect"), nullptr);
  ASSERT_NE(window.findChild<QAction*>("RobotSimulated"), nullptr);

  const std::string token = "main-window-robot-token";
  auto robotd =
      std::make_unique<test::Robotd>(token, std::vector<std::string>{"--time-scale", "0"});
  ASSERT_GT(robotd->port(), 0) << "handey-robotd did not start";
  const std::string token_file = test::tempDir() + "/main_window_robot.token";
  test::writePrivateFile(token_file, token + "\n");
  QSignalSpy connected(&window.robot(), &RobotConnectionController::connected);
  ASSERT_TRUE(window.robot().connectTo(QString("127.0.0.1:%1").arg(robotd->port()),
                                       QString::fromStdString(token_file)));
  ASSERT_TRUE(connected.wait(10000));
  EXPECT_TRUE(status->text().contains("robot controller at 127.0.0.1"))
      << status->text().toStdString();
  EXPECT_TRUE(window.plans().robotDescription().contains("robot controller"));

  // The link lost: the status bar says so in red, the alarm stands, Reconnect is offered.
  robotd->kill(SIGKILL);
  window.robot().markLost("the controller stopped answering");
  QApplication::processEvents();
  EXPECT_EQ(status->text(), "Robot: STATE UNKNOWN");
  EXPECT_TRUE(status->styleSheet().contains("background"));
  EXPECT_TRUE(reconnect->isEnabled());
  bool alarm = false;
  for (const Alarm& a : window.modePanel().teleop().activeAlarms())
    alarm |= a.kind == AlarmKind::RobotStateUnknown && a.severity == AlarmSeverity::Critical;
  EXPECT_TRUE(alarm) << "the alarm panel shows it";
  EXPECT_TRUE(statusArea(window)->text().contains("unknown"))
      << statusArea(window)->text().toStdString();

  window.findChild<QAction*>("RobotSimulated")->trigger();
  QApplication::processEvents();
  EXPECT_EQ(status->text(), "Robot: simulated robot");
  EXPECT_FALSE(reconnect->isEnabled());
  for (const Alarm& a : window.modePanel().teleop().activeAlarms())
    EXPECT_NE(a.kind, AlarmKind::RobotStateUnknown);
}

// Jogging the connected controller in the window: the view draws the arm it reports and,
// faint, the arm the jog commands while they differ; once the arm has come to rest, only it.
TEST_F(MainWindowTest, AJogOfTheControllerShowsTheCommandedArmFaintBesideTheReportedOne) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  const std::string token = "main-window-jog-token-7Qx2Lm";
  test::Robotd robotd(token, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  const std::string token_file = test::tempDir() + "/main_window_jog.token";
  test::writePrivateFile(token_file, token + "\n");
  QSignalSpy connected(&window.robot(), &RobotConnectionController::connected);
  ASSERT_TRUE(window.robot().connectTo(QString("127.0.0.1:%1").arg(robotd.port()),
                                       QString::fromStdString(token_file)));
  ASSERT_TRUE(connected.wait(10000));
  TeleopController& teleop = window.modePanel().teleop();
  ASSERT_TRUE(teleop.jogsRobot());
  QSignalSpy settled(&teleop, &TeleopController::robotSettled);
  teleop.setSpeed(0.5);
  ASSERT_TRUE(teleop.startJointJog(0, +1));
  bool ghost_seen = false;
  QElapsedTimer clock;
  clock.start();
  while (clock.elapsed() < 400) {
    QApplication::processEvents(QEventLoop::AllEvents, 5);
    ghost_seen = ghost_seen || !window.view().sceneRenderer().armGhostActors().empty();
  }
  teleop.stopJog();
  ASSERT_TRUE(settled.wait(5000));
  QApplication::processEvents();
  EXPECT_TRUE(ghost_seen) << "the commanded arm was never drawn";
  EXPECT_TRUE(window.view().sceneRenderer().armGhostActors().empty())
      << "the commanded arm stays after the arm came to rest";
}

TEST_F(MainWindowTest, AFailedLoadShowsInTheStatusAreaAndKeepsTheWorkcell) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  const int bodies = window.view().sceneRenderer().bodyActorCount();
  window.openScene(QString::fromStdString(test::tempDir() + "/absent.scene.json"));
  QApplication::processEvents();
  EXPECT_TRUE(statusArea(window)->text().contains("absent.scene.json"))
      << statusArea(window)->text().toStdString();
  EXPECT_TRUE(statusArea(window)->styleSheet().contains("color"));
  EXPECT_TRUE(window.findChild<QPlainTextEdit*>()->toPlainText().contains("[error]"));
  EXPECT_EQ(window.view().sceneRenderer().bodyActorCount(), bodies);
  EXPECT_TRUE(window.windowTitle().contains("figure1.scene.json"));
}

TEST_F(MainWindowTest, WindowGeometryIsKeptBetweenRuns) {
  {
    MainWindow window(workcell_, log_, {});
    window.show();
    window.resize(900, 640);
    QApplication::processEvents();
    window.close();
  }
  EXPECT_FALSE(QSettings().value("main_window/geometry").toByteArray().isEmpty());
  MainWindow again(workcell_, log_, {});
  EXPECT_EQ(again.size(), QSize(900, 640));

  // --screenshot windows neither restore nor save the layout.
  MainWindow batch(workcell_, log_, {/*persist_settings=*/false});
  EXPECT_EQ(batch.size(), QSize(1280, 800));
}

Eigen::Vector3d viewDirection(MainWindow& window) {
  vtkCamera* camera = window.view().sceneRenderer().renderer()->GetActiveCamera();
  return Eigen::Map<const Eigen::Vector3d>(camera->GetDirectionOfProjection()).normalized();
}

TEST_F(MainWindowTest, StandardViewShortcutsPointTheCamera) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  const auto trigger = [&](const QString& key) {
    for (QAction* action : window.findChildren<QAction*>()) {
      if (action->shortcut() == QKeySequence(key)) {
        action->trigger();
        return true;
      }
    }
    return false;
  };
  ASSERT_TRUE(trigger("7"));  // top
  EXPECT_NEAR(viewDirection(window).z(), -1.0, 1e-6);
  ASSERT_TRUE(trigger("1"));  // front: looking along +y
  EXPECT_NEAR(viewDirection(window).y(), 1.0, 1e-6);
  ASSERT_TRUE(trigger("3"));  // right side: looking along -x
  EXPECT_NEAR(viewDirection(window).x(), -1.0, 1e-6);
  ASSERT_TRUE(trigger("F"));  // fit keeps the direction
  EXPECT_NEAR(viewDirection(window).x(), -1.0, 1e-6);
}

TEST_F(MainWindowTest, DraggingWithTheLeftButtonOrbitsTheCamera) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  const Eigen::Vector3d before = viewDirection(window);
  QWidget* view = &window.view();
  const QPoint start = view->rect().center();
  const auto send = [&](QEvent::Type type, QPoint at, Qt::MouseButtons buttons) {
    QMouseEvent event(type, at, view->mapToGlobal(at), Qt::LeftButton, buttons, Qt::NoModifier);
    QApplication::sendEvent(view, &event);
  };
  send(QEvent::MouseButtonPress, start, Qt::LeftButton);
  for (int step = 1; step <= 10; ++step) {
    send(QEvent::MouseMove, start + QPoint(12 * step, 0), Qt::LeftButton);
  }
  send(QEvent::MouseButtonRelease, start + QPoint(120, 0), Qt::NoButton);
  QApplication::processEvents();
  const Eigen::Vector3d after = viewDirection(window);
  EXPECT_GT(std::acos(std::clamp(before.dot(after), -1.0, 1.0)), 0.1)
      << "before " << before.transpose() << " after " << after.transpose();
}

TEST_F(MainWindowTest, RelationActionsFollowThePicksAndUndoFollowsTheController) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  QMenu* menu = window.relationMenu();
  ASSERT_NE(menu, nullptr);
  QStringList texts;
  for (QAction* a : menu->actions()) texts << a->text().remove('&');
  EXPECT_TRUE(texts.contains("Against") && texts.contains("Parallel") && texts.contains("Coplanar"))
      << texts.join(", ").toStdString();
  QAction* against = actionFor(window, QKeySequence("A"));
  ASSERT_NE(against, nullptr);
  EXPECT_FALSE(against->isEnabled());
  RelationController& relations = window.relations();
  ASSERT_TRUE(relations.setParts("A", "B"));
  ASSERT_TRUE(relations.setPickedFace("A", 0));
  EXPECT_FALSE(against->isEnabled());
  ASSERT_TRUE(relations.setPickedFace("B", 0));
  EXPECT_TRUE(against->isEnabled());
  against->trigger();
  ASSERT_EQ(relations.relationCount(), 1);
  EXPECT_EQ(relations.relations()[0].type, RelationType::Against);
  EXPECT_TRUE(window.windowTitle().endsWith("*")) << window.windowTitle().toStdString();

  QAction* undo = actionFor(window, QKeySequence::Undo);
  QAction* redo = actionFor(window, QKeySequence::Redo);
  ASSERT_NE(undo, nullptr);
  ASSERT_NE(redo, nullptr);
  EXPECT_TRUE(undo->isEnabled());
  EXPECT_TRUE(undo->text().contains(relations.undoText()));
  EXPECT_FALSE(redo->isEnabled());
  undo->trigger();
  EXPECT_EQ(relations.relationCount(), 0);
  EXPECT_TRUE(redo->isEnabled());
  redo->trigger();
  EXPECT_EQ(relations.relationCount(), 1);
  // The same actions pop up as a context menu (for a click on a face in the 3-D view).
  window.showRelationMenu(window.mapToGlobal(QPoint(100, 100)));
  QApplication::processEvents();
  EXPECT_TRUE(menu->isVisible());
  menu->close();
}

TEST_F(MainWindowTest, TaskFilesCarryTheModifiedMarkAndThePlanIsSavedAtomically) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  ASSERT_TRUE(window.openTask(QString::fromStdString(test::modelPath("tasks/figure1.task.json"))));
  EXPECT_TRUE(window.windowTitle().contains("figure1.task.json"));
  EXPECT_FALSE(window.windowTitle().endsWith("*"));
  ASSERT_TRUE(window.relations().setRelationSense(2, Sense::Either));
  EXPECT_TRUE(window.windowTitle().endsWith("*"));
  const QString task_path = QString::fromStdString(test::tempDir() + "/edited.task.json");
  ASSERT_TRUE(window.saveTaskTo(task_path));
  EXPECT_TRUE(window.windowTitle().contains("edited.task.json"));
  EXPECT_FALSE(window.windowTitle().endsWith("*"));
  EXPECT_EQ(loadTask(task_path.toStdString()).steps[0].relations[2].sense, Sense::Either);

  // No plan yet: refused in the status area, no dialog, no file.
  const QString plan_path = QString::fromStdString(test::tempDir() + "/figure1.plan.json");
  EXPECT_FALSE(window.savePlanTo(plan_path));
  EXPECT_TRUE(statusArea(window)->text().contains("no plan"))
      << statusArea(window)->text().toStdString();
  ASSERT_TRUE(window.plans().plan(workcell_.scene(), window.relations().toTask()));
  QElapsedTimer clock;  // guards against a hang only: planning Figure 1 takes < 1 s
  clock.start();
  while (window.plans().isBusy() && clock.elapsed() < 120000) {
    QApplication::processEvents(QEventLoop::WaitForMoreEvents, 50);
  }
  ASSERT_TRUE(window.plans().hasPlan());
  ASSERT_TRUE(window.savePlanTo(plan_path));
  const Plan saved = loadPlan(plan_path.toStdString());
  EXPECT_EQ(saved.status, Plan::Status::Ok);
  EXPECT_EQ(saved.ops.size(), window.plans().plan().ops.size());
  // An unwritable place: an error in the status area, the window goes on.
  EXPECT_FALSE(window.savePlanTo(QString::fromStdString(test::tempDir() + "/no/such/dir/p.json")));
  EXPECT_TRUE(statusArea(window)->styleSheet().contains("color"));
}

// One world after an execution: the window's title marks the world as changed, the old depth
// map is gone, and Acquire and Locate find A where the execution left it.
TEST_F(MainWindowTest, AfterAnExecutionEveryPanelShowsTheWorldItLeft) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  TaskStep step;
  step.place = "A";
  step.on = "table";
  Relation against;
  against.a.face = 0;
  against.b.face = 1;
  step.relations.push_back(against);
  Pose in_table = Pose::Identity();
  in_table.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  in_table.translation() = Eigen::Vector3d(0.035, 0.0, 0.025);  // A to world (0.41, 0, 0)
  step.reference = in_table;
  Task task;
  task.steps.push_back(step);
  const auto wait = [&] {
    QElapsedTimer clock;  // a hang guard: planning and executing take about a second
    clock.start();
    while (window.plans().isBusy() && clock.elapsed() < 120000) {
      QApplication::processEvents(QEventLoop::WaitForMoreEvents, 50);
    }
    QApplication::processEvents();
  };
  ASSERT_TRUE(window.plans().plan(workcell_.scene(), task));
  wait();
  ASSERT_EQ(window.plans().plan().status, Plan::Status::Ok) << window.plans().plan().failure_reason;
  ASSERT_TRUE(window.plans().approve());
  ASSERT_TRUE(window.plans().execute());
  wait();
  ASSERT_EQ(window.plans().state(), PlanController::State::Executed);
  EXPECT_TRUE(window.windowTitle().contains("figure1.scene.json*"))
      << window.windowTitle().toStdString();
  auto* status = window.findChild<QLabel*>("PerceptionStatus");
  ASSERT_NE(status, nullptr);
  EXPECT_TRUE(status->text().contains("acquire a new depth map")) << status->text().toStdString();
  auto* dock = window.findChild<QDockWidget*>("PerceptionDock");
  QAbstractButton* acquire = nullptr;
  QAbstractButton* locate = nullptr;
  for (QAbstractButton* b : dock->findChildren<QAbstractButton*>()) {
    if (b->text() == "Acquire") acquire = b;
    if (b->text() == "Locate") locate = b;
  }
  ASSERT_TRUE(acquire && locate);
  acquire->click();
  locate->click();
  QApplication::processEvents();
  EXPECT_TRUE(status->text().startsWith("Found A at")) << status->text().toStdString();
  ASSERT_NE(window.view().sceneRenderer().ghostActor("located"), nullptr);
  double b[6];
  window.view().sceneRenderer().ghostActor("located")->GetBounds(b);
  const Eigen::Vector3d centre(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5]));
  const Body& a = workcell_.scene().body("A");
  EXPECT_LT((a.pose.translation() - Eigen::Vector3d(0.41, 0.0, 0.0)).norm(), 1e-3);
  EXPECT_LT((centre - a.pose * a.geometry->bounds().center()).norm(), 0.01);
}

TEST_F(MainWindowTest, TheModeSelectorSwitchesTheModeDockAndIsKeptBetweenRuns) {
  {
    MainWindow window(workcell_, log_, {});
    window.show();
    QApplication::processEvents();
    EXPECT_EQ(window.modes().mode(), OperatingMode::Autonomous);
    EXPECT_EQ(window.modePanel().pages().currentIndex(), 0);
    auto* mode_status = window.findChild<QLabel*>("ModeStatus");
    ASSERT_NE(mode_status, nullptr);
    EXPECT_TRUE(mode_status->text().contains("Autonomous"));

    QAction* monitoring = actionFor(window, QKeySequence("Ctrl+Alt+3"));
    ASSERT_NE(monitoring, nullptr);
    monitoring->trigger();
    EXPECT_EQ(window.modes().mode(), OperatingMode::Monitoring);
    EXPECT_EQ(window.modePanel().pages().currentIndex(), 2);
    EXPECT_TRUE(mode_status->text().contains("Monitoring"));
    auto* box = window.findChild<QComboBox*>("ModeBox");
    ASSERT_NE(box, nullptr);
    EXPECT_EQ(box->currentData().toInt(), static_cast<int>(OperatingMode::Monitoring));
    EXPECT_TRUE(monitoring->isChecked());

    // The toolbar combo drives the same mode, and the radio actions follow.
    box->setCurrentIndex(box->findData(static_cast<int>(OperatingMode::PartiallyAutomatic)));
    emit box->activated(box->currentIndex());
    EXPECT_EQ(window.modes().mode(), OperatingMode::PartiallyAutomatic);
    EXPECT_EQ(window.modePanel().pages().currentIndex(), 1);
    EXPECT_FALSE(monitoring->isChecked());
    EXPECT_TRUE(actionFor(window, QKeySequence("Ctrl+Alt+2"))->isChecked());
    window.close();
  }
  MainWindow again(workcell_, log_, {});
  EXPECT_EQ(again.modes().mode(), OperatingMode::PartiallyAutomatic);
  EXPECT_EQ(again.modePanel().pages().currentIndex(), 1);
  // --screenshot windows do not take the operator's mode.
  MainWindow batch(workcell_, log_, {/*persist_settings=*/false});
  EXPECT_EQ(batch.modes().mode(), OperatingMode::Autonomous);
}

TEST_F(MainWindowTest, EveryDockAndToolbarIsNamedAndTheirLayoutIsKept) {
  {
    MainWindow window(workcell_, log_, {});
    window.show();
    QApplication::processEvents();
    QStringList names;
    for (QDockWidget* dock : window.findChildren<QDockWidget*>()) names << dock->objectName();
    for (QToolBar* bar : window.findChildren<QToolBar*>()) names << bar->objectName();
    for (const char* expected :
         {"TaskDock", "ModeDock", "LogDock", "RelationsToolBar", "ModeToolBar"}) {
      EXPECT_TRUE(names.contains(expected)) << expected;
    }
    for (const QString& name : names) {
      EXPECT_FALSE(name.isEmpty());
      EXPECT_EQ(names.count(name), 1) << name.toStdString();
    }
    window.findChild<QDockWidget*>("ModeDock")->hide();
    window.findChild<QToolBar*>("RelationsToolBar")->hide();
    window.close();
  }
  MainWindow again(workcell_, log_, {});
  again.show();
  QApplication::processEvents();
  EXPECT_TRUE(again.findChild<QDockWidget*>("ModeDock")->isHidden());
  EXPECT_TRUE(again.findChild<QToolBar*>("RelationsToolBar")->isHidden());
  EXPECT_FALSE(again.findChild<QDockWidget*>("TaskDock")->isHidden());
}

TEST_F(MainWindowTest, ShortcutsAreUniqueAndListedInTooltipsAndEveryControlHasATooltip) {
  MainWindow window(workcell_, log_, {});
  window.show();
  ASSERT_TRUE(workcell_.loadScene(figure1_));
  QApplication::processEvents();
  QMap<QString, int> uses;
  for (QAction* action : window.findChildren<QAction*>()) {
    if (action->shortcut().isEmpty()) continue;
    const QString key = action->shortcut().toString(QKeySequence::NativeText);
    ++uses[key];
    EXPECT_TRUE(action->toolTip().contains(key))
        << action->text().toStdString() << ": " << action->toolTip().toStdString();
  }
  for (QAbstractButton* button : window.findChildren<QAbstractButton*>()) {
    // A tool button showing an action is counted with the action.
    auto* tool = qobject_cast<QToolButton*>(button);
    if (button->shortcut().isEmpty() || (tool && tool->defaultAction())) continue;
    const QString key = button->shortcut().toString(QKeySequence::NativeText);
    ++uses[key];
    EXPECT_TRUE(button->toolTip().contains(key)) << button->toolTip().toStdString();
  }
  for (auto it = uses.begin(); it != uses.end(); ++it) {
    EXPECT_EQ(it.value(), 1) << "shortcut " << it.key().toStdString() << " is ambiguous";
  }
  EXPECT_GE(uses.size(), 20);

  QStringList missing;
  for (QWidget* panel :
       {static_cast<QWidget*>(&window.taskPanel()), static_cast<QWidget*>(&window.modePanel())}) {
    for (QWidget* w : panel->findChildren<QWidget*>()) {
      const bool control = qobject_cast<QAbstractButton*>(w) || qobject_cast<QComboBox*>(w) ||
                           qobject_cast<QAbstractSpinBox*>(w) || qobject_cast<QSlider*>(w) ||
                           qobject_cast<QAbstractItemView*>(w);
      // Qt's own parts (a tab bar's scroll arrows, a combo box's popup list) are not ours.
      const bool internal =
          qobject_cast<QTabBar*>(w->parentWidget()) ||
          qobject_cast<QAbstractItemView*>(w->parentWidget()) ||
          w->objectName().startsWith("qt_") || qobject_cast<QComboBox*>(w->parentWidget()) ||
          (w->parentWidget() && w->parentWidget()->inherits("QComboBoxPrivateContainer"));
      if (control && !internal && w->toolTip().isEmpty()) {
        missing << QString("%1 '%2'").arg(w->metaObject()->className(), w->objectName());
      }
    }
  }
  EXPECT_TRUE(missing.isEmpty()) << missing.join(", ").toStdString();
}

}  // namespace
}  // namespace handey
