// Playing a plan back without a window: the timeline of a hand-made plan of the Figure-1
// workcell (a grasp, a regrasp, the placement), the workcell's state at any time of it, the
// operation boundaries, and the playhead played, paused and run to the end.

#include "core/task/plan_playback.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

PlanOp move(const std::vector<Eigen::VectorXd>& path, const std::vector<double>& times,
            double opening) {
  PlanOp op;
  op.kind = PlanOp::Kind::Move;
  op.path = path;
  op.times = times;
  op.opening = opening;
  return op;
}

PlanOp partOp(PlanOp::Kind kind, const std::string& part, const Pose& pose) {
  PlanOp op;
  op.kind = kind;
  op.part = part;
  if (kind == PlanOp::Kind::Affix) {
    op.held_in_tool = pose;
  } else {
    op.pose = pose;
  }
  return op;
}

PlanOp gripperOp(PlanOp::Kind kind, double opening) {
  PlanOp op;
  op.kind = kind;
  op.opening = opening;
  return op;
}

Pose at(double x, double y, double z) { return Pose(Eigen::Translation3d(x, y, z)); }

class PlanPlaybackTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = loadScene(test::modelPath("scenes/figure1.scene.json"));
    arm_ = loadSceneArm(scene_, false);
    q0_ = sceneConfiguration(scene_, *arm_);
    Eigen::VectorXd step = Eigen::VectorXd::Zero(q0_.size());
    step[0] = 0.1;
    step[1] = -0.05;
    q1_ = q0_ + step;
    q2_ = q0_ + 3.0 * step;
    q3_ = q0_ - 2.0 * step;
    // Sense A; to it (1 s + 2 s); close; take it; to the regrasp area (2 s); put it down; open;
    // take it again; to the goal (1 s); put it down there; away (1 s). 7 s in all.
    plan_.ops = {
        partOp(PlanOp::Kind::Sense, "A", sensed_), move({q0_, q1_, q2_}, {0.0, 1.0, 3.0}, 0.08),
        gripperOp(PlanOp::Kind::Close, 0.02),      partOp(PlanOp::Kind::Affix, "A", held_in_tool_),
        move({q2_, q3_}, {0.0, 2.0}, 0.02),        partOp(PlanOp::Kind::Unfix, "A", regrasp_),
        gripperOp(PlanOp::Kind::Open, 0.08),       partOp(PlanOp::Kind::Affix, "A", held_in_tool_),
        move({q3_, q1_}, {0.0, 1.0}, 0.02),        partOp(PlanOp::Kind::Unfix, "A", goal_),
        move({q1_, q0_}, {0.0, 1.0}, 0.08)};
    playback_.load(plan_, scene_, arm_);
  }

  Scene scene_;
  ArmModelPtr arm_;
  Eigen::VectorXd q0_, q1_, q2_, q3_;
  const Pose sensed_ = at(0.6, 0.1, 0.02);
  const Pose regrasp_ = at(0.4, -0.3, 0.02);
  const Pose goal_ = at(0.7, 0.2, 0.05);
  const Pose held_in_tool_ = at(0.0, 0.0, 0.12);
  Plan plan_;
  PlanPlayback playback_;
};

TEST_F(PlanPlaybackTest, TheTimelineHasAMoveLastItsPathsTimeAndTheOthersAnInstant) {
  EXPECT_TRUE(playback_.loaded());
  EXPECT_DOUBLE_EQ(playback_.duration(), 7.0);
  const std::vector<double> starts{0.0, 0.0, 3.0, 3.0, 3.0, 5.0, 5.0, 5.0, 5.0, 6.0, 6.0};
  EXPECT_EQ(playback_.opStartTimes(), starts);
}

TEST_F(PlanPlaybackTest, MarksTheGraspsTheRegraspPlacementAndTheFinalPlacement) {
  const auto& markers = playback_.markers();
  ASSERT_EQ(markers.size(), 4u);
  EXPECT_EQ(markers[0].kind, PlaybackMarker::Kind::Grasp);
  EXPECT_EQ(markers[0].op, 3);
  EXPECT_EQ(markers[0].label, "grasp A");
  EXPECT_DOUBLE_EQ(markers[0].time, 3.0);
  // The part where the gripper takes it: in the hand at the end of the approach.
  EXPECT_TRUE(markers[0].pose.isApprox(arm_->toolPose(q2_) * held_in_tool_, 1e-12));
  EXPECT_EQ(markers[1].kind, PlaybackMarker::Kind::RegraspPlacement);
  EXPECT_EQ(markers[1].label, "regrasp placement of A");
  EXPECT_TRUE(markers[1].pose.isApprox(regrasp_, 1e-12));
  EXPECT_EQ(markers[2].kind, PlaybackMarker::Kind::Grasp);
  EXPECT_TRUE(markers[2].pose.isApprox(arm_->toolPose(q3_) * held_in_tool_, 1e-12));
  EXPECT_EQ(markers[3].kind, PlaybackMarker::Kind::Placement);
  EXPECT_EQ(markers[3].label, "A placed");
  EXPECT_DOUBLE_EQ(markers[3].time, 6.0);
  EXPECT_STREQ(toString(markers[1].kind), "regrasp placement");
}

TEST_F(PlanPlaybackTest, TheFrameAtATimeInterpolatesTheArmAndCarriesTheHeldPart) {
  // Before the plan: the world's arm and gripper, A where the scene has it.
  const PlaybackFrame start = playback_.frameAt(-1.0);  // clamped to 0
  EXPECT_DOUBLE_EQ(start.time, 0.0);
  EXPECT_LT((start.q - q0_).norm(), 1e-12);
  EXPECT_FALSE(start.held.has_value());
  EXPECT_TRUE(start.tool.isApprox(arm_->toolPose(q0_), 1e-12));

  // A quarter into the second segment of the first move.
  const PlaybackFrame quarter = playback_.frameAt(1.5);
  EXPECT_EQ(quarter.op, 1);
  EXPECT_LT((quarter.q - (0.75 * q1_ + 0.25 * q2_)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(quarter.opening, 0.08);
  EXPECT_TRUE(quarter.part_poses.at("A").isApprox(sensed_, 1e-12));

  // Carried to the regrasp area: the part follows the tool.
  const PlaybackFrame carried = playback_.frameAt(4.0);
  EXPECT_EQ(carried.op, 4);
  ASSERT_TRUE(carried.held.has_value());
  EXPECT_EQ(*carried.held, "A");
  EXPECT_LT((carried.q - 0.5 * (q2_ + q3_)).norm(), 1e-12);
  const Pose expected = arm_->toolPose(carried.q) * held_in_tool_;
  EXPECT_TRUE(carried.held_pose.isApprox(expected, 1e-12));
  EXPECT_TRUE(carried.part_poses.at("A").isApprox(expected, 1e-12));
  EXPECT_DOUBLE_EQ(carried.opening, 0.02);

  // At the end: A at its goal, nothing held, the arm back; past the end is the end.
  const PlaybackFrame end = playback_.frameAt(100.0);
  EXPECT_DOUBLE_EQ(end.time, 7.0);
  EXPECT_EQ(end.op, 10);
  EXPECT_FALSE(end.held.has_value());
  EXPECT_TRUE(end.part_poses.at("A").isApprox(goal_, 1e-12));
  EXPECT_LT((end.q - q0_).norm(), 1e-12);
}

TEST_F(PlanPlaybackTest, TheHeadSeeksAndStepsBetweenOperationBoundaries) {
  EXPECT_TRUE(playback_.seek(2.0));
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 2.0);
  EXPECT_FALSE(playback_.seek(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 2.0);  // not moved
  EXPECT_DOUBLE_EQ(playback_.nextBoundary(), 3.0);
  EXPECT_DOUBLE_EQ(playback_.previousBoundary(), 0.0);
  ASSERT_TRUE(playback_.seek(5.0));
  EXPECT_DOUBLE_EQ(playback_.nextBoundary(), 6.0);
  EXPECT_DOUBLE_EQ(playback_.previousBoundary(), 3.0);
  ASSERT_TRUE(playback_.seek(7.0));
  EXPECT_DOUBLE_EQ(playback_.nextBoundary(), 7.0);  // at the end: the end
  // frameAt does not move the head.
  playback_.frameAt(1.0);
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 7.0);
}

TEST_F(PlanPlaybackTest, PlayingAdvancesByWallTimeTimesTheSpeedAndStopsAtTheEnd) {
  ASSERT_TRUE(playback_.seek(1.0));
  EXPECT_FALSE(playback_.advance(1.0));  // paused: nothing moves
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 1.0);

  EXPECT_FALSE(playback_.play());  // not at the end: plays from where it is
  EXPECT_TRUE(playback_.isPlaying());
  EXPECT_FALSE(playback_.play());  // already playing
  EXPECT_FALSE(playback_.setSpeed(0.0));
  EXPECT_FALSE(playback_.setSpeed(2000.0));
  EXPECT_FALSE(playback_.setSpeed(std::nan("")));
  EXPECT_DOUBLE_EQ(playback_.speed(), 1.0);
  ASSERT_TRUE(playback_.setSpeed(2.0));
  EXPECT_FALSE(playback_.advance(0.5));
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 2.0);
  playback_.pause();
  EXPECT_FALSE(playback_.isPlaying());
  EXPECT_FALSE(playback_.advance(0.5));
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 2.0);

  playback_.play();
  EXPECT_TRUE(playback_.advance(10.0));  // the end reached: playing stops there
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 7.0);
  EXPECT_FALSE(playback_.isPlaying());
  EXPECT_LT((playback_.frame().q - q0_).norm(), 1e-12);

  EXPECT_TRUE(playback_.play());  // from the end: back to the start first
  EXPECT_DOUBLE_EQ(playback_.currentTime(), 0.0);
  EXPECT_TRUE(playback_.isPlaying());
}

TEST_F(PlanPlaybackTest, WithoutAPlanThereIsNoTimelineButTheLastFrameStays) {
  ASSERT_TRUE(playback_.seek(4.0));
  const Eigen::VectorXd shown = playback_.frame().q;
  playback_.unload();
  EXPECT_FALSE(playback_.loaded());
  EXPECT_DOUBLE_EQ(playback_.duration(), 0.0);
  EXPECT_TRUE(playback_.markers().empty());
  EXPECT_TRUE(playback_.opStartTimes().empty());
  EXPECT_LT((playback_.frame().q - shown).norm(), 1e-12);
  EXPECT_LT((playback_.frameAt(3.0).q - q0_).norm(), 1e-12);  // the world before the plan
  EXPECT_FALSE(playback_.play());                             // nothing to play

  // A plan without motion has nothing to play either.
  Plan still;
  still.ops = {gripperOp(PlanOp::Kind::Open, 0.08)};
  playback_.load(still, scene_, arm_);
  EXPECT_DOUBLE_EQ(playback_.duration(), 0.0);
  EXPECT_FALSE(playback_.play());
  EXPECT_FALSE(playback_.isPlaying());
}

}  // namespace
}  // namespace handey
