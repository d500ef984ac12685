#include "ui/widgets/task_panel.hpp"

#include <gtest/gtest.h>

#include <QApplication>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSignalSpy>
#include <QSlider>

#include "core/exec/execute.hpp"
#include "tests/support/test_support.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/relation_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

TEST(TaskPanel, StatesTheTaskPlansScrubsApprovesAndExecutes) {
  int argc = 1;
  char name[] = "test";
  char* argv[] = {name};
  QApplication app(argc, argv);
  qRegisterMetaType<handey::ExecutionReport>("handey::ExecutionReport");
  WorkcellController workcell;
  RelationController relations;
  PlanController plans;
  TaskPanel panel(workcell, relations, plans);
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  relations.setScene(workcell.scene());
  plans.setWorld(workcell.scene());
  EXPECT_FALSE(panel.planButton().isEnabled());  // nothing stated yet

  ASSERT_TRUE(
      relations.loadTask(QString::fromStdString(test::modelPath("tasks/figure1.task.json"))));
  ASSERT_EQ(panel.relationList().count(), 4);
  EXPECT_TRUE(panel.relationList().item(0)->text().contains("against"));
  EXPECT_FALSE(panel.solveLabel().text().isEmpty());
  ASSERT_TRUE(panel.planButton().isEnabled());
  EXPECT_FALSE(panel.executeButton().isEnabled());

  QSignalSpy planned(&plans, &PlanController::planned);
  panel.planButton().click();
  ASSERT_TRUE(planned.wait(30000));
  ASSERT_TRUE(planned.at(0).at(0).toBool());
  EXPECT_TRUE(panel.planLabel().text().contains("s of motion"));
  // Scrubbing moves the arm of the workcell (the 3-D view follows it).
  const Eigen::VectorXd home = workcell.configuration();
  panel.timeline().setValue(500);
  EXPECT_GT((workcell.configuration() - home).norm(), 0.01);
  EXPECT_NEAR(plans.currentTime(), 0.5 * plans.duration(), plans.duration() / 999.0);

  EXPECT_FALSE(panel.executeButton().isEnabled());  // not approved
  ASSERT_TRUE(panel.approveButton().isEnabled());
  panel.approveButton().click();
  ASSERT_TRUE(panel.executeButton().isEnabled());
  QSignalSpy executed(&plans, &PlanController::executed);
  panel.executeButton().click();
  ASSERT_TRUE(executed.wait(30000));
  EXPECT_TRUE(panel.planLabel().text().contains("completed"))
      << panel.planLabel().text().toStdString();
}

}  // namespace
}  // namespace handey
