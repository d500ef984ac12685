// ModePanel: one page per operating mode, switched by the ModeController; the autonomous
// page ticks its checklist and names the next action.

#include "ui/widgets/mode_panel.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSignalSpy>
#include <QSpinBox>
#include <QStackedWidget>

#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"
#include "ui/widgets/alarm_panel.hpp"
#include "ui/widgets/teleop_panel.hpp"

namespace handey {
namespace {

void ensureApp() { test::qtApp(); }

TEST(ModePanel, TheModeSwitchesThePage) {
  ensureApp();
  ModeController modes;
  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  ModePanel panel(modes, workcell, relations, plans);
  ASSERT_EQ(panel.pages().count(), 3);
  EXPECT_EQ(panel.pages().currentIndex(), 0);
  modes.setMode(OperatingMode::PartiallyAutomatic);
  EXPECT_EQ(panel.pages().currentIndex(), 1);
  // The partially automatic page: the teleoperation controls and the four requests.
  QWidget* partial = panel.pages().currentWidget();
  EXPECT_TRUE(partial->isAncestorOf(&panel.partialTeleop()));
  for (QPushButton* b : {&panel.alignButton(), &panel.approachButton(), &panel.toGoalButton(),
                         &panel.putDownButton()})
    EXPECT_TRUE(partial->isAncestorOf(b)) << b->text().toStdString();
  EXPECT_FALSE(panel.teleop().isMonitoring());
  modes.setMode(OperatingMode::Monitoring);
  EXPECT_EQ(panel.pages().currentIndex(), 2);
  EXPECT_TRUE(panel.findChild<QLabel*>("ModeTitle")->text().contains("Monitoring"));
  // The monitoring page: teleoperation and the alarms, monitoring on.
  QWidget* monitoring = panel.pages().currentWidget();
  EXPECT_TRUE(monitoring->isAncestorOf(&panel.monitorTeleop()));
  EXPECT_TRUE(monitoring->isAncestorOf(&panel.alarms()));
  EXPECT_TRUE(panel.teleop().isMonitoring());
  modes.setMode(OperatingMode::Autonomous);
  EXPECT_EQ(panel.pages().currentIndex(), 0);
}

TEST(ModePanel, TheAutonomousPageTicksWhatIsDoneAndNamesTheNextAction) {
  ensureApp();
  ModeController modes;
  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  ModePanel panel(modes, workcell, relations, plans);
  const QChar done(0x2611), open(0x2610);
  EXPECT_TRUE(panel.checkItem(0).text().startsWith(open));
  EXPECT_TRUE(panel.nextAction().text().contains("Open a workcell"));
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  relations.setScene(workcell.scene());
  EXPECT_TRUE(panel.checkItem(0).text().startsWith(done));
  EXPECT_TRUE(panel.checkItem(1).text().startsWith(open));
  ASSERT_TRUE(
      relations.loadTask(QString::fromStdString(test::modelPath("tasks/figure1.task.json"))));
  EXPECT_TRUE(panel.checkItem(1).text().startsWith(done));
  EXPECT_TRUE(panel.checkItem(2).text().startsWith(done));
  EXPECT_TRUE(panel.checkItem(3).text().startsWith(open));
  EXPECT_TRUE(panel.nextAction().text().contains("Plan the task"))
      << panel.nextAction().text().toStdString();
}

TEST(ModePanel, TheTeleopPagesFollowTheWorkcellAndTheTask) {
  ensureApp();
  ModeController modes;
  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  ModePanel panel(modes, workcell, relations, plans);
  EXPECT_FALSE(panel.teleop().hasScene());
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  relations.setScene(workcell.scene());
  EXPECT_TRUE(panel.teleop().hasScene()) << "the loaded workcell is jogged";
  ASSERT_NE(panel.partialTeleop().jointButton(0, 1), nullptr);
  modes.setMode(OperatingMode::Monitoring);
  EXPECT_TRUE(panel.alarms().summary().text().contains("no task"));
  ASSERT_TRUE(
      relations.loadTask(QString::fromStdString(test::modelPath("tasks/figure1.task.json"))));
  EXPECT_TRUE(panel.teleop().monitorActive()) << panel.teleop().monitorBlocker().toStdString();
  // A request without a picked face of B says what is missing and hands nothing over.
  modes.setMode(OperatingMode::PartiallyAutomatic);
  EXPECT_FALSE(panel.requestAlign());
  EXPECT_TRUE(panel.partialResult().text().contains("pick"))
      << panel.partialResult().text().toStdString();
  EXPECT_FALSE(plans.hasPlan());
  // Holding nothing, "to the goal" is a failed plan shown with its reason, or refused. It is
  // planned in the background: the buttons wait meanwhile.
  QSignalSpy busy(&panel.teleop(), &TeleopController::partialBusyChanged);
  if (panel.requestToGoal()) {
    EXPECT_FALSE(panel.toGoalButton().isEnabled());
    if (busy.size() < 2) ASSERT_TRUE(busy.wait(60000));
  }
  EXPECT_TRUE(panel.toGoalButton().isEnabled());
  EXPECT_FALSE(panel.partialResult().text().isEmpty());
  EXPECT_FALSE(panel.partialResult().text().contains("Planning the request"))
      << panel.partialResult().text().toStdString();
}

}  // namespace
}  // namespace handey
