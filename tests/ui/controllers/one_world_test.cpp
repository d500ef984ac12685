// One world after an execution: the world the execution leaves becomes the
// workcell's current world, which perception and the next plan read. Figure 1's part A is
// moved within the V-area by a plan that runs on the simulated robot; then A is acquired,
// located and planned for again, all from where it now lies, not from the scene file.

#include "ui/controllers/one_world.hpp"

#include <gtest/gtest.h>

#include <QCoreApplication>
#include <QSignalSpy>

#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"
#include "ui/controllers/perception_controller.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

constexpr int kWaitMs = 120000;  // a hang guard: each plan takes well under a second

QCoreApplication& app() {
  static int argc = 1;
  static char name[] = "handey_test_ui_one_world";
  static char* argv[] = {name, nullptr};
  static QCoreApplication instance(argc, argv);
  return instance;
}

// A moved 10 cm within the V-area, bottom face (0) against the table's top (1), at yaw 0.5.
Task moveAWithinTheVArea() {
  TaskStep step;
  step.place = "A";
  step.on = "table";
  Relation against;
  against.type = RelationType::Against;
  against.a.face = 0;
  against.b.face = 1;
  step.relations.push_back(against);
  Pose in_table = Pose::Identity();
  in_table.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  in_table.translation() = Eigen::Vector3d(0.035, 0.0, 0.025);  // world (0.41, 0, 0)
  step.reference = in_table;
  Task task;
  task.name = "move A within the V-area";
  task.steps.push_back(step);
  return task;
}

bool planAndWait(PlanController& plans, const Scene& world, const Task& task) {
  QSignalSpy planned(&plans, &PlanController::planned);
  if (!plans.plan(world, task) || !planned.wait(kWaitMs)) return false;
  return planned.last().at(0).toBool();
}

TEST(OneWorld, AfterAnExecutionPerceptionAndTheNextPlanStartFromWhereItLeftThePart) {
  app();
  WorkcellController workcell;
  PlanController plans;
  PerceptionController perception;
  shareExecutedWorld(workcell, plans);
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  plans.setWorld(workcell.scene());
  const Pose start = workcell.scene().body("A").pose;
  QSignalSpy world_changed(&workcell, &WorkcellController::worldChanged);

  ASSERT_TRUE(planAndWait(plans, workcell.scene(), moveAWithinTheVArea()))
      << plans.plan().failure_reason;
  ASSERT_TRUE(plans.approve());
  QSignalSpy executed(&plans, &PlanController::executed);
  ASSERT_TRUE(plans.execute());
  ASSERT_TRUE(executed.wait(kWaitMs));
  ASSERT_EQ(executed.last().at(0).value<ExecutionReport>().status,
            ExecutionReport::Status::Completed);

  // The workcell's world is the executed one: A moved, the arm where the plan left it.
  ASSERT_EQ(world_changed.size(), 1);
  EXPECT_TRUE(workcell.isModified());
  const Pose moved = workcell.scene().body("A").pose;
  EXPECT_LT((moved.translation() - Eigen::Vector3d(0.41, 0.0, 0.0)).norm(), 1e-3);
  EXPECT_GT((moved.translation() - start.translation()).norm(), 0.05);
  ASSERT_EQ(static_cast<int>(plans.world()->state.q.size()), workcell.configuration().size());
  for (int k = 0; k < workcell.configuration().size(); ++k) {
    EXPECT_DOUBLE_EQ(workcell.configuration()[k], plans.world()->state.q[static_cast<size_t>(k)]);
  }

  // Perception sees A where it now is.
  ASSERT_TRUE(perception.acquire(workcell.scene()));
  ASSERT_TRUE(perception.locate(workcell.scene(), "A"))
      << perception.notFoundReason().toStdString();
  EXPECT_LT((perception.locatedPose().translation() - moved.translation()).norm(), 0.005);

  // The next plan (Figure 1's assembly) locates A there and starts from the executed state.
  const Task figure1 = loadTask(test::modelPath("tasks/figure1.task.json"));
  ASSERT_TRUE(planAndWait(plans, workcell.scene(), figure1)) << plans.plan().failure_reason;
  const Plan& again = plans.plan();
  ASSERT_FALSE(again.task_steps.empty());
  EXPECT_LT((again.task_steps[0].located_pose.translation() - moved.translation()).norm(), 0.005);
  EXPECT_FALSE(plans.isStale()) << "planned in the executed world, the plan is not stale";
  ASSERT_TRUE(plans.approve());
  EXPECT_TRUE(plans.canExecute()) << plans.executeBlocker().toStdString();

  // A later load of the scene file is the file's world again.
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  EXPECT_FALSE(workcell.isModified());
  EXPECT_TRUE(workcell.scene().body("A").pose.isApprox(start, 1e-12));
}

TEST(OneWorld, AWorldOfOtherBodiesIsNotTaken) {
  app();
  WorkcellController workcell;
  QSignalSpy errors(&workcell, &WorkcellController::errorOccurred);
  Scene other = loadScene(test::modelPath("scenes/figure1.scene.json"));
  EXPECT_FALSE(workcell.adoptWorld(other)) << "no scene loaded";
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  other.removeBody("clutter_1");
  EXPECT_FALSE(workcell.adoptWorld(other));
  EXPECT_FALSE(workcell.isModified());
  ASSERT_EQ(errors.size(), 2);
  EXPECT_TRUE(errors.last().at(0).toString().contains("not the loaded scene's"));
}

}  // namespace
}  // namespace handey
