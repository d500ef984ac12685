// The paper's 3+3 gross-motion planner in the Figure-1 workcell: the direct segment, a detour
// found in the 3-D space of joints 1-3, the wrist box, a held part, the assumption failing
// with its reason, determinism, and an independent dense re-check of every path.

#include "core/planning/three_plus_three.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/motion_checks.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr unsigned kSeed = 20240718;

Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(values.size()));
  int i = 0;
  for (double v : values) q[i++] = v;
  return q;
}

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

double stat(const MotionResult& result, const std::string& name) {
  for (const auto& [key, value] : result.stats) {
    if (key == name) return value;
  }
  ADD_FAILURE() << "no stat " << name;
  return std::nan("");
}

std::string describe(const MotionResult& result) {
  std::string text = std::string(toString(result.status)) + ": " + result.stage.reason + " |";
  for (const auto& [key, value] : result.stats) text += " " + key + "=" + std::to_string(value);
  return text;
}

// Requests of these tests check segments at 1 mm, the resolution of the independent re-check
// (at the default 5 mm a segment may graze an obstacle by up to about half of it).
MotionRequest request1mm() {
  MotionRequest request;
  request.resolution = 0.001;
  return request;
}

// A held at the grip point but reaching 6 cm beyond the finger tips (grasped near its top).
HeldPart heldLow(const CollisionWorld& world) {
  return {"A", world.gripper().gripPointInTool() * Pose(Eigen::Translation3d(-0.03, -0.008, 0.03))};
}

// The hand low over the table on the right, then on the left (tool flange about 0.29 m up).
const Eigen::VectorXd kRight = vec({-0.6, 0.5, -3.0, 0.0, -0.5, 0.0});
const Eigen::VectorXd kLeft = vec({0.9, 0.5, -3.0, 0.0, -0.5, 0.0});

// ---- the direct segment ----------------------------------------------------------------

TEST(ThreePlusThree, AFreeStraightSegmentIsTheAnswer) {
  const CollisionWorld world = makeCollisionWorld(figure1());
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = kLeft;
  request.goal.tail(3) = vec({0.4, -0.9, 1.2});
  ASSERT_FALSE(world.checkSegment(request.start, request.goal, request.opening).collision);
  const MotionResult result = planThreePlusThree(world, request);
  ASSERT_TRUE(result.solved()) << describe(result);
  EXPECT_EQ(result.planner, "handey");
  ASSERT_EQ(result.path.size(), 2u);
  EXPECT_EQ(stat(result, "grid_used"), 0.0);
  EXPECT_EQ(stat(result, "cells_evaluated"), 0.0);
  EXPECT_TRUE(result.stage.reason.empty());
  EXPECT_GE(result.stage.timing.total_ms, 0.0);
  test::expectDenselyFree(world, request, result.path);
}

// ---- a detour through the 3-D space ----------------------------------------------------

Scene pillarScene() {
  Scene scene = figure1();
  test::addBox(scene, "pillar", BodyRole::Obstacle, Eigen::Vector3d(0.1, 0.1, 0.6),
               test::translation(0.5, 0.1, 0.3));
  return scene;
}

TEST(ThreePlusThree, APillarInTheWayIsPassedByTheSearchInTheSpaceOfJoints1To3) {
  const CollisionWorld world = makeCollisionWorld(pillarScene());
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = kLeft;
  request.goal.tail(3) = vec({0.6, -1.1, 1.5});  // the wrist turns on the way
  request.opening = 0.05;
  const SegmentReport direct =
      world.checkSegment(request.start, request.goal, request.opening, std::nullopt);
  ASSERT_TRUE(direct.collision);
  EXPECT_EQ(direct.report.pairs.front().second, "pillar");

  const MotionResult result = planThreePlusThree(world, request);
  ASSERT_TRUE(result.solved()) << describe(result);
  EXPECT_EQ(stat(result, "grid_used"), 1.0);
  EXPECT_GT(stat(result, "cells_evaluated"), 10.0);
  EXPECT_GT(stat(result, "edges_checked"), 0.0);
  EXPECT_GT(stat(result, "box_x"), 0.05);
  EXPECT_GE(result.path.size(), 3u);
  test::expectDenselyFree(world, request, result.path);
  // The path does go round the pillar: some waypoint lifts the hand or swings it away from
  // the straight sweep, i.e. joints 1-3 leave the straight line between the ends.
  double off_line = 0.0;
  const Eigen::Vector3d a = request.start.head<3>(), b = request.goal.head<3>();
  for (const Eigen::VectorXd& q : result.path) {
    const Eigen::Vector3d p = q.head<3>();
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    off_line = std::max(off_line, (p - (a + t * (b - a))).norm());
  }
  EXPECT_GT(off_line, 0.05);
}

TEST(ThreePlusThree, SeededRunsGiveIdenticalPaths) {
  const CollisionWorld world = makeCollisionWorld(pillarScene());
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = kLeft;
  request.seed = 42;
  const MotionResult first = planThreePlusThree(world, request);
  const MotionResult second = planThreePlusThree(world, request);
  ASSERT_TRUE(first.solved()) << describe(first);
  ASSERT_TRUE(second.solved());
  ASSERT_EQ(first.path.size(), second.path.size());
  for (size_t k = 0; k < first.path.size(); ++k) EXPECT_EQ(first.path[k], second.path[k]) << k;
  EXPECT_EQ(stat(first, "cells_evaluated"), stat(second, "cells_evaluated"));
  // Another seed shortcuts differently but is just as valid.
  request.seed = 7;
  const MotionResult other = planThreePlusThree(world, request);
  ASSERT_TRUE(other.solved()) << describe(other);
  test::expectDenselyFree(world, request, other.path);
}

// ---- the held part -------------------------------------------------------------------------

TEST(ThreePlusThree, AHeldPartBelowTheFingersForcesTheHandOverAFence) {
  // A 16 cm fence between the two places: the bare gripper sweeps over it in a straight line,
  // the part hanging below the fingers does not.
  Scene scene = figure1();
  test::addBox(scene, "fence", BodyRole::Obstacle, Eigen::Vector3d(0.5, 0.02, 0.16),
               test::translation(0.6, -0.03, 0.08));
  const CollisionWorld world = makeCollisionWorld(scene);
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = kLeft;
  request.opening = 0.04;
  const MotionResult bare = planThreePlusThree(world, request);
  ASSERT_TRUE(bare.solved()) << describe(bare);
  EXPECT_EQ(bare.path.size(), 2u);
  EXPECT_EQ(stat(bare, "grid_used"), 0.0);

  request.held = heldLow(world);
  const SegmentReport straight =
      world.checkSegment(bare.path.front(), bare.path.back(), request.opening, request.held);
  ASSERT_TRUE(straight.collision);
  EXPECT_EQ(straight.report.pairs.front(), std::make_pair(std::string("A"), std::string("fence")));
  const MotionResult carrying = planThreePlusThree(world, request);
  ASSERT_TRUE(carrying.solved()) << describe(carrying);
  EXPECT_EQ(stat(carrying, "grid_used"), 1.0);
  EXPECT_GT(carrying.path.size(), 2u);
  test::expectDenselyFree(world, request, carrying.path);
  // The wrist box grew by the part.
  EXPECT_GT(stat(carrying, "box_x") * stat(carrying, "box_y") * stat(carrying, "box_z"), 0.0);
}

TEST(ThreePlusThree, AHeldPartThatCannotTurnStraightWithTheWristTakesAWristRoundAbout) {
  // A held beside the wrist (26 cm back from the grip point, 12 cm aside) swings through the
  // forearm as the wrist turns straight from its start to its goal values: that collision
  // depends on the wrist joints alone, whatever joints 1-3 do. Both ends are free.
  const CollisionWorld world = makeCollisionWorld(figure1());
  MotionRequest request = request1mm();
  request.start = vec({0.0, 1.2, -1.2, 1.09, 1.54, 0.79});
  request.goal = vec({0.6, 1.2, -1.2, 0.0, 0.04, 2.07});
  request.held = HeldPart{
      "A", world.gripper().gripPointInTool() * Pose(Eigen::Translation3d(-0.095, 0.125, -0.26))};
  ASSERT_FALSE(world.check(request.start, request.opening, request.held).collision);
  ASSERT_FALSE(world.check(request.goal, request.opening, request.held).collision);

  // The paper's straight interpolation of the wrist: the reason names the part and the link.
  ThreePlusThreeOptions straight;
  straight.wrist_route_cells = 0;
  const MotionResult failed = planThreePlusThree(world, request, straight);
  EXPECT_EQ(failed.status, MotionStatus::AssumptionFailed) << describe(failed);
  EXPECT_NE(failed.stage.reason.find("wrist motion"), std::string::npos) << failed.stage.reason;
  EXPECT_NE(failed.stage.reason.find("A / link3"), std::string::npos) << failed.stage.reason;
  EXPECT_TRUE(failed.path.empty());

  // A route of the wrist joints round the collision (searched in their own 3-D space).
  const MotionResult result = planThreePlusThree(world, request);
  ASSERT_TRUE(result.solved()) << describe(result);
  EXPECT_GE(stat(result, "wrist_route_pieces"), 2.0);
  test::expectDenselyFree(world, request, result.path);
  // Some waypoint's wrist leaves the straight line between the two wrists.
  const Eigen::Vector3d ws = request.start.tail<3>(), wg = request.goal.tail<3>();
  double off_line = 0.0;
  for (const Eigen::VectorXd& q : result.path) {
    const Eigen::Vector3d w = q.tail<3>();
    const double t = std::clamp((w - ws).dot(wg - ws) / (wg - ws).squaredNorm(), 0.0, 1.0);
    off_line = std::max(off_line, (w - (ws + t * (wg - ws))).norm());
  }
  EXPECT_GT(off_line, 0.05);

  // Without the part the straight segment is free.
  request.held.reset();
  const MotionResult bare = planThreePlusThree(world, request);
  ASSERT_TRUE(bare.solved()) << describe(bare);
  EXPECT_EQ(bare.path.size(), 2u);
  test::expectDenselyFree(world, request, bare.path);
}

// ---- the assumption failing ------------------------------------------------------------

// A shallow pigeonhole around the gripper of the arm stretched forward: 10 cm high, 16 cm
// wide, open towards the arm.
Scene cubbyScene() {
  Scene scene = figure1();
  const double y0 = -0.15, x0 = 0.905, x1 = 1.10, zc = 0.48, gap = 0.10, width = 0.16;
  const Eigen::Vector3d plate(x1 - x0, width + 0.04, 0.02), side(x1 - x0, 0.02, gap + 0.04);
  const double xm = 0.5 * (x0 + x1);
  test::addBox(scene, "cubby_floor", BodyRole::Obstacle, plate,
               test::translation(xm, y0, zc - 0.5 * gap - 0.01));
  test::addBox(scene, "cubby_roof", BodyRole::Obstacle, plate,
               test::translation(xm, y0, zc + 0.5 * gap + 0.01));
  test::addBox(scene, "cubby_left", BodyRole::Obstacle, side,
               test::translation(xm, y0 + 0.5 * width + 0.01, zc));
  test::addBox(scene, "cubby_right", BodyRole::Obstacle, side,
               test::translation(xm, y0 - 0.5 * width - 0.01, zc));
  return scene;
}

TEST(ThreePlusThree, AHandInAPigeonholeIsTakenOutByTheFixedWristSearch) {
  // Start: the gripper in the pigeonhole. Goal: the hand turned down, off to the side. The
  // wrist box of that wrist motion does not fit in the hole, so the free point is outside,
  // and no straight joint-space segment with the wrist fixed reaches it (the hand tilts with
  // the forearm and scrapes the roof or the floor).
  const CollisionWorld world = makeCollisionWorld(cubbyScene());
  MotionRequest request = request1mm();
  request.start = vec({0.0, 0.0, -M_PI / 2, 0.0, 0.0, 0.0});
  request.goal = vec({-0.9, 0.3, -1.8, 0.0, 1.5, 0.0});
  ThreePlusThreeOptions straight_only;
  straight_only.fixed_wrist_cells = 0;
  const MotionResult straight = planThreePlusThree(world, request, straight_only);
  ASSERT_EQ(straight.status, MotionStatus::AssumptionFailed) << describe(straight);
  EXPECT_TRUE(straight.path.empty());
  EXPECT_NE(
      straight.stage.reason.find("no free cell reachable from the start with the wrist fixed"),
      std::string::npos)
      << straight.stage.reason;
  EXPECT_NE(straight.stage.reason.find("cubby_"), std::string::npos) << straight.stage.reason;

  // The paper plans that connection in the 3-D space of joints 1-3 with the full arm and the
  // wrist fixed: a staircase of small moves gets the hand out.
  const MotionResult result = planThreePlusThree(world, request);
  ASSERT_TRUE(result.solved()) << describe(result);
  EXPECT_GT(stat(result, "fixed_wrist_expansions"), 0.0);
  test::expectDenselyFree(world, request, result.path);
  // Near the start the wrist keeps its start values: the first waypoint after the start
  // still has them.
  ASSERT_GE(result.path.size(), 3u);
  EXPECT_TRUE(result.path[1].tail(3).isApprox(request.start.tail(3), 1e-12));
}

TEST(ThreePlusThree, AWristBoxCollidingEverywhereNearTheStartIsReported) {
  // A held half a metre out on the approach axis while the wrist turns (joints 4-6 by 1.5,
  // 1.0 and 2.0 rad): the box enclosing that motion is most of a metre across, and near the
  // start, low over the table, it hits the table at every cell searched.
  const CollisionWorld world = makeCollisionWorld(pillarScene());
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = vec({0.9, 0.5, -3.0, 1.5, 0.5, 2.0});
  request.held = HeldPart{
      "A", world.gripper().gripPointInTool() * Pose(Eigen::Translation3d(-0.03, -0.008, 0.5))};
  ASSERT_FALSE(world.check(request.start, request.opening, request.held).collision);
  ASSERT_FALSE(world.check(request.goal, request.opening, request.held).collision);
  ASSERT_TRUE(
      world.checkSegment(request.start, request.goal, request.opening, request.held).collision);
  ThreePlusThreeOptions options;
  options.fixed_wrist_cells = 300;  // the fixed-wrist search cannot help either; keep it short
  request.time_limit_s *= test::timeScale();  // the finding needs the whole search, not a timeout
  const MotionResult result = planThreePlusThree(world, request, options);
  ASSERT_EQ(result.status, MotionStatus::AssumptionFailed) << describe(result);
  EXPECT_TRUE(result.path.empty());
  EXPECT_NE(result.stage.reason.find("the wrist box ("), std::string::npos) << result.stage.reason;
  EXPECT_NE(result.stage.reason.find("over the wrist motion) collides at every cell within"),
            std::string::npos)
      << result.stage.reason;
  EXPECT_NE(result.stage.reason.find("of the start"), std::string::npos) << result.stage.reason;
  EXPECT_NE(result.stage.reason.find("with the full arm and the wrist fixed"), std::string::npos)
      << result.stage.reason;
  EXPECT_GT(std::max({stat(result, "box_x"), stat(result, "box_y"), stat(result, "box_z")}), 0.7);
  EXPECT_GT(stat(result, "cells_evaluated"), 100.0);
}

// ---- the wrist box -------------------------------------------------------------------------

TEST(ThreePlusThree, TheWristBoxEnclosesTheWristHandAndPartAtEveryInterpolatedWristValue) {
  const Scene scene = figure1();
  const CollisionWorld world = makeCollisionWorld(scene);
  const PolyhedronPtr part_a = scene.body("A").geometry;
  const ArmModel& arm = world.arm();
  const HeldPart held = heldLow(world);
  const Eigen::VectorXd start = vec({0.3, 0.8, -2.0, -1.5, -1.6, -3.0});
  const Eigen::VectorXd goal = vec({-0.4, 1.1, -2.5, 2.5, 1.6, 3.0});
  const double opening = 0.03;
  const WristBox box = wristBox(world, start, goal, opening, held);
  EXPECT_EQ(box.box.link, 3);
  EXPECT_GT(box.samples, 10);
  EXPECT_GT(box.padding, 0.0);
  EXPECT_LE(box.padding, ThreePlusThreeOptions{}.wrist_box_padding + 1e-12);
  const Pose box_inverse = box.box.pose.inverse();
  const Eigen::Vector3d half = 0.5 * box.box.size;
  auto inside = [&](const Eigen::Vector3d& p_link3) {
    const Eigen::Vector3d local = box_inverse * p_link3;
    return (local.cwiseAbs().array() <= half.array() + 1e-9).all();
  };
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double t = u(rng);
    Eigen::VectorXd q = start;
    q.tail(3) = start.tail(3) + t * (goal.tail(3) - start.tail(3));
    q.head(3) = vec({u(rng), u(rng) + 0.5, -2.0 * u(rng) - 1.0});  // joints 1-3 do not matter
    const std::vector<Pose> poses = arm.linkPoses(q);
    const Pose to3 = poses[3].inverse();
    for (size_t k = 4; k < arm.links().size(); ++k) {
      for (const LinkGeometry& g : arm.links()[k].collision) {
        for (const Eigen::Vector3d& v : g.shape->vertices()) {
          ASSERT_TRUE(inside(to3 * poses[k] * g.origin * v))
              << arm.links()[k].name << " at t = " << t;
        }
      }
    }
    const Pose tool = to3 * arm.toolPose(q);
    for (const GripperBox& b : world.gripper().boxes(opening)) {
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d h = 0.5 * b.size;
        const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                     (c & 4) ? h.z() : -h.z());
        ASSERT_TRUE(inside(tool * world.gripper().mountPose() * b.pose * corner))
            << b.name << " at t = " << t;
      }
    }
    for (const Eigen::Vector3d& v : part_a->vertices()) {
      ASSERT_TRUE(inside(tool * held.in_tool * v))
          << "held part at t = " << t << ": " << (box_inverse * tool * held.in_tool * v).transpose()
          << " half " << half.transpose();
    }
  }
  // Not absurdly loose: with the wrist still, the box is close to the hand's own size.
  const WristBox still = wristBox(world, start, start, opening, std::nullopt);
  EXPECT_EQ(still.samples, 2);
  EXPECT_LT(still.box.size.maxCoeff(), 0.45);
  EXPECT_LT(still.box.size.prod(), box.box.size.prod());
  EXPECT_EQ(still.box.stands_for, world.distalObjects(3));
}

// ---- answers that are not paths ------------------------------------------------------------

TEST(ThreePlusThree, StartOrGoalInCollisionOrOutOfLimitsIsNamed) {
  const CollisionWorld world = makeCollisionWorld(figure1());
  MotionRequest request = request1mm();
  request.start = vec({0.0, -0.785, -1.5708, 0.0, 0.0, 0.0});  // folded into the table
  request.goal = kLeft;
  MotionResult result = planThreePlusThree(world, request);
  EXPECT_EQ(result.status, MotionStatus::StartInCollision);
  EXPECT_FALSE(result.colliding_pair.first.empty());
  EXPECT_FALSE(result.colliding_pair.second.empty());
  EXPECT_TRUE(result.path.empty());
  std::swap(request.start, request.goal);
  result = planThreePlusThree(world, request);
  EXPECT_EQ(result.status, MotionStatus::GoalInCollision);
  EXPECT_NE(result.stage.reason.find(result.colliding_pair.first), std::string::npos);
  request.goal = kRight;
  request.goal[4] = 2.5;  // joint 5 stops at 1.745
  result = planThreePlusThree(world, request);
  EXPECT_EQ(result.status, MotionStatus::OutOfLimits);
  EXPECT_NE(result.stage.reason.find("joint5"), std::string::npos) << result.stage.reason;
  request.goal = vec({0.0, 0.0, 0.0});
  test::expectError([&] { planThreePlusThree(world, request); }, "", "goal", "6 joint values");
  request.goal = kRight;
  request.goal[1] = std::nan("");
  test::expectError([&] { planThreePlusThree(world, request); }, "", "goal", "not finite");
}

TEST(ThreePlusThree, TheTimeLimitEndsTheSearchWithNoPath) {
  const CollisionWorld world = makeCollisionWorld(pillarScene());
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = kLeft;
  request.time_limit_s = 1e-9;
  const MotionResult result = planThreePlusThree(world, request);
  EXPECT_EQ(result.status, MotionStatus::NoPath) << describe(result);
  EXPECT_NE(result.stage.reason.find("time limit"), std::string::npos) << result.stage.reason;
  EXPECT_TRUE(result.path.empty());
}

TEST(ThreePlusThree, IgnoredBodiesAreLeftOutOfEveryCheck) {
  // The pillar ignored: the straight sweep is the answer.
  const CollisionWorld world = makeCollisionWorld(pillarScene());
  MotionRequest request = request1mm();
  request.start = kRight;
  request.goal = kLeft;
  request.ignore_bodies = {"pillar"};
  const MotionResult result = planThreePlusThree(world, request);
  ASSERT_TRUE(result.solved()) << describe(result);
  EXPECT_EQ(result.path.size(), 2u);
  test::expectDenselyFree(world, request, result.path);
}

}  // namespace
}  // namespace handey
