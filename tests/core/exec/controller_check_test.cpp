// The controller is checked before anything moves: execute() reads the
// controller's joints, gripper opening and, where it can tell, whether it holds a part, and
// compares them with the plan's start; a mismatch refuses the whole plan before the first
// operation, the sense and the first open included. The case found by hand: an execution
// interrupted with part A in the hand, then the same approval run again, which used to open the
// gripper and drop the part before the controller refused the first move.

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "core/exec/execute.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/robot_link_server.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/robot/scene_arm.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr const char* kToken = "controller-check-token-0123456789";

class ControllerCheck : public ::testing::TestWithParam<bool> {
 protected:
  static void SetUpTestSuite() {
    hand_ = std::make_unique<test::HandPlan>(test::makeFigure1HandPlan());
  }
  static void TearDownTestSuite() { hand_.reset(); }

  void SetUp() override {
    ASSERT_TRUE(hand_->ok) << hand_->why;
    controller_ = std::make_unique<SimulatedRobot>(hand_->scene);
    if (GetParam()) {  // over the robot link, to a controller in this process
      RobotServerOptions options;
      options.port = 0;
      options.token = kToken;
      options.time_scale = 0.0;
      server_ = std::make_unique<RobotServer>(*controller_, options);
      thread_ = std::thread([this] { server_->serve(stop_); });
      NetworkRobotOptions link;
      link.port = server_->port();
      link.token = kToken;
      link.motion_time_scale = 0.0;
      network_ = std::make_unique<NetworkRobot>(link);
    }
  }
  void TearDown() override {
    network_.reset();
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  RobotDriver& driver() {
    return network_ ? static_cast<RobotDriver&>(*network_)
                    : static_cast<RobotDriver&>(*controller_);
  }
  // The driver's view refreshed (a network driver knows the state from its last reply).
  void refresh() {
    if (network_) network_->reconnect();
  }

  static std::unique_ptr<test::HandPlan> hand_;
  std::unique_ptr<SimulatedRobot> controller_;
  std::unique_ptr<RobotServer> server_;
  std::unique_ptr<NetworkRobot> network_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::unique_ptr<test::HandPlan> ControllerCheck::hand_;

int firstOp(const Plan& plan, PlanOp::Kind kind) {
  for (size_t i = 0; i < plan.ops.size(); ++i) {
    if (plan.ops[i].kind == kind) return static_cast<int>(i);
  }
  return -1;
}

TEST_P(ControllerCheck, AnInterruptedExecutionThatLeftThePartHeldIsNotRunAgain) {
  const Plan& plan = hand_->plan;
  const Approval approval = approve(plan);
  const int affix = firstOp(plan, PlanOp::Kind::Affix);
  ASSERT_GT(affix, 0);
  // Run until A is in the hand, then stop (as a killed execute would).
  std::atomic<bool> cancel{false};
  ExecuteOptions options;
  options.cancel = &cancel;
  options.progress = [&](int index, int, const PlanOp&) {
    if (index == affix) cancel = true;
  };
  Scene first = hand_->scene;
  const ExecutionReport cut = execute(plan, approval, first, driver(), options);
  ASSERT_EQ(cut.status, ExecutionReport::Status::Cancelled) << cut.reason;
  ASSERT_TRUE(controller_->world().held().has_value());
  const double closed = controller_->currentOpening();
  const Eigen::VectorXd q = controller_->currentJoints();

  // The same approval again, from the world the plan was made in.
  refresh();
  Scene again = hand_->scene;
  const ExecutionReport r = execute(plan, approval, again, driver());
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_EQ(r.ops_executed, 0);
  EXPECT_EQ(r.depth_maps, 0);
  EXPECT_NE(r.reason.find("nothing was run"), std::string::npos) << r.reason;
  // Nothing moved: the part is still in the hand, the gripper closed, the arm where it was.
  EXPECT_TRUE(controller_->world().held().has_value());
  EXPECT_DOUBLE_EQ(controller_->currentOpening(), closed);
  EXPECT_TRUE(controller_->currentJoints().isApprox(q, 1e-12));
}

TEST_P(ControllerCheck, AnArmOrAGripperElsewhereThanThePlanStartsIsRefusedWithTheReason) {
  const Plan& plan = hand_->plan;
  const Approval approval = approve(plan);
  ASSERT_TRUE(
      controllerMismatch(hand_->scene, *loadSceneArm(hand_->scene, false), driver()).empty());

  // The arm jogged a little: joint 2 moved 0.01 rad.
  Eigen::VectorXd q = controller_->currentJoints();
  Eigen::VectorXd moved = q;
  moved[1] += 0.01;
  controller_->moveJoints({q, moved}, {0.0, 1.0});
  refresh();
  Scene world = hand_->scene;
  ExecutionReport r = execute(plan, approval, world, driver());
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("joint 2"), std::string::npos) << r.reason;
  EXPECT_EQ(r.ops_executed, 0);
  EXPECT_EQ(r.depth_maps, 0);
  controller_->moveJoints({moved, q}, {0.0, 1.0});

  // The gripper half closed.
  const double open = controller_->currentOpening();
  controller_->setGripper(0.5 * open);
  refresh();
  r = execute(plan, approval, world, driver());
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("gripper is open"), std::string::npos) << r.reason;
  EXPECT_EQ(r.ops_executed, 0);
  EXPECT_DOUBLE_EQ(controller_->currentOpening(), 0.5 * open);

  // Where the plan starts (within the tolerances), it runs.
  controller_->setGripper(open);
  refresh();
  r = execute(plan, approval, world, driver());
  EXPECT_EQ(r.status, ExecutionReport::Status::Completed) << r.reason;
}

INSTANTIATE_TEST_SUITE_P(Drivers, ControllerCheck, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "RobotLink" : "Simulated"; });

// A controller whose gripper says it holds something (its object detection), the arm and the
// opening where the plan starts: the hold alone refuses the plan, which starts empty-handed.
struct HoldingRobot : SimulatedRobot {
  using SimulatedRobot::SimulatedRobot;
  std::optional<bool> holding() const override { return true; }
};

TEST(ControllerHold, AGripperThatHoldsSomethingWhenThePlanStartsEmptyHandedIsRefused) {
  const test::HandPlan hand = test::makeFigure1HandPlan();
  ASSERT_TRUE(hand.ok) << hand.why;
  HoldingRobot robot(hand.scene);
  Scene world = hand.scene;
  const ExecutionReport r = execute(hand.plan, approve(hand.plan), world, robot);
  EXPECT_EQ(r.status, ExecutionReport::Status::Refused);
  EXPECT_NE(r.reason.find("holds a part"), std::string::npos) << r.reason;
  EXPECT_EQ(r.ops_executed, 0);
  EXPECT_EQ(r.depth_maps, 0);
}

TEST(RobotLinkReply, CarriesWhetherTheGripperHoldsAPart) {
  LinkReply reply;
  reply.id = 3;
  reply.ok = true;
  reply.q = Eigen::VectorXd::Zero(6);
  reply.opening = 0.02;
  reply.holding = true;
  const LinkReply back = parseLinkReply(formatLinkReply(reply));
  ASSERT_TRUE(back.holding.has_value());
  EXPECT_TRUE(*back.holding);
  reply.holding.reset();  // a controller that cannot tell says nothing
  EXPECT_FALSE(parseLinkReply(formatLinkReply(reply)).holding.has_value());
}

}  // namespace
}  // namespace handey
