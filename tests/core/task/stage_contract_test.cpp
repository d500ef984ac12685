// The one stage contract, stage by stage in the Figure-1 cell: each stage answers with the
// shared status (Ok, NoSolution with its reason, Timeout, Cancelled), its timing in the one
// spelling (StageTiming), its rejections in the one shape; and each takes the caller's stop:
// a cancel token already raised or a deadline already passed ends it as Cancelled or Timeout,
// never as "no solution". The interpreter hands its stop to every stage it calls.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "core/cell/workcell.hpp"
#include "core/common/contract.hpp"
#include "core/perception/depth_map.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/planning/approach_planner.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/relations/relation_solver.hpp"
#include "core/robot/gripper.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/partial.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }
Task figure1Task() { return loadTask(test::modelPath("tasks/figure1.task.json")); }

// A stop the operator has already pressed, and one whose deadline has already passed.
struct Stops {
  std::atomic<bool> pressed{true};
  StopCondition cancelled() const { return StopCondition::after(0.0, &pressed); }
  static StopCondition late() { return StopCondition(StopCondition::Clock::now()); }
};

TEST(StageContract, TimingAddsToAPhaseAndKeepsTheOrderTheyRan) {
  StageTiming t;
  t.add("edges", 2.0);
  t.add("match", 1.0);
  t.add("edges", 0.5);
  ASSERT_EQ(t.phases_ms.size(), 2u);
  EXPECT_EQ(t.phases_ms[0].first, "edges");
  EXPECT_DOUBLE_EQ(t.phase("edges"), 2.5);
  EXPECT_DOUBLE_EQ(t.phase("match"), 1.0);
  EXPECT_DOUBLE_EQ(t.phase("verify"), 0.0);
  EXPECT_STREQ(toString(StageStatus::Timeout), "timeout");
  EXPECT_STREQ(toString(StageStatus::NoSolution), "no_solution");
}

TEST(StageContract, Relations) {
  const Scene scene = figure1();
  const Task task = figure1Task();
  const SolveReport ok = solveStep(scene, task, 0);
  EXPECT_EQ(ok.stage.status, StageStatus::Ok);
  EXPECT_GT(ok.stage.timing.total_ms, 0.0);

  SolveRequest request;
  request.part_a = scene.body("A").geometry.get();
  request.part_b = scene.body("B").geometry.get();
  request.relations = task.steps[0].relations;
  Stops stops;
  request.stop = stops.cancelled();
  EXPECT_EQ(solveRelations(request).stage.status, StageStatus::Cancelled);
  request.stop = Stops::late();
  EXPECT_EQ(solveRelations(request).stage.status, StageStatus::Timeout);
  // The first relation again with another gap: the two planes conflict, NoSolution, the
  // conflict as the reason.
  request.stop = StopCondition();
  Relation again = request.relations.front();
  again.offset += 0.01;
  request.relations.push_back(again);
  const SolveReport conflict = solveRelations(request);
  EXPECT_EQ(conflict.status, SolveReport::Status::Inconsistent);
  EXPECT_EQ(conflict.stage.status, StageStatus::NoSolution);
  EXPECT_EQ(conflict.stage.reason, conflict.conflict_reason);
}

TEST(StageContract, Locate) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  const DepthMap map =
      renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), RangeSimOptions{});
  LocateOptions options;
  options.use_region = true;
  options.region = {scene.v_area.min, scene.v_area.max};
  options.resting_on_support = true;
  const LocateReport found = model->localizer("A").locate(map, options);
  ASSERT_TRUE(found.found) << found.stage.reason;
  EXPECT_EQ(found.stage.status, StageStatus::Ok);
  ASSERT_EQ(found.stage.timing.phases_ms.size(), 3u);
  EXPECT_EQ(found.stage.timing.phases_ms[0].first, "edges");
  EXPECT_EQ(found.stage.timing.phases_ms[1].first, "match");
  EXPECT_EQ(found.stage.timing.phases_ms[2].first, "verify");
  EXPECT_GE(found.stage.timing.total_ms,
            found.stage.timing.phase("edges") + found.stage.timing.phase("verify"));

  Stops stops;
  options.stop = stops.cancelled();
  const LocateReport cancelled = model->localizer("A").locate(map, options);
  EXPECT_FALSE(cancelled.found);
  EXPECT_EQ(cancelled.stage.status, StageStatus::Cancelled);
  options.stop = Stops::late();
  EXPECT_EQ(model->localizer("A").locate(map, options).stage.status, StageStatus::Timeout);
}

TEST(StageContract, GraspsAndTheirRejections) {
  const Scene scene = figure1();
  GraspRequest request;
  request.part = scene.body("A").geometry;
  request.part_name = "A";
  request.part_pose = scene.body("A").pose;
  request.gripper = scene.gripper;
  for (const Body& b : scene.bodies()) {
    if (b.name == "A" || b.role == BodyRole::Clutter || !b.geometry) continue;
    request.obstacles.push_back({b.name, b.geometry, b.pose, false});
  }
  const GraspReport report = planGrasps(request);
  ASSERT_GT(report.valid_count, 0);
  EXPECT_EQ(report.stage.status, StageStatus::Ok);
  // Every rejected candidate, and only those, in the shared shape.
  const int rejected = static_cast<int>(report.grasps.size()) - report.valid_count;
  ASSERT_GT(rejected, 0) << "the table rules some grasps out";
  EXPECT_EQ(static_cast<int>(report.stage.rejections.size()), rejected);
  for (const Rejection& r : report.stage.rejections) {
    EXPECT_EQ(r.stage, "grasp");
    EXPECT_FALSE(r.candidate.empty());
    EXPECT_FALSE(r.reason.empty());
  }

  Stops stops;
  request.stop = stops.cancelled();
  const GraspReport cancelled = planGrasps(request);
  EXPECT_EQ(cancelled.stage.status, StageStatus::Cancelled);
  EXPECT_EQ(cancelled.valid_count, 0);
  // A gripper that opens less than any width of A: valid input, no grasp.
  request.stop = StopCondition();
  request.gripper.opening_max = 0.002;
  request.gripper.opening_min = 0.0;
  const GraspReport none = planGrasps(request);
  EXPECT_EQ(none.valid_count, 0);
  EXPECT_EQ(none.stage.status, StageStatus::NoSolution);
  EXPECT_FALSE(none.stage.reason.empty());
}

TEST(StageContract, Approach) {
  const Scene scene = figure1();
  ApproachRequest request;
  request.gripper = scene.gripper;
  request.grasp = Pose(Eigen::Translation3d(0.5, 0.0, 0.3));
  const ApproachReport free = planApproach(request);
  ASSERT_TRUE(free.ok) << free.stage.reason;
  EXPECT_EQ(free.stage.status, StageStatus::Ok);
  Stops stops;
  request.stop = stops.cancelled();
  const ApproachReport cancelled = planApproach(request);
  EXPECT_FALSE(cancelled.ok);
  EXPECT_EQ(cancelled.stage.status, StageStatus::Cancelled);
  // A depth point where the left finger will be: NoSolution, with why.
  request.stop = StopCondition();
  const Gripper gripper(request.gripper);
  request.points = {(request.grasp * gripper.gripPoint().inverse() *
                     gripper.boxPose(Gripper::kFingerLeft, gripper.clampOpening(request.opening)))
                        .translation()};
  const ApproachReport blocked = planApproach(request);
  EXPECT_FALSE(blocked.ok);
  EXPECT_EQ(blocked.stage.status, StageStatus::NoSolution);
  EXPECT_FALSE(blocked.stage.reason.empty());
}

TEST(StageContract, Motion) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  MotionRequest request;
  request.start = Eigen::Map<const Eigen::VectorXd>(
      scene.robot.home.data(), static_cast<Eigen::Index>(scene.robot.home.size()));
  request.goal = request.start;
  request.goal[0] += 0.4;
  const PlannedMotion ok = planMotion(model->collision(), request);
  ASSERT_TRUE(ok.result.solved()) << ok.result.stage.reason;
  EXPECT_EQ(ok.result.stage.status, StageStatus::Ok);
  EXPECT_GT(ok.result.stage.timing.total_ms, 0.0);

  Stops stops;
  request.stop = stops.cancelled();
  const PlannedMotion cancelled = planMotion(model->collision(), request);
  EXPECT_EQ(cancelled.result.status, MotionStatus::NoPath);
  EXPECT_EQ(cancelled.result.stage.status, StageStatus::Cancelled);
  request.stop = Stops::late();
  EXPECT_EQ(planMotion(model->collision(), request).result.stage.status, StageStatus::Timeout);
}

TEST(StageContract, ValidatorAndInterpreter) {
  const Scene scene = figure1();
  const Task task = figure1Task();
  const WorkcellPtr model = Workcell::build(scene);
  const Plan plan = planTask(model, task);
  ASSERT_EQ(plan.outcome(), StageStatus::Ok) << plan.failure_reason;
  const ValidationReport valid = validatePlan(model, task, plan);
  EXPECT_TRUE(valid.ok);
  EXPECT_EQ(valid.stage.status, StageStatus::Ok);
  EXPECT_GT(valid.stage.timing.total_ms, 0.0);

  // A stopped check is unfinished, never valid.
  ValidationOptions options;
  Stops stops;
  options.stop = stops.cancelled();
  const ValidationReport cancelled = validatePlan(model, task, plan, options);
  EXPECT_FALSE(cancelled.ok);
  EXPECT_EQ(cancelled.stage.status, StageStatus::Cancelled);
  options.stop = Stops::late();
  EXPECT_EQ(validatePlan(model, task, plan, options).stage.status, StageStatus::Timeout);
  // A plan with a waypoint far outside the joint limits: NoSolution, the first problem as
  // the reason.
  Plan broken = plan;
  for (PlanOp& op : broken.ops) {
    if (op.kind != PlanOp::Kind::Move || op.path.size() < 3) continue;
    op.path[1][0] += 100.0;
    break;
  }
  const ValidationReport problems = validatePlan(model, task, broken);
  EXPECT_FALSE(problems.ok);
  EXPECT_EQ(problems.stage.status, StageStatus::NoSolution);
  EXPECT_EQ(problems.stage.reason, problems.problems.front());

  // The interpreter stopped by the caller's own token, raised while the grasps are planned:
  // the stage running then ends (the stop reaches inside it) and the plan says so.
  std::atomic<bool> token{false};
  InterpreterOptions interpreter;
  interpreter.stop = StopCondition::after(0.0, &token);
  interpreter.progress = [&](const std::string& stage, int) {
    if (stage == "grasps") token = true;
  };
  const Plan stopped = planTask(model, task, interpreter);
  EXPECT_EQ(stopped.outcome(), StageStatus::Cancelled) << stopped.failure_reason;
  EXPECT_EQ(stopped.failed_stage, "cancelled");
  // A deadline the caller set: Timeout.
  interpreter.progress = nullptr;
  interpreter.stop = Stops::late();
  EXPECT_EQ(planTask(model, task, interpreter).outcome(), StageStatus::Timeout);
}

TEST(StageContract, PartialRequests) {
  const Scene scene = figure1();
  const Task task = figure1Task();
  const GraspReport grasps = partialGrasps(scene, "A", &task);
  ASSERT_GT(grasps.valid_count, 0);
  PartialOptions options;
  int planned = -1;
  for (int g = 0; g < grasps.valid_count && planned < 0; ++g) {
    if (planApproachToGrasp(scene, "A", g, &task, -1, options).status == Plan::Status::Ok)
      planned = g;
  }
  ASSERT_GE(planned, 0);
  Stops stops;
  options.stop = stops.cancelled();
  const Plan cancelled = planApproachToGrasp(scene, "A", planned, &task, -1, options);
  EXPECT_EQ(cancelled.status, Plan::Status::Failed);
  EXPECT_EQ(cancelled.outcome(), StageStatus::Cancelled) << cancelled.failure_reason;
  options.stop = Stops::late();
  EXPECT_EQ(planApproachToGrasp(scene, "A", planned, &task, -1, options).outcome(),
            StageStatus::Timeout);
}

}  // namespace
}  // namespace handey
