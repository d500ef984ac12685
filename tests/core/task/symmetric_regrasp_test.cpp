// A symmetric part takes whichever of its symmetric goal poses turns it least (no flip to reach
// a pose it can already take), and regrasp sequences are carried out in turn: what fails is
// left out and the next one tried, and a failure names every sequence tried.

#include <gtest/gtest.h>

#include "core/collision/collision_world.hpp"
#include "core/planning/regrasp_planner.hpp"
#include "core/robot/ik.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/generated_task.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene regraspCell() { return loadScene(test::modelPath("scenes/regrasp.scene.json")); }

Task taskFromJson(const std::string& text) { return parseTask(text, "t.task.json"); }

// block_1 (a 40 x 50 x 45 mm box) on the tray, its top face against the tray: as stated, the
// box upside down; the same solid as the box the right way up.
const char* const kUpsideDown = R"({"format": "handey-task/1", "steps": [{"place": "block_1",
  "on": "tray", "relations": [
  {"type": "against", "a": {"point": [0, 0, 0.0225], "normal": [0, 0, 1]},
                      "b": {"point": [0, 0, 0.005], "normal": [0, 0, 1]}},
  {"type": "parallel", "a": {"point": [0.02, 0, 0], "normal": [1, 0, 0]},
                       "b": {"point": [0.1, 0, 0], "normal": [1, 0, 0]}, "sense": "same"}],
  "reference": {"xyz": [0.0, 0.0, 0.0275], "rpy": [3.141592653589793, 0, 0]}}]})";

TEST(SymmetricPart, AnUpsideDownGoalOfABoxIsReachedTheRightWayUpWithoutARegrasp) {
  const Scene scene = regraspCell();
  const Task task = taskFromJson(kUpsideDown);
  const SolveReport solved = solveStep(scene, task, 0);
  ASSERT_NE(solved.status, SolveReport::Status::Inconsistent);
  // As solved, the box's z axis points down: a flip away from how it lies.
  ASSERT_LT(solved.pose_world.linear()(2, 2), -0.99);
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  ASSERT_EQ(plan.task_steps.size(), 1u);
  EXPECT_EQ(plan.task_steps[0].regrasps, 0);
  // The goal taken is the box the right way up, where the solved pose puts the same solid.
  const Pose& goal = plan.task_steps[0].final_pose;
  EXPECT_GT(goal.linear()(2, 2), 0.99);
  EXPECT_LT((goal.translation() - solved.pose_world.translation()).norm(), 1e-6);
  // The carried box never turns over on the way.
  for (const PlanOp& op : plan.ops) {
    if (op.kind != PlanOp::Kind::Move || op.part.empty()) continue;
    const CollisionWorld world = makeCollisionWorld(scene);
    for (const Eigen::VectorXd& w : op.path) {
      const Pose part = world.arm().toolPose(w) * op.held_in_tool;
      EXPECT_GT(part.linear()(2, 2), 0.5) << op.purpose;
    }
  }
  // Validation accepts it as the relations' goal (the solid is where they put it).
  const ValidationReport r = validatePlan(scene, task, plan);
  EXPECT_TRUE(r.ok) << (r.problems.empty() ? "" : r.problems.front());
}

TEST(RegraspSequences, WhatFailsIsLeftOutAndTheNextSequenceIsCarriedOut) {
  // In this layout the first sequences the regrasp search finds pick block_1 up by hand states
  // whose approach has no continuous IK; the interpreter goes on to one that works.
  const Scene scene = loadScene(test::modelPath("bench/regrasp_02.scene.json"));
  const Task task = loadTask(test::modelPath("tasks/regrasp_block_1.task.json"));
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  EXPECT_GE(plan.task_steps[0].regrasps, 1);
  int tried = 0;
  for (const Rejection& r : plan.rejected) {
    if (r.stage == "regrasp" && r.candidate.rfind("sequence ", 0) == 0) {
      ++tried;
      EXPECT_NE(r.candidate.find("grasp "), std::string::npos) << r.candidate;
      EXPECT_FALSE(r.reason.empty());
    }
  }
  EXPECT_GE(tried, 1);
  EXPECT_TRUE(validatePlan(scene, task, plan).ok);
}

TEST(RegraspSequences, WhenNoneCanBeCarriedOutTheFailureNamesEachAndWhy) {
  // The regrasp area moved into the V-area, on a box only the range finder sees: the graph
  // (the workcell's, without what was seen) offers put-downs there, and each one hits it.
  Scene scene = regraspCell();
  scene.regrasp_area.min = Eigen::Vector3d(0.56, 0.06, 0.0);
  scene.regrasp_area.max = Eigen::Vector3d(0.66, 0.2, 0.06);
  test::addBox(scene, "hidden_stand", BodyRole::Clutter, {0.05, 0.05, 0.03},
               test::translation(0.61, 0.13, 0.015));
  const Task task = loadTask(test::modelPath("tasks/regrasp_block_1.task.json"));
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Failed);
  EXPECT_EQ(plan.failed_stage, "regrasp");
  EXPECT_NE(plan.failure_reason.find("sequence 1 ("), std::string::npos) << plan.failure_reason;
  EXPECT_NE(plan.failure_reason.find("could be carried out"), std::string::npos)
      << plan.failure_reason;
  int tried = 0;
  bool put_down = false;
  for (const Rejection& r : plan.rejected) {
    if (r.stage != "regrasp" || r.candidate.rfind("sequence ", 0) != 0) continue;
    ++tried;
    put_down = put_down || r.reason.find("down in the regrasp area") != std::string::npos;
  }
  EXPECT_GE(tried, 2);
  EXPECT_TRUE(put_down);
}

// An L profile 29 mm high lying upside down, to stand upright flush with a wall's end (the
// generated task 85 of seed 4, the UR5's cell): every grasp that picks it up holds it near its
// top, and put down on its side that grasp is horizontal with the wrist too near the table.
// The graph of the grasps at the middles of their edges joins no start grasp to an assembly
// grasp; the denser graph, with the grasps moved along their edges, holds the part on its side
// higher, and the interpreter carries out a sequence of it.
TEST(RegraspSequences, WhenTheFirstGraphHasNoSequenceTheDenserOneIsSearched) {
  const std::optional<GeneratedTask> generated = test::generatedTask(4, 85);
  if (!generated) GTEST_SKIP() << "../shared/data/robots is absent: the UR5 cell needs it";
  const GeneratedTask& t = *generated;
  ASSERT_TRUE(t.hasCategory("start:lying") && t.hasCategory("regrasp")) << t.name;
  Scene scene = t.scene;
  for (const std::string& c : t.clutter) scene.removeBody(c);
  const SolveReport solved = solveStep(scene, t.task, 0);
  const CollisionWorld world = makeCollisionWorld(scene);
  const IkSolverPtr ik = IkSolver::create(world.armPtr());
  RegraspQuery query;
  query.start_pose = scene.body("A").pose;
  query.goal_pose = solved.pose_world;
  const RegraspGraphPtr plain = buildRegraspGraph(scene, "A", world, *ik);
  EXPECT_EQ(planRegrasp(*plain, world, *ik, query).status, RegraspPlan::Status::Impossible);
  RegraspOptions denser;
  denser.along_edge = true;
  const RegraspGraphPtr dense = buildRegraspGraph(scene, "A", world, *ik, denser);
  EXPECT_GT(dense->grasps().size(), plain->grasps().size());
  EXPECT_NE(dense->fingerprint(), plain->fingerprint());
  EXPECT_EQ(planRegrasp(*dense, world, *ik, query).status, RegraspPlan::Status::Found);

  InterpreterOptions options;
  options.seed = t.seed;
  const Plan plan = planTask(t.scene, t.task, options);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  EXPECT_GE(plan.task_steps[0].regrasps, 1);
  EXPECT_TRUE(validatePlan(t.scene, t.task, plan).ok);
}

}  // namespace
}  // namespace handey
