// The OMPL planners in the Figure-1 workcell: a free query, a detour around a box, every
// selectable planner, seeded reproducibility (in this process and in a fresh one), a held part
// honoured, start/goal in collision, limits, the time limit, bad input. Every returned path is
// re-checked here densely (1 mm Cartesian steps), independently of checkSegment.

#include "core/planning/ompl_planner.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <sstream>

#include "core/common/error.hpp"
#include "core/robot/ik.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kDenseStep = 0.001;  // metres: the independent re-check's Cartesian step

Eigen::VectorXd joints(std::initializer_list<double> values) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double v : values) q[i++] = v;
  return q;
}

Eigen::VectorXd homeOf(const Scene& scene) {
  return Eigen::Map<const Eigen::VectorXd>(scene.robot.home.data(),
                                           static_cast<Eigen::Index>(scene.robot.home.size()));
}

// Every segment cut so that no point moves more than 1 mm between checked configurations.
::testing::AssertionResult denseFree(const CollisionWorld& world, const MotionRequest& request,
                                     const std::vector<Eigen::VectorXd>& path) {
  if (path.size() < 2) return ::testing::AssertionFailure() << "path of " << path.size();
  if (path.front() != request.start) return ::testing::AssertionFailure() << "bad first point";
  if (path.back() != request.goal) return ::testing::AssertionFailure() << "bad last point";
  CollisionQuery query;
  query.ignore_bodies = request.ignore_bodies;
  for (size_t i = 1; i < path.size(); ++i) {
    const Eigen::VectorXd& a = path[i - 1];
    const Eigen::VectorXd& b = path[i];
    if (!world.arm().withinLimits(a) || !world.arm().withinLimits(b)) {
      return ::testing::AssertionFailure() << "segment " << i << " leaves the joint limits";
    }
    const int n = std::max(
        1, static_cast<int>(std::ceil(world.displacementBound(a, b, request.held) / kDenseStep)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::VectorXd q = a + (static_cast<double>(k) / n) * (b - a);
      const CollisionReport report = world.check(q, request.opening, request.held, query);
      if (report.collision) {
        return ::testing::AssertionFailure()
               << "segment " << i << " collides at " << k << "/" << n << ": "
               << report.pairs.front().first << " / " << report.pairs.front().second;
      }
    }
  }
  return ::testing::AssertionSuccess();
}

bool segmentFree(const CollisionWorld& world, const MotionRequest& request) {
  CollisionQuery query;
  query.ignore_bodies = request.ignore_bodies;
  const double bound = world.displacementBound(request.start, request.goal, request.held);
  const int n = std::max(1, static_cast<int>(std::ceil(bound / kDenseStep)));
  for (int k = 0; k <= n; ++k) {
    const Eigen::VectorXd q =
        request.start + (static_cast<double>(k) / n) * (request.goal - request.start);
    if (world.check(q, request.opening, request.held, query).collision) return false;
  }
  return true;
}

std::string pathText(const std::vector<Eigen::VectorXd>& path) {
  std::ostringstream out;
  out.precision(17);
  for (const Eigen::VectorXd& q : path) {
    for (Eigen::Index i = 0; i < q.size(); ++i) out << q[i] << (i + 1 < q.size() ? "," : ";");
  }
  return out.str();
}

double stat(const MotionResult& result, const std::string& name) {
  for (const auto& [key, value] : result.stats) {
    if (key == name) return value;
  }
  return std::nan("");
}

// The workcell, and the workcell with a block in the arm's way.
class OmplPlanner : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new Scene(loadScene(test::modelPath("scenes/figure1.scene.json")));
    world_ = new CollisionWorld(makeCollisionWorld(*scene_));
    Scene boxed = *scene_;
    // Where the gripper is halfway through the swing of detourRequest().
    const Pose middle = world_->arm().toolPose(detourMiddle());
    test::addBox(boxed, "block", BodyRole::Obstacle, Eigen::Vector3d(0.2, 0.2, 0.2),
                 Pose(Eigen::Translation3d(middle.translation())));
    boxed_world_ = new CollisionWorld(makeCollisionWorld(boxed));
  }
  static void TearDownTestSuite() {
    delete boxed_world_;
    delete world_;
    delete scene_;
  }

  // A move of every joint with nothing in the way.
  static MotionRequest freeRequest() {
    MotionRequest request;
    request.start = homeOf(*scene_);
    request.goal = request.start + joints({0.5, -0.2, 0.3, 0.4, -0.3, 0.6});
    request.time_limit_s = 10.0;
    return request;
  }

  // The arm reaching out sideways, swung about the base through the block.
  static Eigen::VectorXd detourMiddle() { return joints({0.0, 0.5, -2.0, 0.0, 0.5, 0.0}); }
  static MotionRequest detourRequest() {
    MotionRequest request;
    request.start = detourMiddle();
    request.start[0] = -0.9;
    request.goal = detourMiddle();
    request.goal[0] = 0.9;
    // Reproducible only when each run ends with a solution, not at the limit.
    request.time_limit_s = 10.0 * test::timeScale();
    return request;
  }

  static Scene* scene_;
  static CollisionWorld* world_;
  static CollisionWorld* boxed_world_;
};

Scene* OmplPlanner::scene_ = nullptr;
CollisionWorld* OmplPlanner::world_ = nullptr;
CollisionWorld* OmplPlanner::boxed_world_ = nullptr;

TEST_F(OmplPlanner, NamesListRrtConnectFirst) {
  const std::vector<std::string> names = omplPlannerNames();
  ASSERT_GE(names.size(), 13u);
  EXPECT_EQ(names.front(), "RRTConnect");
  EXPECT_EQ(OmplOptions{}.planner, "RRTConnect");
  for (const char* name : {"RRT", "RRTstar", "PRM", "LazyPRM", "KPIECE1", "BKPIECE1", "LBKPIECE1",
                           "EST", "BiEST", "SBL", "STRIDE", "PDST"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  }
}

TEST_F(OmplPlanner, FreeQueryIsSolved) {
  const MotionRequest request = freeRequest();
  ASSERT_TRUE(segmentFree(*world_, request));
  const MotionResult result = planOmpl(*world_, request);
  ASSERT_TRUE(result.solved()) << result.stage.reason;
  EXPECT_EQ(result.planner, "ompl:RRTConnect");
  EXPECT_TRUE(result.stage.reason.empty());
  EXPECT_TRUE(denseFree(*world_, request, result.path));
  EXPECT_GT(result.stage.timing.total_ms, 0.0);
  EXPECT_GT(stat(result, "collision_checks"), 0.0);
  EXPECT_GT(stat(result, "segment_checks"), 0.0);
  EXPECT_GT(stat(result, "samples"), 0.0);
  EXPECT_LE(stat(result, "waypoints"), stat(result, "waypoints_raw"));
  EXPECT_EQ(stat(result, "waypoints"), static_cast<double>(result.path.size()));
}

TEST_F(OmplPlanner, SimplificationOnlyShortensThePlannersPath) {
  const MotionRequest request = detourRequest();
  OmplOptions raw_options;
  raw_options.simplify = false;
  const MotionResult raw = planOmpl(*boxed_world_, request, raw_options);
  const MotionResult simplified = planOmpl(*boxed_world_, request);
  ASSERT_TRUE(raw.solved() && simplified.solved()) << raw.stage.reason << simplified.stage.reason;
  // Same seed, same search: the simplifier starts from the raw path.
  EXPECT_EQ(stat(simplified, "waypoints_raw"), static_cast<double>(raw.path.size()));
  EXPECT_LE(jointPathLength(simplified.path), jointPathLength(raw.path) + 1e-9);
  EXPECT_TRUE(denseFree(*boxed_world_, request, raw.path));
  EXPECT_TRUE(denseFree(*boxed_world_, request, simplified.path));
}

TEST_F(OmplPlanner, StartEqualToGoalIsSolved) {
  MotionRequest request = freeRequest();
  request.goal = request.start;
  const MotionResult result = planOmpl(*world_, request);
  ASSERT_TRUE(result.solved()) << result.stage.reason;
  ASSERT_GE(result.path.size(), 2u);
  EXPECT_EQ(result.path.front(), request.start);
  EXPECT_EQ(result.path.back(), request.goal);
  EXPECT_NEAR(jointPathLength(result.path), 0.0, 1e-12);
}

TEST_F(OmplPlanner, DirectSegmentIsTriedFirstWhenAsked) {
  const MotionRequest request = freeRequest();
  OmplOptions options;
  options.try_direct = true;
  const MotionResult result = planOmpl(*world_, request, options);
  ASSERT_TRUE(result.solved()) << result.stage.reason;
  ASSERT_EQ(result.path.size(), 2u);
  EXPECT_EQ(stat(result, "direct"), 1.0);
  EXPECT_TRUE(denseFree(*world_, request, result.path));
  // Not with the block in the way.
  const MotionResult detour = planOmpl(*boxed_world_, detourRequest(), options);
  ASSERT_TRUE(detour.solved()) << detour.stage.reason;
  EXPECT_TRUE(std::isnan(stat(detour, "direct")));
  EXPECT_GT(detour.path.size(), 2u);
}

TEST_F(OmplPlanner, DetourAroundABlock) {
  const MotionRequest request = detourRequest();
  ASSERT_FALSE(boxed_world_->check(request.start, request.opening).collision);
  ASSERT_FALSE(boxed_world_->check(request.goal, request.opening).collision);
  ASSERT_TRUE(boxed_world_->check(detourMiddle(), request.opening).collision);
  ASSERT_TRUE(segmentFree(*world_, request));  // only the block is in the way
  const MotionResult result = planOmpl(*boxed_world_, request);
  ASSERT_TRUE(result.solved()) << result.stage.reason;
  EXPECT_GT(result.path.size(), 2u);
  EXPECT_TRUE(denseFree(*boxed_world_, request, result.path));
  EXPECT_GT(jointPathLength(result.path), (request.goal - request.start).norm());
}

// Each planner around the block (a few tenths of a second at most), three times: seed 3,
// seed 4, seed 3 again.
TEST_F(OmplPlanner, EverySelectablePlannerSolvesADetourReproducibly) {
  const MotionRequest request = detourRequest();
  for (const std::string& name : omplPlannerNames()) {
    SCOPED_TRACE(name);
    OmplOptions options;
    options.planner = name;
    options.simplify = false;  // the planner's own path, which depends on every sample
    MotionRequest first = request;
    first.seed = 3;
    MotionRequest other = request;
    other.seed = 4;
    const MotionResult a = planOmpl(*boxed_world_, first, options);
    const MotionResult b = planOmpl(*boxed_world_, other, options);
    const MotionResult c = planOmpl(*boxed_world_, first, options);
    ASSERT_TRUE(a.solved()) << a.stage.reason;
    ASSERT_TRUE(b.solved()) << b.stage.reason;
    ASSERT_TRUE(c.solved()) << c.stage.reason;
    EXPECT_EQ(a.planner, "ompl:" + name);
    EXPECT_TRUE(denseFree(*boxed_world_, request, a.path));
    EXPECT_TRUE(denseFree(*boxed_world_, request, b.path));
    // PRM grows its roadmap while another thread searches it: not reproducible (documented).
    if (name != "PRM") {
      EXPECT_EQ(pathText(a.path), pathText(c.path));
      EXPECT_NE(pathText(a.path), pathText(b.path));
    }
  }
}

TEST_F(OmplPlanner, SameSeedSamePathDifferentSeedDifferentPath) {
  MotionRequest request = detourRequest();
  request.seed = 7;
  const MotionResult a = planOmpl(*boxed_world_, request);
  request.seed = 8;
  const MotionResult b = planOmpl(*boxed_world_, request);
  request.seed = 7;
  const MotionResult c = planOmpl(*boxed_world_, request);
  ASSERT_TRUE(a.solved() && b.solved() && c.solved())
      << a.stage.reason << b.stage.reason << c.stage.reason;
  EXPECT_EQ(pathText(a.path), pathText(c.path));
  EXPECT_NE(pathText(a.path), pathText(b.path));
  EXPECT_EQ(stat(a, "collision_checks"), stat(c, "collision_checks"));
  EXPECT_TRUE(denseFree(*boxed_world_, request, b.path));
}

// Run again in a child process (the same test, told so by the environment) that plans the
// seed-7 detour first thing; this process plans other queries before.
TEST_F(OmplPlanner, SameSeedSamePathInAFreshProcess) {
  MotionRequest request = detourRequest();
  request.seed = 7;
  if (std::getenv("HANDEY_OMPL_CHILD") != nullptr) {
    const MotionResult result = planOmpl(*boxed_world_, request);
    std::printf("PATH %s\n", result.solved() ? pathText(result.path).c_str() : "none");
    return;
  }
  OmplOptions kpiece;
  kpiece.planner = "KPIECE1";
  MotionRequest other = freeRequest();
  other.seed = 99;
  ASSERT_TRUE(planOmpl(*world_, other, kpiece).solved());
  ASSERT_TRUE(planOmpl(*world_, other).solved());
  const MotionResult here = planOmpl(*boxed_world_, request);
  ASSERT_TRUE(here.solved()) << here.stage.reason;

  char exe[4096] = {0};
  ASSERT_GT(readlink("/proc/self/exe", exe, sizeof exe - 1), 0);
  const std::string command = std::string("HANDEY_OMPL_CHILD=1 '") + exe +
                              "' --gtest_filter=OmplPlanner.SameSeedSamePathInAFreshProcess";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[4096];
  while (size_t n = std::fread(buffer, 1, sizeof buffer, pipe.get())) output.append(buffer, n);
  const size_t at = output.find("PATH ");
  ASSERT_NE(at, std::string::npos) << output;
  const std::string child = output.substr(at + 5, output.find('\n', at) - at - 5);
  EXPECT_EQ(child, pathText(here.path));
}

TEST_F(OmplPlanner, HeldPartIsHonoured) {
  // A held at the grasp of models/README.md, 2 cm nearer its top (so that it hangs well below
  // the fingers), carried 15 cm above the table towards the regrasp area, over a low wall
  // that the empty gripper clears and A does not.
  const Eigen::VectorXd grasp = joints({0.230, 0.227, -3.116, 0.000, -0.253, -0.270});
  const Pose tool_at_grasp = world_->arm().toolPose(grasp);
  Pose a_world = scene_->body("A").pose;
  a_world.translation().z() -= 0.02;
  const HeldPart held{"A", tool_at_grasp.inverse() * a_world};
  const double opening = 0.04;

  const IkSolverPtr ik = IkSolver::create(world_->armPtr());
  auto nearest = [&](const Pose& tool) {
    const IkSolutions solutions = ik->solve(tool);
    EXPECT_TRUE(solutions.ok()) << solutions.reason;
    Eigen::VectorXd best = grasp;
    double best_distance = std::numeric_limits<double>::infinity();
    for (const IkJoints& q : solutions.solutions) {
      if ((Eigen::VectorXd(q) - grasp).norm() < best_distance) {
        best_distance = (Eigen::VectorXd(q) - grasp).norm();
        best = q;
      }
    }
    return best;
  };
  Pose lifted = tool_at_grasp;
  lifted.translation().z() += 0.15;
  Pose over_regrasp = lifted;
  over_regrasp.translation() += Eigen::Vector3d(-0.1, -0.3, 0.0);

  MotionRequest request;
  request.start = nearest(lifted);
  request.goal = nearest(over_regrasp);
  request.opening = opening;
  request.held = held;
  request.time_limit_s = 10.0;

  // The wall across the straight motion's midpoint, its top halfway between the lowest point
  // of the gripper and the lowest point of A there.
  const Eigen::VectorXd middle = 0.5 * (request.start + request.goal);
  const Pose tool = world_->arm().toolPose(middle);
  double gripper_low = std::numeric_limits<double>::infinity();
  for (const GripperBox& box : world_->gripper().boxes(opening)) {
    const Pose pose = tool * world_->gripper().mountPose() * box.pose;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d local(corner & 1 ? 0.5 : -0.5, corner & 2 ? 0.5 : -0.5,
                                  corner & 4 ? 0.5 : -0.5);
      gripper_low = std::min(gripper_low, (pose * local.cwiseProduct(box.size)).z());
    }
  }
  double part_low = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& v : scene_->body("A").geometry->vertices()) {
    part_low = std::min(part_low, (tool * held.in_tool * v).z());
  }
  ASSERT_GT(gripper_low - part_low, 0.01);
  const double top = 0.5 * (gripper_low + part_low);
  Scene walled = *scene_;
  const Eigen::Vector3d direction = world_->arm().toolPose(request.goal).translation() -
                                    world_->arm().toolPose(request.start).translation();
  const double yaw = std::atan2(direction.y(), direction.x());
  Pose wall_pose = Pose::Identity();
  wall_pose.translation() =
      Eigen::Vector3d(tool.translation().x(), tool.translation().y(), 0.5 * top);
  wall_pose.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  test::addBox(walled, "wall", BodyRole::Obstacle, Eigen::Vector3d(0.03, 0.3, top), wall_pose);
  const CollisionWorld world = makeCollisionWorld(walled);

  MotionRequest empty = request;
  empty.held.reset();
  ASSERT_FALSE(world.check(request.start, opening, held).collision);
  ASSERT_FALSE(world.check(request.goal, opening, held).collision);
  ASSERT_TRUE(segmentFree(world, empty));     // the empty gripper passes over the wall
  ASSERT_FALSE(segmentFree(world, request));  // A does not

  const MotionResult result = planOmpl(world, request);
  ASSERT_TRUE(result.solved()) << result.stage.reason;
  EXPECT_TRUE(denseFree(world, request, result.path));
  EXPECT_GT(result.path.size(), 2u);
}

TEST_F(OmplPlanner, StartOrGoalInCollisionNamesThePair) {
  MotionRequest request = detourRequest();
  request.start = detourMiddle();
  const MotionResult start = planOmpl(*boxed_world_, request);
  EXPECT_EQ(start.status, MotionStatus::StartInCollision);
  EXPECT_EQ(start.colliding_pair.second, "block");
  EXPECT_NE(start.stage.reason.find("block"), std::string::npos) << start.stage.reason;
  EXPECT_TRUE(start.path.empty());

  request = detourRequest();
  request.goal = detourMiddle();
  const MotionResult goal = planOmpl(*boxed_world_, request);
  EXPECT_EQ(goal.status, MotionStatus::GoalInCollision);
  EXPECT_EQ(goal.colliding_pair.second, "block");
  // Unless the block is left out.
  request.ignore_bodies = {"block"};
  const MotionResult ignored = planOmpl(*boxed_world_, request);
  ASSERT_TRUE(ignored.solved()) << ignored.stage.reason;
  EXPECT_TRUE(denseFree(*boxed_world_, request, ignored.path));
}

TEST_F(OmplPlanner, OutOfLimitsNamesTheJoint) {
  MotionRequest request = freeRequest();
  request.goal[1] = 4.5;  // joint2 goes to 3.93
  const MotionResult result = planOmpl(*world_, request);
  EXPECT_EQ(result.status, MotionStatus::OutOfLimits);
  EXPECT_NE(result.stage.reason.find("goal"), std::string::npos) << result.stage.reason;
  EXPECT_NE(result.stage.reason.find(world_->arm().joints()[1].name), std::string::npos)
      << result.stage.reason;
}

TEST_F(OmplPlanner, ExhaustedTimeLimitIsNoPath) {
  MotionRequest request = detourRequest();
  request.time_limit_s = 1e-6;
  const MotionResult result = planOmpl(*boxed_world_, request);
  EXPECT_EQ(result.status, MotionStatus::NoPath);
  EXPECT_EQ(result.stage.reason, "no path found within 1e-06 s by ompl:RRTConnect");
  EXPECT_TRUE(result.path.empty());
}

TEST_F(OmplPlanner, CancelStopsTheSearch) {
  OmplOptions options;
  options.cancelled = [] { return true; };
  const MotionResult result = planOmpl(*boxed_world_, detourRequest(), options);
  EXPECT_EQ(result.status, MotionStatus::NoPath);
  EXPECT_EQ(result.stage.reason, "cancelled");
  EXPECT_EQ(result.stage.status, StageStatus::Cancelled);
}

// The request's stop is read inside the search (OMPL's termination condition), not only
// before it: a token raised at the first evaluation of that condition ends the search there,
// as Cancelled; a passed deadline is a Timeout; the planner's own budget running out is no
// solution, kept apart from both.
TEST_F(OmplPlanner, TheCallersStopEndsTheSearchApartFromItsOwnBudget) {
  std::atomic<bool> cancel{false};
  OmplOptions options;
  int evaluations = 0;
  options.cancelled = [&] {
    if (++evaluations == 1) cancel = true;
    return false;
  };
  MotionRequest request = detourRequest();
  request.time_limit_s = 60.0;
  request.stop = StopCondition::after(0.0, &cancel);
  const MotionResult cancelled = planOmpl(*boxed_world_, request, options);
  EXPECT_EQ(cancelled.status, MotionStatus::NoPath);
  EXPECT_EQ(cancelled.stage.status, StageStatus::Cancelled);
  EXPECT_GE(evaluations, 1);

  request.stop = StopCondition(StopCondition::Clock::now());
  const MotionResult late = planOmpl(*boxed_world_, request);
  EXPECT_EQ(late.stage.status, StageStatus::Timeout);
  EXPECT_EQ(late.stage.reason, "the caller's deadline passed first");

  request.stop = StopCondition();
  request.time_limit_s = 1e-6;
  const MotionResult own = planOmpl(*boxed_world_, request);
  EXPECT_EQ(own.status, MotionStatus::NoPath);
  EXPECT_EQ(own.stage.status, StageStatus::NoSolution);

  request.time_limit_s = 5.0;
  const MotionResult solved = planOmpl(*boxed_world_, request);
  ASSERT_TRUE(solved.solved()) << solved.stage.reason;
  EXPECT_EQ(solved.stage.status, StageStatus::Ok);
  EXPECT_TRUE(solved.stage.reason.empty());
  EXPECT_GT(solved.stage.timing.total_ms, 0.0);
}

TEST_F(OmplPlanner, RangeBoundsEveryStep) {
  OmplOptions options;
  options.range = 0.05;
  options.simplify = false;
  const MotionRequest request = freeRequest();
  const MotionResult result = planOmpl(*world_, request, options);
  ASSERT_TRUE(result.solved()) << result.stage.reason;
  EXPECT_GE(result.path.size(), static_cast<size_t>((request.goal - request.start).norm() / 0.05));
  for (size_t i = 1; i < result.path.size(); ++i) {
    EXPECT_LE((result.path[i] - result.path[i - 1]).norm(), 0.05 + 1e-9) << i;
  }
}

TEST_F(OmplPlanner, BadInputIsAnInputError) {
  OmplOptions options;
  options.planner = "Nope";
  test::expectError([&] { planOmpl(*world_, freeRequest(), options); }, "", "planner", "'Nope'");
  test::expectError([&] { planOmpl(*world_, freeRequest(), options); }, "", "planner",
                    "RRTConnect, RRT, RRTstar");
  MotionRequest request = freeRequest();
  request.start = joints({0.0, 1.0});
  test::expectError([&] { planOmpl(*world_, request); }, "", "start", "6 joint values");
  request = freeRequest();
  request.goal[2] = std::nan("");
  test::expectError([&] { planOmpl(*world_, request); }, "", "goal", "finite");
  request = freeRequest();
  request.time_limit_s = 0.0;
  test::expectError([&] { planOmpl(*world_, request); }, "", "time_limit_s", "positive");
  request = freeRequest();
  request.held = HeldPart{"nope", Pose::Identity()};
  EXPECT_THROW(planOmpl(*world_, request), InputError);
  options = OmplOptions{};
  options.range = -1.0;
  test::expectError([&] { planOmpl(*world_, freeRequest(), options); }, "", "range", "-1");
}

}  // namespace
}  // namespace handey
