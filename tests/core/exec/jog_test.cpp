// Jogging: a joint jog stops at its limit with the reason; a Cartesian jog in
// a free direction moves the tool point by v dt; at the wrist singularity of the bundled arm the
// jog slows down and says why, with finite small steps; jogging toward the table stops at the
// stop distance with the clearance shown; closing on A grips it and A follows; bad input.

#include "core/exec/jog.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/planning/motion_planner.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

Scene at(Scene scene, const Eigen::VectorXd& q, double opening = -1) {
  scene.state.q.assign(q.data(), q.data() + q.size());
  scene.state.gripper_opening = opening;
  return scene;
}

// A configuration with the gripper pointing down, its grip point at `point`, the branch nearest
// the elbow-up grasp of A.
Eigen::VectorXd pointingDown(const Scene& scene, const Eigen::Vector3d& point) {
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const IkSolverPtr ik = IkSolver::create(arm);
  Pose grip = Pose::Identity();
  grip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  grip.translation() = point;
  const Gripper gripper(scene.gripper);
  const Pose tool = grip * gripper.gripPointInTool().inverse();
  Eigen::VectorXd near(6);
  near << 0.23, 0.26, -3.14, 0.0, -0.26, -0.27;
  Eigen::VectorXd q;
  EXPECT_TRUE(test::hand_plan::nearestIk(*ik, tool, near, q)) << "no IK at the test pose";
  return q;
}

TEST(JogTest, JointJogStopsAtTheLimitWithTheReason) {
  const Scene scene = figure1();
  const ArmModelPtr arm = loadSceneArm(scene, false);
  Eigen::VectorXd q(6);
  q << 0.0, M_PI / 2, -M_PI / 2, 0.0, 0.0, 0.0;
  q(0) = arm->upperLimits()(0) - 0.15;
  Jogger jogger(at(scene, q));
  JogResult r;
  bool slowed = false;
  for (int k = 0; k < 200; ++k) {
    r = jogger.jogJoint(0, 1.0, 0.04);
    if (r.status == JogResult::Status::Slowed) {
      slowed = true;
      EXPECT_NE(r.reason.find("from its upper limit"), std::string::npos) << r.reason;
    }
    if (r.status == JogResult::Status::Stopped) break;
  }
  EXPECT_TRUE(slowed) << "within the margin the joint slows down first";
  ASSERT_EQ(r.status, JogResult::Status::Stopped);
  EXPECT_NEAR(r.q(0), arm->upperLimits()(0), 1e-9);
  EXPECT_NE(r.reason.find("joint 1"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("upper limit"), std::string::npos) << r.reason;
  // At the limit, further jogs that way do not move; the other way does.
  const JogResult again = jogger.jogJoint("joint 1", 0.5, 0.04);
  EXPECT_EQ(again.status, JogResult::Status::Stopped);
  EXPECT_DOUBLE_EQ(again.q(0), r.q(0));
  const JogResult back = jogger.jogJoint(arm->joints()[0].name, -0.5, 0.04);
  EXPECT_LT(back.q(0), r.q(0));
  EXPECT_NE(back.status, JogResult::Status::Stopped);
}

TEST(JogTest, CartesianJogInAFreeDirectionMovesTheToolByVdt) {
  const Scene scene = figure1();
  const Eigen::VectorXd q = pointingDown(scene, Eigen::Vector3d(0.45, -0.25, 0.25));
  Jogger jogger(at(scene, q));
  const JogResult start = jogger.current();
  JogTwist up;
  up.linear = Eigen::Vector3d(0.0, 0.0, 0.05);
  up.frame = JogFrame::World;
  const JogResult r = jogger.jogCartesian(up, 0.04);
  EXPECT_EQ(r.status, JogResult::Status::Moved) << r.reason;
  EXPECT_GT(r.sigma_min, jogger.options().singularity_threshold);
  EXPECT_DOUBLE_EQ(r.speed_scale, 1.0);
  const Eigen::Vector3d moved = r.tool_point.translation() - start.tool_point.translation();
  EXPECT_NEAR((moved - Eigen::Vector3d(0, 0, 0.002)).norm(), 0.0, 2e-5) << moved.transpose();
  EXPECT_LT(rotationDistance(r.tool_point, start.tool_point), 1e-4);
  EXPECT_LT(r.deviation, 0.01);
  // In the tool frame: along the tool's x axis, and a turn about its z axis.
  JogTwist tool;
  tool.linear = Eigen::Vector3d(0.02, 0.0, 0.0);
  tool.angular = Eigen::Vector3d(0.0, 0.0, 0.1);
  const JogResult t = jogger.jogCartesian(tool, 0.05);
  const Eigen::Vector3d dx = t.tool_point.translation() - r.tool_point.translation();
  EXPECT_NEAR((dx - r.tool_point.linear().col(0) * 0.001).norm(), 0.0, 2e-5);
  EXPECT_NEAR(rotationDistance(t.tool_point, r.tool_point), 0.005, 1e-4);
  EXPECT_GT(r.clearance, jogger.options().stop_distance);
}

TEST(JogTest, NearTheWristSingularityItSlowsDownWithTheReason) {
  const Scene scene = figure1();
  const ArmModelPtr arm = loadSceneArm(scene, false);
  Eigen::VectorXd q = pointingDown(scene, Eigen::Vector3d(0.45, -0.25, 0.25));
  // Joint 5 at zero: joints 4 and 6 aligned.
  q(4) = 0.0;
  Jogger jogger(at(scene, q));
  JogTwist twist;
  twist.linear = Eigen::Vector3d(0.01, 0.02, 0.0);
  twist.angular = Eigen::Vector3d(0.2, 0.2, 0.1);
  twist.frame = JogFrame::World;
  const Eigen::VectorXd vmax = velocityLimits(*arm);
  Eigen::VectorXd last = jogger.q();
  const double dt = 0.04;
  JogResult first = jogger.jogCartesian(twist, dt);
  EXPECT_EQ(first.status, JogResult::Status::Slowed) << first.reason;
  EXPECT_LT(first.speed_scale, 1.0);
  EXPECT_GE(first.speed_scale, jogger.options().min_speed_scale * 0.99);
  EXPECT_NE(first.reason.find("slowed to"), std::string::npos) << first.reason;
  EXPECT_NE(first.reason.find("wrist singularity (joints 4 and 6 aligned)"), std::string::npos)
      << first.reason;
  EXPECT_GT(first.damping, 0.0);
  // The motion in the lost direction is not carried out, and the result says how much.
  EXPECT_GT(first.deviation, 0.05);
  EXPECT_NE(first.reason.find("off the commanded motion"), std::string::npos) << first.reason;
  EXPECT_GT((first.q - last).norm(), 0.0) << "it slows down, it does not stop dead";
  last = first.q;
  for (int k = 0; k < 25; ++k) {
    const JogResult r = jogger.jogCartesian(twist, dt);
    ASSERT_TRUE(r.q.allFinite());
    for (int j = 0; j < 6; ++j) {
      EXPECT_LE(std::abs(r.q(j) - last(j)), vmax(j) * dt * (1 + 1e-9)) << "joint " << j + 1;
    }
    last = r.q;
  }
}

TEST(JogTest, JoggingTowardTheTableStopsAtTheStopDistance) {
  const Scene scene = figure1();
  const Eigen::VectorXd q = pointingDown(scene, Eigen::Vector3d(0.45, -0.25, 0.08));
  Jogger jogger(at(scene, q));
  JogTwist down;
  down.linear = Eigen::Vector3d(0.0, 0.0, -0.1);
  down.frame = JogFrame::World;
  JogResult r;
  int steps = 0;
  double previous = jogger.current().clearance;
  for (; steps < 200; ++steps) {
    r = jogger.jogCartesian(down, 0.04);
    EXPECT_LE(r.clearance, previous + 1e-9);
    previous = r.clearance;
    if (r.status == JogResult::Status::Stopped) break;
  }
  ASSERT_EQ(r.status, JogResult::Status::Stopped) << "never stopped";
  EXPECT_GE(r.clearance, jogger.options().stop_distance - 1e-5);
  EXPECT_LT(r.clearance, jogger.options().stop_distance + 0.001) << "stopped too early";
  EXPECT_EQ(r.nearest.second, "table");
  EXPECT_NE(r.reason.find("stopped: "), std::string::npos);
  EXPECT_NE(r.reason.find("mm from table"), std::string::npos) << r.reason;
  // Nothing touches, and jogging on that way does not move.
  const CollisionWorld world = makeCollisionWorld(scene);
  EXPECT_FALSE(world.check(r.q, jogger.opening()).collision);
  const JogResult again = jogger.jogCartesian(down, 0.04);
  EXPECT_EQ(again.status, JogResult::Status::Stopped);
  EXPECT_LT((again.q - r.q).cwiseAbs().maxCoeff(), 1e-3);
  // Away from the table is free.
  JogTwist up = down;
  up.linear = -down.linear;
  EXPECT_EQ(jogger.jogCartesian(up, 0.04).status, JogResult::Status::Moved);
}

TEST(JogTest, ClosingOnAPartGripsItAndItFollowsTheJog) {
  const test::HandPlan hand = test::makeFigure1HandPlan();
  ASSERT_TRUE(hand.ok) << hand.why;
  // The arm at the grasp, the gripper open around A.
  Eigen::VectorXd q_grasp;
  double open = 0.0;
  for (std::size_t i = 1; i < hand.plan.ops.size(); ++i) {
    if (hand.plan.ops[i].kind == PlanOp::Kind::Close) {
      q_grasp = hand.plan.ops[i - 1].path.back();
      open = hand.plan.ops[i - 1].opening;
      break;
    }
  }
  ASSERT_EQ(q_grasp.size(), 6);
  JogOptions options;
  options.approach_bodies = {"A"};
  Jogger jogger(at(hand.scene, q_grasp, open), options);
  const JogResult closed = jogger.closeGripper();
  ASSERT_TRUE(closed.held.has_value()) << closed.reason;
  EXPECT_EQ(*closed.held, "A");
  EXPECT_NEAR(jogger.opening(), hand.width, 5e-4);
  EXPECT_NE(closed.reason.find("gripped A"), std::string::npos);
  const Pose a0 = jogger.world().body("A").pose;
  const Pose in_tool = jogger.world().heldInTool();
  JogTwist up;
  up.linear = Eigen::Vector3d(0.0, 0.0, 0.05);
  up.frame = JogFrame::World;
  JogResult r;
  for (int k = 0; k < 10; ++k) r = jogger.jogCartesian(up, 0.04);
  EXPECT_NE(r.status, JogResult::Status::Stopped) << r.reason;
  const Pose a1 = jogger.world().body("A").pose;
  EXPECT_NEAR(a1.translation().z() - a0.translation().z(), 0.02, 1e-3);
  EXPECT_TRUE((r.tool_pose * in_tool).isApprox(a1, 1e-9));
  // Opening lets it go where it is.
  const JogResult released = jogger.openGripper();
  EXPECT_FALSE(released.held.has_value());
  EXPECT_NE(released.reason.find("released A"), std::string::npos);
  EXPECT_TRUE(jogger.world().body("A").pose.isApprox(a1, 1e-12));
  jogger.jogCartesian(up, 0.04);
  EXPECT_TRUE(jogger.world().body("A").pose.isApprox(a1, 1e-12)) << "a released part stays";
  // Closing again grips A again (it hangs between the fingers); at home, on nothing, fully.
  EXPECT_EQ(jogger.closeGripper().held, std::optional<std::string>("A"));
  Jogger home(hand.scene);
  const JogResult nothing = home.closeGripper();
  EXPECT_NEAR(home.opening(), 0.0, 1e-12);
  EXPECT_FALSE(nothing.held.has_value());
  EXPECT_EQ(nothing.reason, "closed on nothing");
}

TEST(JogTest, BadInputIsAnInputErrorNamingTheField) {
  const Scene scene = figure1();
  Jogger jogger(scene);
  JogTwist nan;
  nan.linear.x() = std::nan("");
  test::expectError([&] { jogger.jogCartesian(nan, 0.04); }, "", "twist", "finite");
  test::expectError([&] { jogger.jogCartesian(JogTwist{}, 0.0); }, "", "dt", "positive");
  test::expectError([&] { jogger.jogJoint(6, 0.5, 0.04); }, "", "joint", "unknown joint");
  test::expectError([&] { jogger.jogJoint("elbow", 0.5, 0.04); }, "", "joint", "'elbow'");
  test::expectError([&] { jogger.jogJoint(0, 1.5, 0.04); }, "", "speed", "[-1, 1]");
  test::expectError([&] { jogger.jogJoint(0, std::nan(""), 0.04); }, "", "speed", "[-1, 1]");
  test::expectError([&] { jogger.setGripper(0.5); }, "", "opening", "outside");
  test::expectError([&] { jogger.setGripper(std::nan("")); }, "", "opening", "outside");
  JogOptions bad;
  bad.stop_distance = -1;
  test::expectError([&] { Jogger j(scene, bad); }, "", "jog options.stop_distance", "positive");
  JogOptions unknown;
  unknown.approach_bodies = {"nope"};
  test::expectError([&] { Jogger j(scene, unknown); }, scene.source, "jog options.approach_bodies",
                    "'nope'");
  EXPECT_FALSE(jogFrameFromString("base").has_value());
}

TEST(JogTest, CliPrintsTheTrajectoryAndTheReasons) {
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  const test::CliResult r =
      test::runCli("jog --scene '" + scene + "' --joint 1 --speed 1 --duration 2.5 --dt 0.05");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"steps\""), std::string::npos);
  EXPECT_NE(r.out.find("upper limit"), std::string::npos);
  const test::CliResult bad = test::runCli("jog --scene '" + scene + "' --twist 1,2,3");
  EXPECT_EQ(bad.exit_code, 2);
  const test::CliResult twist = test::runCli(
      "jog --scene '" + scene + "' --twist 0,0,0.02,0,0,0 --frame world --duration 0.2");
  EXPECT_EQ(twist.exit_code, 0) << twist.err;
  EXPECT_NE(twist.out.find("singularity"), std::string::npos) << "home has joint 5 at 0";
}

}  // namespace
}  // namespace handey
