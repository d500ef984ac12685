// The MotionBenchMaker UR5 problems (../shared/data/motion/mbm_ur5) read into our world:
// listing, primitives against values read by hand from the YAML, start and goal by joint
// name, and the start and goal of every problem free in our collision world.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <set>

#include "bench/mbm_import.hpp"
#include "bench/motion_bench.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

const MbmProblemRef& findRef(const std::vector<MbmProblemRef>& refs, const std::string& scenario,
                             int index) {
  for (const MbmProblemRef& r : refs) {
    if (r.scenario == scenario && r.index == index) return r;
  }
  throw std::runtime_error("no problem " + scenario + "/" + std::to_string(index));
}

const MbmPrimitive& findPrimitive(const MbmProblem& p, const std::string& object) {
  for (const MbmPrimitive& m : p.primitives) {
    if (m.object == object) return m;
  }
  throw std::runtime_error("no object " + object);
}

Eigen::Matrix3d rotZ(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).matrix();
}

TEST(MbmData, ListingGives700ProblemsInSevenScenarios) {
  HANDEY_SHARED_DATA_OR_SKIP(dir, "motion/mbm_ur5/problems.tar.bz2");
  const std::string mbm = std::filesystem::path(dir).parent_path().string();
  const std::vector<MbmProblemRef> refs = listMbmProblems(mbm);
  ASSERT_EQ(refs.size(), 700u);
  std::map<std::string, int> per_scenario;
  for (const MbmProblemRef& r : refs) {
    ++per_scenario[r.scenario];
    EXPECT_TRUE(std::filesystem::is_regular_file(r.scene_path)) << r.scene_path;
    EXPECT_TRUE(std::filesystem::is_regular_file(r.request_path)) << r.request_path;
  }
  EXPECT_EQ(per_scenario.size(), 7u);
  for (const auto& [name, n] : per_scenario) EXPECT_EQ(n, 100) << name;
  EXPECT_EQ(per_scenario.count("table_pick_ur5"), 1u);
  // Sorted by scenario, then index.
  for (std::size_t i = 1; i < refs.size(); ++i) {
    const bool ordered =
        refs[i - 1].scenario < refs[i].scenario ||
        (refs[i - 1].scenario == refs[i].scenario && refs[i - 1].index < refs[i].index);
    EXPECT_TRUE(ordered) << i;
  }
  EXPECT_EQ(refs.front().index, 1);
  // The archive is extracted outside the repository.
  EXPECT_EQ(refs.front().scene_path.find(HANDEY_SOURCE_DIR), std::string::npos)
      << refs.front().scene_path;
}

class MbmProblems : public ::testing::Test {
 protected:
  void SetUp() override {
    HANDEY_SHARED_DATA_OR_SKIP(archive, "motion/mbm_ur5/problems.tar.bz2");
    dir_ = std::filesystem::path(archive).parent_path().string();
    refs_ = listMbmProblems(dir_);
  }
  MbmProblem load(const std::string& scenario, int index) const {
    return loadMbmProblem(findRef(refs_, scenario, index), dir_);
  }
  std::string dir_;
  std::vector<MbmProblemRef> refs_;
};

TEST_F(MbmProblems, BoxAndCylinderWithoutObjectPose) {
  // bookshelf_small_ur5/scene0001.yaml: Can1 cylinder [0.14, 0.03] at (-0.64393, 0.89205,
  // 1.61949), quaternion [0, 0, 0.75728, 0.65309]; shelf_bottom box [1.2, 1, 0.04] at
  // (-0.21985, 1.05615, 1.53949), the same rotation about z.
  const MbmProblem p = load("bookshelf_small_ur5", 1);
  const double yaw = 2.0 * std::atan2(0.7572787937628964, 0.6530917458650147);

  const MbmPrimitive& can = findPrimitive(p, "Can1");
  EXPECT_EQ(can.type, MbmPrimitive::Type::Cylinder);
  EXPECT_TRUE(can.size.isApprox(Eigen::Vector3d(0.06, 0.06, 0.14), 1e-12));
  EXPECT_TRUE(can.pose.translation().isApprox(
      Eigen::Vector3d(-0.6439307018512813, 0.8920496511670782, 1.619494216899385), 1e-12));
  EXPECT_TRUE(can.pose.linear().isApprox(rotZ(yaw), 1e-9));
  const Body& can_body = p.scene.body(can.body);
  EXPECT_EQ(can_body.shape.kind, Shape::Kind::Mesh);
  EXPECT_TRUE(can_body.pose.isApprox(can.pose, 1e-12));
  ASSERT_TRUE(can_body.geometry);
  // The prism circumscribes the cylinder: 0.14 tall, every point of the true cylinder inside
  // (radius 0.03 in every direction, including mid-side), and no wider than needed.
  const Eigen::AlignedBox3d& bounds = can_body.geometry->bounds();
  EXPECT_NEAR(bounds.min().z(), -0.07, 1e-12);
  EXPECT_NEAR(bounds.max().z(), 0.07, 1e-12);
  for (int k = 0; k < 64; ++k) {
    const double a = 2.0 * kPi * k / 64.0;
    EXPECT_TRUE(can_body.geometry->contains(
        Eigen::Vector3d(0.0299 * std::cos(a), 0.0299 * std::sin(a), 0.069)));
  }
  for (const Eigen::Vector3d& v : can_body.geometry->vertices()) {
    EXPECT_NEAR(v.head<2>().norm(), 0.03 / std::cos(kPi / kMbmCylinderSides), 1e-12);
  }

  const MbmPrimitive& shelf = findPrimitive(p, "shelf_bottom");
  EXPECT_EQ(shelf.type, MbmPrimitive::Type::Box);
  const Body& shelf_body = p.scene.body(shelf.body);
  EXPECT_EQ(shelf_body.shape.kind, Shape::Kind::Box);
  EXPECT_TRUE(shelf_body.shape.box.isApprox(Eigen::Vector3d(1.2, 1.0, 0.04), 1e-12));
  EXPECT_TRUE(shelf_body.pose.translation().isApprox(
      Eigen::Vector3d(-0.2198469421066179, 1.056146777049241, 1.539494216899385), 1e-12));
  EXPECT_TRUE(shelf_body.pose.linear().isApprox(rotZ(yaw), 1e-9));
  EXPECT_EQ(p.scene.bodies().size(), 7u);
}

TEST_F(MbmProblems, ObjectPoseComposesWithPrimitivePose) {
  // table_pick_ur5/scene0001.yaml: Cube (box 0.25^3) has the object pose (-0.087919,
  // -0.089410, 0.087056) turned by [0, 0, 0.997453, 0.071325] and the primitive pose
  // (0.75, 0.4, 0.85): in the world, object x primitive = (-0.887203, -0.378624, 0.937056),
  // turned 171.82 degrees about z (computed by hand from the quaternion).
  const MbmProblem p = load("table_pick_ur5", 1);
  const MbmPrimitive& cube = findPrimitive(p, "Cube");
  EXPECT_EQ(cube.type, MbmPrimitive::Type::Box);
  EXPECT_TRUE(cube.size.isApprox(Eigen::Vector3d::Constant(0.25), 1e-12));
  EXPECT_TRUE(cube.pose.translation().isApprox(
      Eigen::Vector3d(-0.8872031080460996, -0.3786244663313213, 0.9370564117675865), 1e-9));
  EXPECT_TRUE(cube.pose.linear().isApprox(rotZ(171.81979511312468 * kPi / 180.0), 1e-9));
  // Can1: cylinder [0.12, 0.03] at object x primitive = (-0.904386, 0.015362, 0.887056).
  const MbmPrimitive& can = findPrimitive(p, "Can1");
  EXPECT_EQ(can.type, MbmPrimitive::Type::Cylinder);
  EXPECT_TRUE(can.size.isApprox(Eigen::Vector3d(0.06, 0.06, 0.12), 1e-12));
  EXPECT_TRUE(can.pose.translation().isApprox(
      Eigen::Vector3d(-0.9043856272726691, 0.015361931208232468, 0.8870564117675865), 1e-9));
  EXPECT_EQ(p.scene.bodies().size(), 12u);
}

TEST_F(MbmProblems, StartAndGoalByJointName) {
  const MbmProblem p = load("table_pick_ur5", 1);
  const CollisionWorld world = makeMbmWorld(p);
  const ArmModel& arm = world.arm();
  ASSERT_EQ(arm.dof(), 6);
  const std::vector<std::string> order = {"shoulder_pan_joint", "shoulder_lift_joint",
                                          "elbow_joint",        "wrist_1_joint",
                                          "wrist_2_joint",      "wrist_3_joint"};
  for (int j = 0; j < 6; ++j) EXPECT_EQ(arm.joints()[j].name, order[j]);
  Eigen::VectorXd start(6), goal(6);
  start << 1.57, -1.5707, 0, -1.5707, -1.57, 3.14;
  goal << 1.438775553350176, -0.6875404909857841, 1.43409606187095, -0.7445397051423589,
      1.589182367635896, -3.14159265;
  EXPECT_TRUE(p.start.isApprox(start, 1e-15));
  EXPECT_TRUE(p.goal.isApprox(goal, 1e-15));
  EXPECT_FALSE(p.options.with_gripper);
  EXPECT_FALSE(p.options.disabled_pairs.empty());
  // The matrix allows shoulder_link against base_link; the world never checks it.
  EXPECT_TRUE(world.isDisabled("base_link", "shoulder_link"));
}

TEST_F(MbmProblems, ArmIntoTheTableCollides) {
  // The goal of table_pick 1 reaches over the table to Can1; lifting the shoulder 0.5 rad more
  // drives the forearm and wrist into the table top.
  const MbmProblem p = load("table_pick_ur5", 1);
  const CollisionWorld world = makeMbmWorld(p);
  Eigen::VectorXd q = p.goal;
  q[1] += 0.5;
  CollisionQuery all;
  all.all_pairs = true;
  const CollisionReport r = world.check(q, -1.0, std::nullopt, all);
  ASSERT_TRUE(r.collision);
  bool table = false;
  for (const auto& [a, b] : r.pairs) table = table || b == "table_top";
  EXPECT_TRUE(table);
  EXPECT_FALSE(world.check(p.goal, -1.0).collision);
}

// A world moved to another problem of its scenario answers as a world built for it.
TEST_F(MbmProblems, MovedWorldAnswersAsANewOne) {
  const MbmProblem first = load("bookshelf_tall_ur5", 1);
  CollisionWorld moved = makeMbmWorld(first);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  int collisions = 0;
  for (int index : {2, 3}) {
    const MbmProblem p = load("bookshelf_tall_ur5", index);
    ASSERT_TRUE(moveMbmWorld(moved, first, p));
    const CollisionWorld fresh = makeMbmWorld(p);
    for (int k = 0; k < 300; ++k) {
      Eigen::VectorXd q(6);
      for (int j = 0; j < 6; ++j) q[j] = angle(rng);
      const bool a = fresh.check(q, -1.0).collision;
      EXPECT_EQ(moved.check(q, -1.0).collision, a) << "problem " << index << " sample " << k;
      collisions += a ? 1 : 0;
    }
  }
  EXPECT_GT(collisions, 20);  // the samples do hit the shelves
  // Another scenario's bodies differ: the world is left alone.
  const MbmProblem other = load("box_ur5", 1);
  EXPECT_FALSE(moveMbmWorld(moved, first, other));
}

TEST_F(MbmProblems, StartAndGoalOfEveryProblemAreFree) {
  std::map<std::string, int> colliding;
  std::vector<std::string> which;
  std::optional<CollisionWorld> world;
  MbmProblem built_for;
  for (const MbmProblemRef& ref : refs_) {
    const MbmProblem p = loadMbmProblem(ref, dir_);
    EXPECT_TRUE(p.warnings.empty()) << p.warnings.front();
    if (!world || !moveMbmWorld(*world, built_for, p)) {
      world.reset();
      world.emplace(makeMbmWorld(p));
      built_for = p;
    }
    CollisionQuery all;
    all.all_pairs = true;
    for (const auto& [label, q] :
         {std::make_pair("start", p.start), std::make_pair("goal", p.goal)}) {
      const CollisionReport r = world->check(q, -1.0, std::nullopt, all);
      if (r.collision) {
        ++colliding[ref.scenario];
        std::string pairs;
        for (const auto& [a, b] : r.pairs) pairs += " " + a + "/" + b;
        which.push_back(ref.scenario + "/" + std::to_string(ref.index) + " " + label + ":" + pairs);
      }
    }
  }
  for (std::size_t i = 0; i < which.size() && i < 20; ++i) ADD_FAILURE() << which[i];
  EXPECT_TRUE(which.empty()) << which.size() << " colliding start or goal states";
}

MotionResult straightLine(const CollisionWorld& world, const MotionRequest& request) {
  MotionResult r;
  r.planner = "straight";
  SegmentQuery query;
  query.resolution = request.resolution;
  if (world.checkSegment(request.start, request.goal, request.opening, request.held, query)
          .collision) {
    r.status = MotionStatus::NoPath;
    r.stage.reason = "the straight segment collides";
    return r;
  }
  r.status = MotionStatus::Solved;
  r.path = {request.start, request.goal};
  return r;
}

TEST_F(MbmProblems, RunnerWithTheStraightLine) {
  MotionBenchOptions options;
  options.per_scenario = 4;
  const MotionBenchReport report = runMbmBench(dir_, {{"straight", straightLine}}, options);
  ASSERT_EQ(report.planners.size(), 1u);
  const PlannerSummary& s = report.planners[0];
  EXPECT_EQ(s.overall.problems, 28);
  ASSERT_EQ(s.by_scenario.size(), 7u);
  int sum = 0;
  for (const auto& [name, stats] : s.by_scenario) {
    EXPECT_EQ(stats.problems, 4) << name;
    sum += stats.successes;
  }
  EXPECT_EQ(sum, s.overall.successes);
  // Paths free at 5 mm pass the 2 mm re-check here (a rare miss would be a real finding).
  EXPECT_EQ(s.overall.invalid_paths, 0);
  EXPECT_TRUE(report.colliding_ends.empty());
  // One per scenario, moved for the others; table_pick and table_under_pick have the same
  // objects (only their poses differ), so one world serves both.
  EXPECT_EQ(report.worlds_built, 6);
  const std::string table = motionBenchTable(report);
  EXPECT_NE(table.find("table_pick_ur5"), std::string::npos);
  EXPECT_NE(table.find("0.1115 ms"), std::string::npos) << table;  // the published figure
}

}  // namespace
}  // namespace handey
