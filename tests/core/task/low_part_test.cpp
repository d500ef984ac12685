// Low parts lying flat are picked with the finger tips kFingertipClearance above the table,
// the grasping point raised and the finger pad cut at the part's edge: the smallest the bundled
// gripper picks is 17.5 mm high (its grip depth, 15 mm, plus the clearance and what keeps
// kMinPadContact of the pad on the faces).

#include <gtest/gtest.h>

#include "core/collision/collision_world.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_validator.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The regrasp workcell with block_1 replaced by a 40 x 50 mm box `height` high, lying flat.
Scene withLowBox(double height) {
  Scene scene = loadScene(test::modelPath("scenes/regrasp.scene.json"));
  scene.removeBody("block_1");
  test::addBox(scene, "block_1", BodyRole::Part, {0.04, 0.05, height},
               test::translation(0.45, -0.1, height / 2));
  return scene;
}

Task onTray(double height) {
  const std::string h = std::to_string(height / 2);
  return parseTask(R"({"format": "handey-task/1", "steps": [{"place": "block_1", "on": "tray",
    "relations": [
    {"type": "against", "a": {"point": [0, 0, -)" +
                       h + R"(], "normal": [0, 0, -1]},
                        "b": {"point": [0, 0, 0.005], "normal": [0, 0, 1]}},
    {"type": "parallel", "a": {"point": [0.02, 0, 0], "normal": [1, 0, 0]},
                         "b": {"point": [0.1, 0, 0], "normal": [1, 0, 0]}, "sense": "same"}],
    "reference": {"xyz": [0.0, 0.0, 0.03], "rpy": [0, 0, 0]}}]})",
                   "low.task.json");
}

// The lowest point of the gripper's boxes at q (world z).
double lowestGripperPoint(const CollisionWorld& world, const Eigen::VectorXd& q, double opening) {
  const Pose g = world.arm().toolPose(q) * world.gripper().mountPose();
  double lowest = 1e9;
  for (const GripperBox& box : world.gripper().boxes(opening)) {
    const Pose b = g * box.pose;
    lowest = std::min(
        lowest, b.translation().z() - b.linear().row(2).cwiseAbs().dot(0.5 * box.size.transpose()));
  }
  return lowest;
}

TEST(LowPart, TheSmallestPickableBoxIsPickedWithTheFingertipsClearOfTheTable) {
  const double height = 0.018;
  const Scene scene = withLowBox(height);
  const Task task = onTray(height);
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  EXPECT_EQ(plan.task_steps[0].regrasps, 0);
  EXPECT_TRUE(validatePlan(scene, task, plan).ok);
  // At the close on the part, the finger tips are at least the clearance above the table
  // (z = 0) and less than 6 mm (a grasp as deep as a low part allows).
  const CollisionWorld world = makeCollisionWorld(scene);
  for (size_t k = 1; k < plan.ops.size(); ++k) {
    if (plan.ops[k].kind != PlanOp::Kind::Close) continue;
    const PlanOp& approach = plan.ops[k - 1];
    ASSERT_EQ(approach.kind, PlanOp::Kind::Move);
    const double tips = lowestGripperPoint(world, approach.path.back(), approach.opening);
    EXPECT_GE(tips, kFingertipClearance - 1e-6);
    EXPECT_LT(tips, 0.006);
    break;
  }
}

TEST(LowPart, TheGraspPlannerRaisesTheGraspOfALowPartAndNotOfATallOne) {
  for (const double height : {0.018, 0.025, 0.045}) {
    const Scene scene = withLowBox(height);
    GraspRequest request;
    request.part = scene.body("block_1").geometry;
    request.part_pose = scene.body("block_1").pose;
    request.gripper = scene.gripper;
    request.floor_z = 0.0;
    request.obstacles.push_back(
        {"table", scene.body("table").geometry, scene.body("table").pose, false});
    const GraspReport report = planGrasps(request);
    int shallow_valid = 0, valid = 0;
    for (const Grasp& g : report.grasps) {
      if (!g.valid) continue;
      ++valid;
      if (g.shallow) {
        ++shallow_valid;
        EXPECT_GE(g.pad_hi - g.pad_lo, kMinPadContact - 1e-9);
      }
    }
    EXPECT_GT(valid, 0) << height;
    if (height < 0.026) {
      EXPECT_GT(shallow_valid, 0) << height;  // only the raised grasps reach down that far
    } else {
      EXPECT_EQ(shallow_valid, 0) << height;  // a tall part needs none
    }
  }
  // Below the smallest pickable height no grasp of the box lying flat keeps the clearance.
  const Scene scene = withLowBox(0.016);
  GraspRequest request;
  request.part = scene.body("block_1").geometry;
  request.part_pose = scene.body("block_1").pose;
  request.gripper = scene.gripper;
  request.floor_z = 0.0;
  request.obstacles.push_back(
      {"table", scene.body("table").geometry, scene.body("table").pose, false});
  EXPECT_EQ(planGrasps(request).valid_count, 0);
}

}  // namespace
}  // namespace handey
