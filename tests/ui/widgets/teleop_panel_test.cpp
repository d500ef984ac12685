// TeleopPanel and AlarmPanel bound to a TeleopController: pressing a jog button starts the jog
// and releasing it stops it; keys jog the tool (Shift: rotate); the status line says what the
// last step did; the alarm panel lists what the controller keeps.

#include "ui/widgets/teleop_panel.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSignalSpy>
#include <QTest>

#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/widgets/alarm_panel.hpp"

namespace handey {
namespace {

void ensureApp() { test::qtApp(); }

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

TEST(TeleopPanel, PressingAndReleasingAJogButtonStartsAndStopsTheJog) {
  ensureApp();
  TeleopController teleop;
  TeleopPanel panel(teleop);
  EXPECT_EQ(panel.jointButton(0, 1), nullptr) << "no arm, no joint buttons";
  ASSERT_TRUE(teleop.setScene(figure1()));
  QPushButton* plus = panel.jointButton(0, 1);
  ASSERT_NE(plus, nullptr);
  ASSERT_NE(panel.jointButton(5, -1), nullptr);
  EXPECT_EQ(panel.jointButton(6, 1), nullptr);
  const double q0 = teleop.lastResult()->q[0];
  QSignalSpy jogging(&teleop, &TeleopController::joggingChanged);
  QTest::mousePress(plus, Qt::LeftButton);
  EXPECT_TRUE(teleop.isJogging());
  EXPECT_EQ(teleop.command().kind, JogCommand::Kind::Joint);
  EXPECT_EQ(teleop.command().index, 0);
  EXPECT_EQ(teleop.command().direction, 1);
  EXPECT_GT(teleop.lastResult()->q[0], q0) << "the press takes a first step";
  QTest::mouseRelease(plus, Qt::LeftButton);
  EXPECT_FALSE(teleop.isJogging());
  ASSERT_EQ(jogging.size(), 2);
  EXPECT_TRUE(jogging.at(0).at(0).toBool());
  EXPECT_FALSE(jogging.at(1).at(0).toBool());
  EXPECT_TRUE(panel.statusLine().text().startsWith("moved"))
      << panel.statusLine().text().toStdString();
  EXPECT_TRUE(panel.statusLine().text().contains("clearance"));

  QPushButton* down = panel.cartesianButton(false, 2, -1);
  ASSERT_NE(down, nullptr);
  QTest::mousePress(down, Qt::LeftButton);
  EXPECT_EQ(teleop.command().kind, JogCommand::Kind::Translate);
  EXPECT_EQ(teleop.command().index, 2);
  EXPECT_EQ(teleop.command().direction, -1);
  QTest::mouseRelease(down, Qt::LeftButton);
  EXPECT_FALSE(teleop.isJogging());
}

TEST(TeleopPanel, KeysJogTheToolAndShiftRotates) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  TeleopPanel panel(teleop);
  QTest::keyPress(&panel, Qt::Key_PageUp);
  EXPECT_TRUE(teleop.isJogging());
  EXPECT_EQ(teleop.command().kind, JogCommand::Kind::Translate);
  EXPECT_EQ(teleop.command().index, 2);
  EXPECT_EQ(teleop.command().direction, 1);
  QTest::keyRelease(&panel, Qt::Key_PageUp);
  EXPECT_FALSE(teleop.isJogging());
  QTest::keyPress(&panel, Qt::Key_Left, Qt::ShiftModifier);
  EXPECT_EQ(teleop.command().kind, JogCommand::Kind::Rotate);
  EXPECT_EQ(teleop.command().index, 0);
  EXPECT_EQ(teleop.command().direction, -1);
  QTest::keyRelease(&panel, Qt::Key_Left, Qt::ShiftModifier);
  EXPECT_FALSE(teleop.isJogging());
  // The speed slider sets the controller's speed.
  panel.speedSlider().setValue(25);
  EXPECT_DOUBLE_EQ(teleop.speed(), 0.25);
}

TEST(AlarmPanel, SaysWhyTheMonitorIsOffAndListsTheTimeline) {
  ensureApp();
  TeleopController teleop;
  AlarmPanel alarms(teleop);
  EXPECT_TRUE(alarms.summary().text().contains("off"));
  ASSERT_TRUE(teleop.setScene(figure1()));
  teleop.setMonitoring(true);
  EXPECT_TRUE(alarms.summary().text().contains("no task")) << alarms.summary().text().toStdString();
  teleop.setTask(loadTask(test::modelPath("tasks/figure1.task.json")));
  ASSERT_TRUE(teleop.monitorActive()) << teleop.monitorBlocker().toStdString();
  EXPECT_EQ(alarms.activeList().count(), static_cast<int>(teleop.activeAlarms().size()));
  EXPECT_EQ(alarms.timelineList().count(), static_cast<int>(teleop.timeline().size()));
  // Jog joint 2 toward the table until something is raised (clearance, then contact ahead).
  ASSERT_TRUE(teleop.startJointJog(1, 1));
  for (int i = 0; i < 200 && teleop.timeline().empty(); ++i) {
    teleop.stepOnce();
    teleop.waitForMonitor();  // the monitor evaluates on its worker thread
  }
  teleop.stopJog();
  ASSERT_FALSE(teleop.timeline().empty()) << "jogging raised nothing";
  EXPECT_EQ(alarms.timelineList().count(), static_cast<int>(teleop.timeline().size()));
  EXPECT_EQ(alarms.timelineList().item(0)->data(Qt::UserRole + 1).toString(), "raised");
  EXPECT_EQ(alarms.activeList().count(), static_cast<int>(teleop.activeAlarms().size()));
}

}  // namespace
}  // namespace handey
