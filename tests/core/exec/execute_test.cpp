// Simulated execution of the hand-made Figure-1 plan: only approved, only in the world it was
// made in; the world model and the simulated world both end with A at its final pose.

#include "core/exec/execute.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <memory>

#include "core/exec/simulated_robot.hpp"
#include "core/robot/scene_arm.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::HandPlan;

class ExecuteTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { hand_ = std::make_unique<HandPlan>(test::makeFigure1HandPlan()); }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override { ASSERT_TRUE(hand_->ok) << hand_->why; }

  static double distance(const Pose& a, const Pose& b) {
    return (a.translation() - b.translation()).norm();
  }
  static Eigen::VectorXd home() {
    const ArmModelPtr arm = loadSceneArm(hand_->scene, false);
    return sceneConfiguration(hand_->scene, *arm);
  }

  static std::unique_ptr<HandPlan> hand_;
};

std::unique_ptr<HandPlan> ExecuteTest::hand_;

TEST_F(ExecuteTest, AnApprovedPlanRunsAndAEndsAtItsFinalPose) {
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  int calls = 0;
  ExecuteOptions options;
  options.progress = [&](int index, int count, const PlanOp&) {
    EXPECT_EQ(index, calls);
    EXPECT_EQ(count, static_cast<int>(hand_->plan.ops.size()));
    ++calls;
  };
  const ExecutionReport r = execute(hand_->plan, approve(hand_->plan), world, robot, options);
  ASSERT_EQ(r.status, ExecutionReport::Status::Completed) << r.reason;
  EXPECT_TRUE(r.reason.empty());
  EXPECT_EQ(r.ops_executed, static_cast<int>(hand_->plan.ops.size()));
  EXPECT_EQ(calls, r.ops_executed);
  EXPECT_EQ(r.depth_maps, 1);
  EXPECT_EQ(r.parts_moved, std::vector<std::string>{"A"});
  EXPECT_NEAR(r.time_s, hand_->plan.metrics.duration_s, 1e-9);
  EXPECT_GT(r.time_s, 0.0);
  EXPECT_EQ(r.driver, robot.name());

  // The operator's world model: A at its final place, released, the arm where the plan ended.
  EXPECT_FALSE(world.held());
  EXPECT_LT(distance(world.body("A").pose, hand_->goal), 0.0005);
  EXPECT_LT(rotationDistance(world.body("A").pose, hand_->goal), 0.05 * M_PI / 180.0);
  const Eigen::VectorXd end = hand_->plan.ops.back().path.back();
  ASSERT_EQ(world.state.q.size(), 6u);
  for (int j = 0; j < 6; ++j) EXPECT_DOUBLE_EQ(world.state.q[j], end[j]);
  EXPECT_DOUBLE_EQ(world.state.gripper_opening, hand_->plan.ops.back().opening);
  // B did not move.
  EXPECT_LT(distance(world.body("B").pose, hand_->scene.body("B").pose), 1e-12);

  // The simulated world agrees: the fingers gripped A and let it go at the goal.
  EXPECT_FALSE(robot.world().held());
  EXPECT_LT(distance(robot.world().body("A").pose, hand_->goal), 0.0005);
  EXPECT_TRUE(robot.currentJoints().isApprox(end));
  EXPECT_NEAR(robot.clock(), r.time_s, 1e-9);
  EXPECT_EQ(robot.depthMapsAcquired(), 1);
}

TEST_F(ExecuteTest, TheSamePlanIsStaleInTheWorldItLeft) {
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  ASSERT_EQ(execute(hand_->plan, approve(hand_->plan), world, robot).status,
            ExecutionReport::Status::Completed);
  const ExecutionReport again = execute(hand_->plan, approve(hand_->plan), world, robot);
  EXPECT_EQ(again.status, ExecutionReport::Status::Refused);
  EXPECT_NE(again.reason.find("stale: the world changed since the plan was made"),
            std::string::npos)
      << again.reason;
  EXPECT_EQ(again.ops_executed, 0);
}

TEST_F(ExecuteTest, AnUnapprovedPlanIsRefusedAndNothingMoves) {
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  const std::string before = sceneFingerprint(world);
  const ExecutionReport r = execute(hand_->plan, Approval{}, world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("not approved"), std::string::npos) << r.reason;
  EXPECT_EQ(r.ops_executed, 0);
  EXPECT_EQ(sceneFingerprint(world), before);
  EXPECT_TRUE(robot.currentJoints().isApprox(home()));
  EXPECT_EQ(robot.depthMapsAcquired(), 0);
}

TEST_F(ExecuteTest, AnApprovalDoesNotCarryOverToAnEditedPlan) {
  const Approval approval = approve(hand_->plan);
  Plan edited = hand_->plan;
  edited.ops[1].times.back() += 0.5;
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  const ExecutionReport r = execute(edited, approval, world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("approved for another plan"), std::string::npos) << r.reason;
  // Its own approval is fine.
  EXPECT_EQ(execute(edited, approve(edited), world, robot).status,
            ExecutionReport::Status::Completed);
}

TEST_F(ExecuteTest, APlanForAnotherWorldIsRefusedAsStale) {
  Scene world = hand_->scene;
  Pose b = world.body("B").pose;
  b.translation().x() += 0.01;
  world.setPose("B", b);
  SimulatedRobot robot(world);
  const ExecutionReport r = execute(hand_->plan, approve(hand_->plan), world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("stale"), std::string::npos) << r.reason;
  EXPECT_TRUE(robot.currentJoints().isApprox(home()));
}

TEST_F(ExecuteTest, AFailedPlanIsRefused) {
  Plan failed = hand_->plan;
  failed.status = Plan::Status::Failed;
  failed.failed_stage = "grasp";
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  const ExecutionReport r = execute(failed, approve(failed), world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("the plan failed at stage grasp"), std::string::npos) << r.reason;
}

TEST_F(ExecuteTest, CancellingStopsBetweenOperations) {
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  std::atomic<bool> cancel{false};
  ExecuteOptions options;
  options.cancel = &cancel;
  options.progress = [&](int index, int, const PlanOp&) {
    if (index == 2) cancel = true;
  };
  const ExecutionReport r = execute(hand_->plan, approve(hand_->plan), world, robot, options);
  EXPECT_EQ(r.status, ExecutionReport::Status::Cancelled);
  EXPECT_EQ(r.ops_executed, 3);
  EXPECT_NE(r.reason.find("after 3 of"), std::string::npos) << r.reason;
  // The arm is at the end of the approach, the part not yet gripped.
  EXPECT_TRUE(robot.currentJoints().isApprox(hand_->plan.ops[2].path.back()));
  EXPECT_FALSE(world.held());
}

TEST_F(ExecuteTest, ADriverErrorStopsExecutionWithTheOperationNamed) {
  Plan broken = hand_->plan;
  broken.ops[2].path.front()[0] += 0.1;  // the approach starts elsewhere than the arm is
  Scene world = hand_->scene;
  SimulatedRobot robot(hand_->scene);
  const ExecutionReport r = execute(broken, approve(broken), world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Failed);
  EXPECT_EQ(r.ops_executed, 2);
  EXPECT_NE(r.reason.find("op 2 (move, approach): move-joint: the path starts"), std::string::npos)
      << r.reason;
}

TEST_F(ExecuteTest, TheSimulatedGripperHoldsOnlyWhatItClosesOn) {
  SimulatedRobot robot(hand_->scene);
  const Plan& plan = hand_->plan;
  // Closing in the air holds nothing.
  robot.setGripper(hand_->width);
  EXPECT_FALSE(robot.world().held());
  robot.setGripper(hand_->scene.gripper.opening_max);
  robot.moveJoints(plan.ops[1].path, plan.ops[1].times);
  robot.moveJoints(plan.ops[2].path, plan.ops[2].times);
  // Closing around A grips it; moving carries it; opening lets it go where it is.
  robot.setGripper(hand_->width);
  ASSERT_TRUE(robot.world().held());
  EXPECT_EQ(*robot.world().held(), "A");
  robot.moveJoints(plan.ops[5].path, plan.ops[5].times);
  const Pose lifted = robot.world().body("A").pose;
  EXPECT_NEAR(lifted.translation().z() - hand_->scene.body("A").pose.translation().z(), 0.05, 1e-6);
  robot.setGripper(hand_->scene.gripper.opening_max);
  EXPECT_FALSE(robot.world().held());
  EXPECT_LT(distance(robot.world().body("A").pose, lifted), 1e-12);
  EXPECT_THROW(robot.setGripper(1.0), DriverError);
  EXPECT_THROW(robot.moveJoints(plan.ops[1].path, plan.ops[1].times), DriverError);
}

TEST_F(ExecuteTest, TheSimulatedRangeFinderSeesTheWorldAsItIsNow) {
  SimulatedRobot robot(hand_->scene);
  const DepthMap first = robot.acquireDepth();
  EXPECT_GT(first.validCount(), 1000);
  EXPECT_EQ(first.width(), hand_->scene.range_finder.width);
  EXPECT_EQ(robot.depthMapsAcquired(), 1);
  // Two acquisitions of the same world differ only by the noise (different seeds).
  const DepthMap second = robot.acquireDepth();
  EXPECT_NE(first.data(), second.data());
  EXPECT_EQ(first.validCount(), second.validCount());
}

}  // namespace
}  // namespace handey
