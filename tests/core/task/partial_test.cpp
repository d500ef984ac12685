// The partially automatic mode: the alignment's axes coincide within 0.1
// degrees and the lines within 0.1 mm; the approach request ends at the chosen grasp's approach
// pose; to-goal ends with A at its goal within 0.5 mm; the put-down leaves the block on the
// regrasp area's table at the placement. Every plan passes the validator (validatePartialPlan,
// and validatePlan itself for to-goal with release) and executes on SimulatedRobot once
// approved. Bad input is an InputError naming the field; an infeasible request a failed plan.

#include "core/task/partial.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <memory>

#include "core/common/error.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/planning/placements.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/plan_validator.hpp"
#include "core/world/scene_file.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::VectorXd lastQ(const Plan& plan) {
  for (auto it = plan.ops.rbegin(); it != plan.ops.rend(); ++it) {
    if (it->kind == PlanOp::Kind::Move) return it->path.back();
  }
  return {};
}

// Validates and executes the plan on a simulated robot of the same world, approved.
std::unique_ptr<SimulatedRobot> executed(const Scene& scene, const Plan& plan,
                                         const Task* task = nullptr) {
  const ValidationReport v = validatePartialPlan(scene, plan, task);
  EXPECT_TRUE(v.ok) << testing::PrintToString(v.problems);
  Scene world = scene;
  auto robot = std::make_unique<SimulatedRobot>(scene);
  const ExecutionReport r = execute(plan, approve(plan), world, *robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Completed) << r.reason;
  // A plan file round trip gives the same plan (the workstation saves and reloads them).
  const Plan reloaded = parsePlan(planToJson(plan), "partial.plan.json");
  EXPECT_EQ(planDigest(reloaded), planDigest(plan));
  return robot;
}

// The scene with A in the gripper, as the hand-made Figure-1 plan grasps it.
struct Holding {
  Scene scene;
  Task task;
  Pose goal;
};
Holding holdingA() {
  const test::HandPlan hand = test::makeFigure1HandPlan();
  EXPECT_TRUE(hand.ok) << hand.why;
  Holding h{hand.scene, hand.task, hand.goal};
  const ArmModelPtr arm = loadSceneArm(h.scene, false);
  for (std::size_t i = 1; i < hand.plan.ops.size(); ++i) {
    if (hand.plan.ops[i].kind != PlanOp::Kind::Close) continue;
    const Eigen::VectorXd q = hand.plan.ops[i - 1].path.back();
    h.scene.state.q.assign(q.data(), q.data() + q.size());
    h.scene.state.gripper_opening = hand.plan.ops[i].opening;
    h.scene.setToolPose(arm->toolPose(q));
    h.scene.affix("A");
    break;
  }
  EXPECT_TRUE(h.scene.held().has_value());
  return h;
}

TEST(PartialTest, AlignTheGrippersAxisWithTheNormalOfBsTopFace) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const Body& b = scene.body("B");
  int top = -1;
  for (std::size_t f = 0; f < b.geometry->faces().size(); ++f) {
    const Eigen::Vector3d n = b.pose.linear() * b.geometry->faces()[f].normal;
    if (n.z() > 0.999 &&
        (top < 0 || b.geometry->faces()[f].centroid.z() >
                        b.geometry->faces()[static_cast<std::size_t>(top)].centroid.z()))
      top = static_cast<int>(f);
  }
  ASSERT_GE(top, 0);
  const Gripper gripper(scene.gripper);
  AlignRequest request;
  // The gripper's approach axis through its grip point: a drill held in it points that way.
  request.tool_axis =
      Axis{gripper.gripPointInTool().translation(), gripper.gripPointInTool().linear().col(2)};
  request.part = "B";
  request.part_axis = faceAxis(scene, "B", top);
  request.standoff = 0.06;
  const Plan plan = planAlign(scene, request);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  ASSERT_EQ(plan.ops.size(), 1u);
  EXPECT_EQ(plan.ops[0].purpose, "align");
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const Pose tool = arm->toolPose(lastQ(plan));
  const Eigen::Vector3d p = tool * request.tool_axis.point;
  const Eigen::Vector3d d = tool.linear() * request.tool_axis.direction;
  const Eigen::Vector3d n = b.pose.linear() * request.part_axis.direction;
  const Eigen::Vector3d target = b.pose * request.part_axis.point + 0.06 * n;
  EXPECT_LT(std::acos(std::clamp(d.dot(-n), -1.0, 1.0)), 0.1 * kDeg) << "axes not parallel";
  EXPECT_LT((p - target).norm(), 1e-4) << "the lines do not coincide";
  // The rotation about the axis is the one nearest the start (or a 15-degree turn from it).
  const Pose start = arm->toolPose(sceneConfiguration(scene, *arm));
  bool on_turn = false;
  for (int k = -12; k <= 12 && !on_turn; ++k) {
    on_turn =
        rotationDistance(alignedToolPose(start, request.tool_axis, {target, -n}, k * 15 * kDeg),
                         tool) < 1e-6;
  }
  EXPECT_TRUE(on_turn);
  const auto robot = executed(scene, plan);
  EXPECT_LT((robot->currentJoints() - lastQ(plan)).norm(), 1e-12);

  // The same along an edge's line, tool pointing the same way.
  AlignRequest along = request;
  along.part_axis = edgeAxis(scene, "B", 0);
  along.facing = false;
  along.standoff = 0.0;
  const Plan edge = planAlign(scene, along);
  if (edge.status == Plan::Status::Ok) {
    const Pose t = arm->toolPose(lastQ(edge));
    const Eigen::Vector3d de = b.pose.linear() * along.part_axis.direction;
    EXPECT_LT(std::acos(std::clamp((t.linear() * along.tool_axis.direction).dot(de), -1.0, 1.0)),
              0.1 * kDeg);
  } else {
    EXPECT_FALSE(edge.failure_reason.empty());
  }

  // Bad input.
  test::expectError([&] { faceAxis(scene, "B", 99); }, scene.source, "face", "out of range");
  test::expectError([&] { edgeAxis(scene, "B", -1); }, scene.source, "edge", "out of range");
  test::expectError([&] { faceAxis(scene, "nope", 0); }, scene.source, "part", "'nope'");
  AlignRequest nan = request;
  nan.tool_axis.direction = Eigen::Vector3d(std::nan(""), 0, 1);
  test::expectError([&] { planAlign(scene, nan); }, "", "tool_axis", "finite");
  AlignRequest clutter = request;
  clutter.part = "clutter_1";
  test::expectError([&] { planAlign(scene, clutter); }, scene.source, "part", "clutter");
}

TEST(PartialTest, ApproachEndsAtTheChosenGraspsApproachPose) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const Task task = loadTask(test::modelPath("tasks/figure1.task.json"));
  const GraspReport grasps = partialGrasps(scene, "A", &task);
  ASSERT_GT(grasps.valid_count, 0);
  const ArmModelPtr arm = loadSceneArm(scene, false);
  int planned = 0;
  for (int g = 0; g < std::min(grasps.valid_count, 3); ++g) {
    const Plan plan = planApproachToGrasp(scene, "A", g, &task);
    if (plan.status != Plan::Status::Ok) {
      EXPECT_FALSE(plan.failure_reason.empty());
      continue;
    }
    ++planned;
    const Pose expected = graspApproachToolPose(scene, grasps.grasps[static_cast<std::size_t>(g)],
                                                scene.body("A").pose, 0.05);
    const Pose reached = arm->toolPose(lastQ(plan));
    EXPECT_LT((reached.translation() - expected.translation()).norm(), 1e-6);
    EXPECT_LT(rotationDistance(reached, expected), 1e-6);
    EXPECT_EQ(plan.ops.front().kind, PlanOp::Kind::Open) << "opened for the grasp first";
    EXPECT_NEAR(plan.ops.back().opening,
                std::min(0.08, grasps.grasps[static_cast<std::size_t>(g)].width + 0.01), 1e-12);
    if (planned == 1) executed(scene, plan);
  }
  EXPECT_GT(planned, 0);
  // An invalid candidate is a failed plan with its rejection; out of range is bad input.
  if (grasps.valid_count < static_cast<int>(grasps.grasps.size())) {
    const Plan bad = planApproachToGrasp(scene, "A", grasps.valid_count, &task);
    EXPECT_EQ(bad.status, Plan::Status::Failed);
    EXPECT_NE(bad.failure_reason.find("not valid"), std::string::npos) << bad.failure_reason;
    EXPECT_FALSE(validatePartialPlan(scene, bad).ok);
  }
  test::expectError([&] { planApproachToGrasp(scene, "A", 10000); }, "", "grasp", "out of range");
  test::expectError([&] { planApproachToGrasp(scene, "table", 0); }, scene.source, "part",
                    "not a part");
}

TEST(PartialTest, ToGoalEndsWithTheHeldPartAtItsGoal) {
  const Holding h = holdingA();
  const ArmModelPtr arm = loadSceneArm(h.scene, false);
  // Kept in the gripper: the part at its goal, the plan ends holding it.
  const Plan keep = planToGoal(h.scene, h.task);
  ASSERT_EQ(keep.status, Plan::Status::Ok) << keep.failure_reason;
  EXPECT_EQ(keep.ops.back().purpose, "insert");
  const Pose a_end = arm->toolPose(lastQ(keep)) * h.scene.heldInTool();
  EXPECT_LT((a_end.translation() - h.goal.translation()).norm(), 5e-4);
  EXPECT_LT(rotationDistance(a_end, h.goal), 0.05 * kDeg);
  // The whole task's validator refuses it only for what a portion leaves undone.
  const ValidationReport full = validatePlan(h.scene, h.task, keep);
  EXPECT_FALSE(full.ok);
  const auto robot = executed(h.scene, keep, &h.task);
  EXPECT_EQ(robot->world().held(), std::optional<std::string>("A"));
  EXPECT_LT((robot->world().body("A").pose.translation() - h.goal.translation()).norm(), 5e-4);

  // Released: the plan passes the full validator too, A left at its goal.
  const Plan release = planToGoal(h.scene, h.task, 0, true);
  ASSERT_EQ(release.status, Plan::Status::Ok) << release.failure_reason;
  const ValidationReport v = validatePlan(h.scene, h.task, release);
  EXPECT_TRUE(v.ok) << testing::PrintToString(v.problems);
  const auto after = executed(h.scene, release, &h.task);
  EXPECT_FALSE(after->world().held().has_value());
  EXPECT_LT((after->world().body("A").pose.translation() - h.goal.translation()).norm(), 5e-4);

  // Nothing held is a failed plan; a step out of range is bad input.
  const Scene empty = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const Plan none = planToGoal(empty, h.task);
  EXPECT_EQ(none.status, Plan::Status::Failed);
  EXPECT_NE(none.failure_reason.find("no part is held"), std::string::npos);
  test::expectError([&] { planToGoal(h.scene, h.task, 5); }, h.task.source, "step", "out of range");
}

TEST(PartialTest, PutDownLeavesThePartOnTheRegraspAreasTableAtThePlacement) {
  Scene scene = loadScene(test::modelPath("scenes/regrasp.scene.json"));
  const GraspReport grasps = partialGrasps(scene, "block_1");
  ASSERT_GT(grasps.valid_count, 0);
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const IkSolverPtr ik = IkSolver::create(arm);
  // Block 1 in the gripper, taken with the first grasp that has IK.
  bool holding = false;
  for (int g = 0; g < grasps.valid_count && !holding; ++g) {
    const Grasp& grasp = grasps.grasps[static_cast<std::size_t>(g)];
    const Pose tool = graspApproachToolPose(scene, grasp, scene.body("block_1").pose, 0.0);
    Eigen::VectorXd q;
    if (!test::hand_plan::nearestIk(*ik, tool, sceneConfiguration(scene, *arm), q)) continue;
    scene.state.q.assign(q.data(), q.data() + q.size());
    scene.state.gripper_opening = grasp.width;
    scene.setToolPose(arm->toolPose(q));
    scene.affix("block_1");
    holding = true;
  }
  ASSERT_TRUE(holding);
  const std::vector<Placement> placements =
      computePlacements(*scene.body("block_1").geometry, "block_1");
  // The placement on the face that is down now (the grasp from above stays above).
  const Eigen::Vector3d down =
      scene.body("block_1").pose.linear().transpose() * Eigen::Vector3d(0, 0, -1);
  int chosen = -1;
  for (const Placement& p : placements) {
    if (p.stable && p.normal.dot(down) > 0.999) chosen = p.index;
  }
  ASSERT_GE(chosen, 0);
  const Placement& placement = placements[static_cast<std::size_t>(chosen)];
  const Plan plan = planPutDown(scene, chosen);
  std::string rejected;
  for (const Rejection& r : plan.rejected) rejected += r.candidate + ": " + r.reason + "\n";
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason << "\n" << rejected;
  const auto robot = executed(scene, plan);
  EXPECT_FALSE(robot->world().held().has_value());
  const Pose left = robot->world().body("block_1").pose;
  // On the table (its lowest corner at the table top), inside the regrasp area, resting on
  // the placement's face.
  double lowest = 1e9;
  for (const Eigen::Vector3d& v : scene.body("block_1").geometry->vertices()) {
    const Eigen::Vector3d w = left * v;
    lowest = std::min(lowest, w.z());
    EXPECT_TRUE(scene.regrasp_area.contains(w + Eigen::Vector3d(0, 0, 1e-7))) << w.transpose();
  }
  EXPECT_NEAR(lowest, 0.0, 1e-6);
  EXPECT_NEAR((left.linear() * placement.normal).z(), -1.0, 1e-9);
  bool at_placement = false;
  for (int k = 0; k < 36 && !at_placement; ++k) {
    const Pose expected = placementPose(placement, k * 10 * kDeg, regraspSpot(scene.regrasp_area));
    at_placement = (expected.translation() - left.translation()).norm() < 5e-4 &&
                   rotationDistance(expected, left) < 0.05 * kDeg;
  }
  EXPECT_TRUE(at_placement);
  // A given phi that fits; bad indices and NaN.
  const Plan turned = planPutDown(scene, chosen, 0.0);
  EXPECT_TRUE(turned.status == Plan::Status::Ok || !turned.failure_reason.empty());
  test::expectError([&] { planPutDown(scene, 99); }, "", "placement", "out of range");
  test::expectError([&] { planPutDown(scene, 0, std::nan("")); }, "", "phi", "finite");
  const Plan unstable = planPutDown(scene, static_cast<int>(placements.size()) - 1);
  if (!placements.back().stable) {
    EXPECT_EQ(unstable.status, Plan::Status::Failed);
    EXPECT_NE(unstable.failure_reason.find("not stable"), std::string::npos);
  }
}

TEST(PartialTest, CliWritesAPlanTheValidatorAccepts) {
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  const std::string out = test::tempDir() + "/align.plan.json";
  const test::CliResult r = test::runCli("partial --scene '" + scene +
                                         "' --align --tool-axis 0,0,0.095,0,0,1 --part B --face 0"
                                         " --standoff 0.08 --out '" +
                                         out + "'");
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;
  EXPECT_NE(r.out.find("handey-plan/1"), std::string::npos);
  if (r.exit_code == 0) {
    const Plan plan = loadPlan(out);
    EXPECT_TRUE(validatePartialPlan(loadScene(scene), plan).ok);
  }
  EXPECT_EQ(test::runCli("partial --scene '" + scene +
                         "' --align --tool-axis 0,0,1 --part B"
                         " --face 0")
                .exit_code,
            2);
  EXPECT_EQ(test::runCli("partial --scene '" + scene + "' --approach A --grasp 9999").exit_code, 2);
}

TEST(PartialTest, CliApproachesAmongWhatTheRangeFinderSawAndRecordsIt) {
  // The approach to A's first grasp: planned against the boxes of the clutter the range finder
  // sees, recorded in the plan, which the validator then checks the move against.
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  const std::string out = test::tempDir() + "/approach.plan.json";
  const test::CliResult r =
      test::runCli("partial --scene '" + scene + "' --approach A --grasp 0 --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Plan plan = loadPlan(out);
  ASSERT_TRUE(plan.sensed.has_value());
  EXPECT_GT(plan.sensed->boxes.size(), 10u);
  EXPECT_TRUE(validatePartialPlan(loadScene(scene), plan).ok);
}

}  // namespace
}  // namespace handey
