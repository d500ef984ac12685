// A task that cannot be planned fails with the first real cause, in its own words and stage:
// a goal out of the arm's reach, a goal the assembly blocks, a part too wide for the gripper, a
// part outside the V-area, a regrasp area too small for the part.

#include <gtest/gtest.h>

#include "core/task/interpreter.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }
Scene regraspCell() { return loadScene(test::modelPath("scenes/regrasp.scene.json")); }
Task taskFile(const std::string& name) { return loadTask(test::modelPath("tasks/" + name)); }

void expectFailure(const Plan& plan, const std::string& stage, const std::string& words) {
  ASSERT_EQ(plan.status, Plan::Status::Failed);
  EXPECT_EQ(plan.failed_stage, stage) << plan.failure_reason;
  EXPECT_NE(plan.failure_reason.find(words), std::string::npos) << plan.failure_reason;
}

// block_1 on the tray, upright, halfway along it.
const char* const kOnTray = R"({"format": "handey-task/1", "steps": [{"place": "block_1",
  "on": "tray", "relations": [
  {"type": "against", "a": {"point": [0, 0, -0.0225], "normal": [0, 0, -1]},
                      "b": {"point": [0, 0, 0.005], "normal": [0, 0, 1]}},
  {"type": "parallel", "a": {"point": [0.02, 0, 0], "normal": [1, 0, 0]},
                       "b": {"point": [0.1, 0, 0], "normal": [1, 0, 0]}, "sense": "same"}],
  "reference": {"xyz": [0.0, 0.0, 0.0275], "rpy": [0, 0, 0]}}]})";

TEST(Diagnosis, AGoalOutOfReachSaysByHowMuch) {
  Scene scene = figure1();
  Pose far = scene.body("B").pose;
  far.translation().x() = 1.6;  // B on a shelf beyond the arm
  scene.setPose("B", far);
  const Plan plan = planTask(scene, taskFile("figure1.task.json"));
  expectFailure(plan, "goal", "no IK for any grasp at the goal: out of reach by");
  EXPECT_EQ(plan.failure_reason.find("blocks"), std::string::npos);
}

TEST(Diagnosis, AGoalTheAssemblyBlocksSaysSo) {
  // The place on the tray walled in 1 mm round block_1 and 8 cm high: no finger fits.
  Scene scene = regraspCell();
  const Eigen::Vector3d c(0.3, 0.22, 0.01);  // the tray's top, where block_1 goes
  const double gap = 0.001, h = 0.08;
  test::addBox(scene, "wall_n", BodyRole::Obstacle, {0.1, 0.01, h},
               test::translation(c.x(), c.y() + 0.025 + gap + 0.005, c.z() + h / 2));
  test::addBox(scene, "wall_s", BodyRole::Obstacle, {0.1, 0.01, h},
               test::translation(c.x(), c.y() - 0.025 - gap - 0.005, c.z() + h / 2));
  test::addBox(scene, "wall_e", BodyRole::Obstacle, {0.01, 0.04, h},
               test::translation(c.x() + 0.02 + gap + 0.005, c.y(), c.z() + h / 2));
  test::addBox(scene, "wall_w", BodyRole::Obstacle, {0.01, 0.04, h},
               test::translation(c.x() - 0.02 - gap - 0.005, c.y(), c.z() + h / 2));
  const Plan plan = planTask(scene, parseTask(kOnTray, "t.task.json"));
  expectFailure(plan, "grasp", "the assembly blocks all");
  EXPECT_NE(plan.failure_reason.find("wall_"), std::string::npos) << plan.failure_reason;
}

TEST(Diagnosis, APartTooWideForTheGripperSaysSo) {
  // A 90 mm cube: every pair of opposite faces farther apart than the 80 mm the gripper opens.
  Scene scene = regraspCell();
  scene.removeBody("block_1");
  test::addBox(scene, "block_1", BodyRole::Part, {0.09, 0.09, 0.09},
               test::translation(0.5, -0.1, 0.045));
  const char* const task = R"({"format": "handey-task/1", "steps": [{"place": "block_1",
    "on": "tray", "relations": [
    {"type": "against", "a": {"point": [0, 0, -0.045], "normal": [0, 0, -1]},
                        "b": {"point": [0, 0, 0.005], "normal": [0, 0, 1]}}],
    "reference": {"xyz": [0.0, 0.0, 0.05], "rpy": [0, 0, 0]}}]})";
  const Plan plan = planTask(scene, parseTask(task, "t.task.json"));
  expectFailure(plan, "grasp", "too wide for the gripper");
  EXPECT_NE(plan.failure_reason.find("90"), std::string::npos) << plan.failure_reason;
}

TEST(Diagnosis, APartOutsideTheVAreaSaysSo) {
  Scene scene = regraspCell();
  scene.setPose("block_1", test::translation(0.25, -0.1, 0.0225));  // the V-area starts at 0.38
  const Plan plan = planTask(scene, parseTask(kOnTray, "t.task.json"));
  expectFailure(plan, "locate", "outside the V-area");
}

TEST(Diagnosis, ARegraspAreaTooSmallSaysSo) {
  // block_1 into fixture_1 needs a regrasp; the regrasp area is 3 cm square.
  Scene scene = regraspCell();
  scene.regrasp_area.min = Eigen::Vector3d(0.3, -0.45, 0.0);
  scene.regrasp_area.max = Eigen::Vector3d(0.33, -0.42, 0.06);
  const Plan plan = planTask(scene, taskFile("regrasp_block_1.task.json"));
  expectFailure(plan, "regrasp", "the regrasp area is too small for block_1");
}

}  // namespace
}  // namespace handey
