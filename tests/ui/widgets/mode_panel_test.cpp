// ModePanel: one page per operating mode, switched by the ModeController; the autonomous
// page ticks its checklist and names the next action.

#include "ui/widgets/mode_panel.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QLabel>
#include <QStackedWidget>

#include "tests/support/test_support.hpp"
#include "ui/controllers/mode_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

void ensureApp() {
  static int argc = 1;
  static char name[] = "handey_test_ui_modes";
  static char* argv[] = {name, nullptr};
  if (!QCoreApplication::instance()) new QApplication(argc, argv);
}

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
  auto* placeholder = panel.pages().currentWidget()->findChild<QLabel*>("ModePlaceholder");
  ASSERT_NE(placeholder, nullptr);
  EXPECT_TRUE(placeholder->text().contains("issue 11"));
  modes.setMode(OperatingMode::Monitoring);
  EXPECT_EQ(panel.pages().currentIndex(), 2);
  EXPECT_TRUE(panel.findChild<QLabel*>("ModeTitle")->text().contains("Monitoring"));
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

}  // namespace
}  // namespace handey
