#include "core/planning/motion_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/motion_checks.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Eigen::VectorXd joints(std::initializer_list<double> values) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(values.size()));
  int i = 0;
  for (double v : values) q[i++] = v;
  return q;
}

Eigen::VectorXd home() { return joints({0.0, 1.5707963267948966, -1.5707963267948966, 0, 0, 0}); }
Eigen::VectorXd away() { return joints({1.0, 1.2, -1.0, 0.2, 1.2, 0.5}); }
// Reaching over the table, the hand 0.51 m above it, at two angles of the first joint.
Eigen::VectorXd overTableA() { return joints({0.23, 0.6, -2.6, 0, -0.25, -0.27}); }
Eigen::VectorXd overTableB() { return joints({-0.8, 0.6, -2.6, 0, -0.25, -0.27}); }

class MotionPlannerTest : public ::testing::Test {
 protected:
  void SetUp() override { scene_ = loadScene(test::modelPath("scenes/figure1.scene.json")); }
  CollisionWorld world() const { return makeCollisionWorld(scene_); }
  MotionRequest request(const Eigen::VectorXd& from, const Eigen::VectorXd& to) const {
    MotionRequest r;
    r.start = from;
    r.goal = to;
    return r;
  }
  // A box around the tool at the middle of the straight segment overTableA -> overTableB, so
  // that the straight segment collides while both ends stay free.
  void blockTheStraightSegment() {
    const CollisionWorld w = world();
    const Eigen::VectorXd mid = 0.5 * (overTableA() + overTableB());
    const Eigen::Vector3d tool = w.arm().toolPose(mid).translation();
    test::addBox(scene_, "block", BodyRole::Obstacle, Eigen::Vector3d(0.12, 0.12, 0.12),
                 test::translation(tool.x(), tool.y(), tool.z()));
  }
  Scene scene_;
};

TEST_F(MotionPlannerTest, AFreeStraightLineIsOneSegmentTimedWithinTheLimits) {
  const CollisionWorld w = world();
  const MotionRequest r = request(home(), away());
  const PlannedMotion m = planMotion(w, r);
  ASSERT_TRUE(m.result.solved()) << m.result.stage.reason;
  EXPECT_EQ(m.result.planner, "handey");
  ASSERT_EQ(m.result.path.size(), 2u);
  test::expectDenselyFree(w, r, m.result.path);
  // Timed: the slowest joint at its velocity limit cannot be faster than distance / v_max.
  const Eigen::VectorXd v = velocityLimits(w.arm());
  const double lower = ((away() - home()).cwiseAbs().array() / v.array()).maxCoeff();
  EXPECT_GT(m.duration_s(), lower);
  EXPECT_TRUE(m.timed.at(m.duration_s()).isApprox(away(), 1e-9));
  EXPECT_TRUE(m.timed.at(0.0).isApprox(home(), 1e-9));
}

TEST_F(MotionPlannerTest, AnObstacleOnTheStraightLineIsAvoided) {
  blockTheStraightSegment();
  const CollisionWorld w = world();
  const MotionRequest r = request(overTableA(), overTableB());
  ASSERT_FALSE(w.check(overTableA(), r.opening).collision);
  ASSERT_FALSE(w.check(overTableB(), r.opening).collision);
  ASSERT_TRUE(w.checkSegment(overTableA(), overTableB(), r.opening).collision);
  for (const std::string planner : {"handey", "ompl:RRTConnect"}) {
    MotionOptions options;
    options.planner = planner;
    const PlannedMotion m = planMotion(w, r, options);
    ASSERT_TRUE(m.result.solved()) << planner << ": " << m.result.stage.reason;
    EXPECT_GT(m.result.path.size(), 2u) << planner;
    test::expectDenselyFree(w, r, m.result.path);
    EXPECT_GT(m.duration_s(), 0.0);
    EXPECT_EQ(m.timed.times.size(), m.result.path.size());
  }
}

TEST_F(MotionPlannerTest, TheFinalCheckSamplesAtTheResolutionAsked) {
  blockTheStraightSegment();
  const CollisionWorld w = world();
  const MotionRequest r = request(overTableA(), overTableB());
  const std::vector<Eigen::VectorXd> straight{overTableA(), overTableB()};
  // At the request's 5 mm the block is found; with one step (both ends, free) it is missed.
  EXPECT_EQ(firstCollidingSegment(w, straight, r), 0);
  EXPECT_EQ(firstCollidingSegment(w, straight, r, nullptr, 100.0), -1);
  SegmentReport bad;
  EXPECT_EQ(firstCollidingSegment(w, straight, r, &bad, 0.002), 0);
  EXPECT_TRUE(bad.collision);
  EXPECT_GE(bad.steps, static_cast<int>(std::ceil(bad.displacement_bound / 0.002)));
}

TEST_F(MotionPlannerTest, AFallbackPathFailingTheFinalCheckIsPlannedAgainOnAnotherSeed) {
  // Planners whose own checks are one step long (only the ends of a motion, both free) join
  // the two ends through the block; the final check at 5 mm finds it every time.
  blockTheStraightSegment();
  const CollisionWorld w = world();
  MotionRequest r = request(overTableA(), overTableB());
  r.resolution = 100.0;
  r.time_limit_s = 30.0;
  MotionOptions options;
  options.final_resolution = 0.005;
  options.fallback = "ompl:RRTConnect";
  const PlannedMotion m = planMotion(w, r, options);
  EXPECT_FALSE(m.result.solved());
  ASSERT_EQ(m.attempts.size(), 5u);  // the 3+3 planner, the fallback and its three retries
  EXPECT_EQ(m.attempts[0].planner, "handey");
  for (size_t k = 0; k < m.attempts.size(); ++k) {
    if (k > 0) EXPECT_EQ(m.attempts[k].planner, "ompl:RRTConnect");
    EXPECT_NE(m.attempts[k].stage.reason.find("failed the final check"), std::string::npos)
        << m.attempts[k].stage.reason;
  }
  // With the planners checking at the final check's resolution, the path is found and free.
  r.resolution = 0.005;
  const PlannedMotion fine = planMotion(w, r, options);
  ASSERT_TRUE(fine.result.solved()) << fine.result.stage.reason;
  test::expectDenselyFree(w, r, fine.result.path);
}

TEST_F(MotionPlannerTest, StartOrGoalInCollisionIsNamedWithThePair) {
  // The arm folded into the table.
  const Eigen::VectorXd folded = joints({0.0, -0.7853981633974483, -1.5707963267948966, 0, 0, 0});
  const CollisionWorld w = world();
  const PlannedMotion from = planMotion(w, request(folded, away()));
  EXPECT_EQ(from.result.status, MotionStatus::StartInCollision);
  EXPECT_FALSE(from.result.colliding_pair.first.empty());
  EXPECT_NE(from.result.stage.reason.find("start"), std::string::npos);
  EXPECT_TRUE(from.result.path.empty());
  const PlannedMotion to = planMotion(w, request(home(), folded));
  EXPECT_EQ(to.result.status, MotionStatus::GoalInCollision);
  EXPECT_NE(to.result.stage.reason.find(to.result.colliding_pair.second), std::string::npos);
}

TEST_F(MotionPlannerTest, AHeldPartCanMakeAPossibleMotionImpossible) {
  // A held as grasped on the table (jaws around it), carried over the table; at the goal a
  // small post sits where the held A would be (inside it, clear of the fingers).
  const Eigen::VectorXd grasp = joints({0.230, 0.227, -3.116, 0.000, -0.253, -0.270});
  CollisionWorld probe = world();
  const Pose in_tool = probe.arm().toolPose(grasp).inverse() * scene_.body("A").pose;
  const Pose a_at_goal = probe.arm().toolPose(overTableB()) * in_tool;
  const Eigen::Vector3d c = a_at_goal * scene_.body("A").geometry->centerOfMass();
  test::addBox(scene_, "post", BodyRole::Obstacle, Eigen::Vector3d(0.01, 0.01, 0.01),
               test::translation(c.x(), c.y(), c.z()));
  const CollisionWorld w = world();
  MotionRequest r = request(overTableA(), overTableB());
  r.opening = 0.04;
  ASSERT_TRUE(planMotion(w, r).result.solved()) << "without the part the motion is possible";
  r.held = HeldPart{"A", in_tool};
  ASSERT_FALSE(w.check(overTableA(), r.opening, r.held).collision);
  const PlannedMotion m = planMotion(w, r);
  EXPECT_EQ(m.result.status, MotionStatus::GoalInCollision);
  EXPECT_EQ(m.result.colliding_pair.first, "A");
  EXPECT_EQ(m.result.colliding_pair.second, "post");
  // Carried to a goal short of the post, the part is checked all along the path.
  r.goal = 0.5 * (overTableA() + overTableB());
  const PlannedMotion carried = planMotion(w, r);
  ASSERT_TRUE(carried.result.solved()) << carried.result.stage.reason;
  test::expectDenselyFree(w, r, carried.result.path);
}

TEST_F(MotionPlannerTest, SeededRunsGiveIdenticalPaths) {
  blockTheStraightSegment();
  const CollisionWorld w = world();
  for (const std::string planner : {"handey", "ompl:RRTConnect"}) {
    MotionOptions options;
    options.planner = planner;
    MotionRequest r = request(overTableA(), overTableB());
    r.seed = 11;
    const PlannedMotion a = planMotion(w, r, options);
    const PlannedMotion b = planMotion(w, r, options);
    ASSERT_TRUE(a.result.solved() && b.result.solved()) << planner;
    ASSERT_EQ(a.result.path.size(), b.result.path.size()) << planner;
    for (size_t k = 0; k < a.result.path.size(); ++k) {
      EXPECT_EQ(a.result.path[k], b.result.path[k]) << planner << " waypoint " << k;
    }
  }
}

TEST_F(MotionPlannerTest, BadInputNamesTheField) {
  const CollisionWorld w = world();
  const auto plan = [&](const MotionRequest& r, const MotionOptions& o = {}) {
    return [&w, r, o] { planMotion(w, r, o); };
  };
  test::expectError(plan(request(joints({0, 1, 2}), away())), "", "start",
                    "expected 6 joint values");
  Eigen::VectorXd nan = away();
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  test::expectError(plan(request(home(), nan)), "", "goal[3]", "not finite");
  Eigen::VectorXd outside = away();
  outside[1] = w.arm().joints()[1].upper + 0.1;
  test::expectError(plan(request(home(), outside)), "", "goal[1]", "outside its limits");
  MotionOptions unknown;
  unknown.planner = "ompl:NoSuchPlanner";
  test::expectError(plan(request(home(), away()), unknown), "", "planner", "ompl:RRTConnect");
  MotionOptions bad_final;
  bad_final.final_resolution = std::numeric_limits<double>::quiet_NaN();
  test::expectError(plan(request(home(), away()), bad_final), "", "final_resolution", "positive");
  MotionRequest no_time = request(home(), away());
  no_time.time_limit_s = 0.0;
  test::expectError(plan(no_time), "", "time_limit", "positive");
}

TEST(MotionCli, PrintsThePathItsDurationAndPlanner) {
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  const test::CliResult ok = test::runCli(
      "motion --scene " + scene + " --from 0,1.5707963,-1.5707963,0,0,0 --to 1,1.2,-1,0.2,1.2,0.5");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const nlohmann::json j = nlohmann::json::parse(ok.out);
  EXPECT_EQ(j.at("status"), "solved");
  EXPECT_EQ(j.at("planner"), "handey");
  EXPECT_GE(j.at("path").size(), 2u);
  EXPECT_EQ(j.at("path").at(0).size(), 6u);
  EXPECT_GT(j.at("duration_s").get<double>(), 0.0);
  EXPECT_GE(j.at("time_ms").get<double>(), 0.0);
  EXPECT_EQ(j.at("reason"), "");

  const test::CliResult folded = test::runCli(
      "motion --scene " + scene + " --from 0,-0.785,-1.57,0,0,0 --to 1,1.2,-1,0.2,1.2,0.5");
  EXPECT_EQ(folded.exit_code, 1) << folded.err;
  const nlohmann::json f = nlohmann::json::parse(folded.out);
  EXPECT_EQ(f.at("status"), "start_in_collision");
  EXPECT_EQ(f.at("colliding_pair").size(), 2u);
}

TEST(MotionCli, BadInputExitsTwoNamingTheOption) {
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  const std::string to = " --to 1,1.2,-1,0.2,1.2,0.5";
  struct Case {
    std::string args, text;
  };
  for (const Case& c : std::vector<Case>{
           {" --from 0,1.57,-1.57,0,0" + to, "--from"},
           {" --from 0,1.57,-1.57,0,nan,0" + to, "--from"},
           {" --from 0,1.57,-1.57,0,0,9" + to, "outside its limits"},
           {" --from 0,1.57,-1.57,0,0,0" + to + " --planner ompl:Nope", "unknown planner"},
           {" --from 0,1.57,-1.57,0,0,0" + to + " --time-limit -1", "--time-limit"},
           {" --from 0,1.57,-1.57,0,0,0" + to + " --held table", "--held"},
       }) {
    const test::CliResult r = test::runCli("motion --scene " + scene + c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.text), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_TRUE(r.out.empty()) << c.args;
  }
}

TEST(MotionCli, BenchMotionRejectsBadInput) {
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  const std::string dir = test::tempDir();
  // A MotionBenchMaker folder without its robot, whose one scene is not YAML.
  std::filesystem::create_directories(dir + "/problems/s_ur5");
  std::ofstream(dir + "/problems/s_ur5/scene0001.yaml") << "world: [unclosed\n";
  std::ofstream(dir + "/problems/s_ur5/request0001.yaml") << "start_state: {}\n";
  struct Case {
    std::string args, text;
  };
  for (const Case& c : std::vector<Case>{
           {"bench motion --mbm " + dir + "/absent", "absent"},
           {"bench motion --mbm " + dir, "ur5.urdf"},  // the robot is read first
           {"bench motion --scene " + scene + " --count 2 --planners handey,rrt", "--planners"},
           {"bench motion --scene " + scene + " --count 2 --time-limit 0", "--time-limit"},
       }) {
    const test::CliResult r = test::runCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.text), std::string::npos) << c.args << "\n" << r.err;
  }
}

}  // namespace
}  // namespace handey
