// ModeController: the operating mode, its signal and settings key; the autonomous mode's
// checklist and next action as the Figure-1 task is stated, planned, approved and executed.

#include "ui/controllers/mode_controller.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QSignalSpy>

#include "core/exec/execute.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

constexpr int kWaitMs = 120000;  // guards against a hang only

void ensureApp() {
  test::qtApp();
  qRegisterMetaType<handey::ExecutionReport>("handey::ExecutionReport");
}

TEST(ModeController, StartsAutonomousAndSignalsEachChangeOnce) {
  ensureApp();
  ModeController modes;
  EXPECT_EQ(modes.mode(), OperatingMode::Autonomous);
  QSignalSpy changed(&modes, &ModeController::modeChanged);
  QSignalSpy status(&modes, &ModeController::statusChanged);
  modes.setMode(OperatingMode::Monitoring);
  modes.setMode(OperatingMode::Monitoring);  // no change, no signal
  ASSERT_EQ(changed.size(), 1);
  EXPECT_EQ(changed.at(0).at(0).value<OperatingMode>(), OperatingMode::Monitoring);
  EXPECT_TRUE(status.last().at(0).toString().contains("Monitoring"));
  EXPECT_EQ(modes.mode(), OperatingMode::Monitoring);
}

TEST(ModeController, NamesRoundTripAndAnUnknownNameIsRejected) {
  ensureApp();
  for (OperatingMode mode :
       {OperatingMode::Autonomous, OperatingMode::PartiallyAutomatic, OperatingMode::Monitoring}) {
    EXPECT_EQ(operatingModeFromString(toString(mode)), mode);
    EXPECT_FALSE(modeLabel(mode).isEmpty());
  }
  EXPECT_FALSE(operatingModeFromString("manual").has_value());
  ModeController modes;
  QSignalSpy errors(&modes, &ModeController::errorOccurred);
  EXPECT_TRUE(modes.setModeByName("partially_automatic"));
  EXPECT_EQ(modes.mode(), OperatingMode::PartiallyAutomatic);
  EXPECT_FALSE(modes.setModeByName("manual"));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.at(0).at(0).toString().contains("manual"));
  EXPECT_EQ(modes.mode(), OperatingMode::PartiallyAutomatic);  // unchanged
}

TEST(ModeController, TheAutonomousChecklistFollowsTheTaskThePlanAndTheApproval) {
  ensureApp();
  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  AutonomousReadiness r = ModeController::readiness(workcell.hasScene(), relations, plans);
  EXPECT_FALSE(r.scene);
  EXPECT_TRUE(r.next.contains("Open a workcell"));

  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  relations.setScene(workcell.scene());
  plans.setWorld(workcell.scene());
  r = ModeController::readiness(true, relations, plans);
  EXPECT_TRUE(r.scene);
  EXPECT_FALSE(r.task);
  EXPECT_TRUE(r.next.contains("Choose the part"));
  ASSERT_TRUE(relations.setParts("A", "B"));
  r = ModeController::readiness(true, relations, plans);
  EXPECT_FALSE(r.task);
  EXPECT_TRUE(r.next.contains("Pick a face"));

  ASSERT_TRUE(
      relations.loadTask(QString::fromStdString(test::modelPath("tasks/figure1.task.json"))));
  r = ModeController::readiness(true, relations, plans);
  EXPECT_TRUE(r.task);
  EXPECT_TRUE(r.solved);
  EXPECT_FALSE(r.planned);
  EXPECT_TRUE(r.next.contains("Plan the task"));

  QSignalSpy planned(&plans, &PlanController::planned);
  ASSERT_TRUE(plans.plan(workcell.scene(), relations.toTask()));
  EXPECT_TRUE(ModeController::readiness(true, relations, plans).next.contains("Wait"));
  ASSERT_TRUE(planned.wait(kWaitMs));
  ASSERT_TRUE(planned.last().at(0).toBool());
  r = ModeController::readiness(true, relations, plans);
  EXPECT_TRUE(r.planned);
  EXPECT_FALSE(r.approved);
  EXPECT_FALSE(r.executable);
  EXPECT_TRUE(r.next.contains("approve"));

  ASSERT_TRUE(plans.approve());
  r = ModeController::readiness(true, relations, plans);
  EXPECT_TRUE(r.approved);
  EXPECT_TRUE(r.executable);
  EXPECT_TRUE(r.next.contains("Execute"));

  QSignalSpy executed(&plans, &PlanController::executed);
  ASSERT_TRUE(plans.execute());
  ASSERT_TRUE(executed.wait(kWaitMs));
  r = ModeController::readiness(true, relations, plans);
  EXPECT_TRUE(r.executed);
  EXPECT_FALSE(r.executable);
  EXPECT_TRUE(r.next.contains("Done"));
}

}  // namespace
}  // namespace handey
