// The convex-hull pre-test on arms with detailed meshes (../shared/data): the MotionBenchMaker
// UR5, whose Robotiq hand and force sensor (84k triangles) are merged into its last link, in
// its problems' worlds, and the example-robot-data UR5 in the bundled workcell. On thousands of
// seeded configurations, a hair from contact and along segments, the pre-test reports exactly
// the pairs the exact meshes do; a second world of the same arm answers as the first.

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "bench/mbm_import.hpp"
#include "core/collision/collision_world.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr unsigned kSeed = 20261216;
constexpr double kPi = 3.14159265358979323846;

std::vector<Eigen::VectorXd> randomConfigs(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k < count; ++k) {
    Eigen::VectorXd q(6);
    for (int j = 0; j < 6; ++j) q[j] = angle(rng);
    out.push_back(q);
  }
  return out;
}

CollisionReport checkAll(const CollisionWorld& world, const Eigen::VectorXd& q, double opening) {
  CollisionQuery all;
  all.all_pairs = true;
  return world.check(q, opening, std::nullopt, all);
}

bool namesLink(const CollisionReport& r, const std::string& link) {
  for (const auto& [a, b] : r.pairs) {
    if (a == link || b == link) return true;
  }
  return false;
}

// The exact world against the pre-tested one: every configuration, then bisected brackets
// between free and colliding ones; `hand_link` (unless empty) must be among the colliding
// pairs often. Returns the number of colliding configurations.
int expectSameAnswers(const CollisionWorld& exact, const CollisionWorld& fast, double opening,
                      int count, unsigned seed, const std::string& hand_link) {
  const std::vector<Eigen::VectorXd> qs = randomConfigs(count, seed);
  int colliding = 0, hand = 0;
  std::vector<char> hit(qs.size(), 0);
  for (size_t k = 0; k < qs.size(); ++k) {
    const CollisionReport e = checkAll(exact, qs[k], opening);
    const CollisionReport f = checkAll(fast, qs[k], opening);
    EXPECT_EQ(f.pairs, e.pairs) << "sample " << k << ", seed " << seed;
    hit[k] = e.collision;
    colliding += e.collision;
    hand += namesLink(e, hand_link);
  }
  if (!hand_link.empty()) {
    EXPECT_GT(hand, count / 50) << "the hand's meshes must be among the colliding pairs";
  }
  int brackets = 0;
  for (size_t k = 0; k + 1 < qs.size() && brackets < 60; k += 2) {
    if (hit[k] == hit[k + 1]) continue;
    Eigen::VectorXd lo = hit[k] ? qs[k + 1] : qs[k];
    Eigen::VectorXd hi = hit[k] ? qs[k] : qs[k + 1];
    for (int step = 0; step < 30; ++step) {
      const Eigen::VectorXd mid = 0.5 * (lo + hi);
      (exact.check(mid, opening).collision ? hi : lo) = mid;
    }
    ++brackets;
    EXPECT_FALSE(fast.check(lo, opening).collision) << "bracket at " << k << ", seed " << seed;
    EXPECT_EQ(checkAll(fast, hi, opening).pairs, checkAll(exact, hi, opening).pairs)
        << "bracket at " << k << ", seed " << seed;
  }
  EXPECT_GE(brackets, 40);
  return colliding;
}

class MbmSpeed : public ::testing::Test {
 protected:
  void SetUp() override {
    HANDEY_SHARED_DATA_OR_SKIP(archive, "motion/mbm_ur5/problems.tar.bz2");
    dir_ = std::filesystem::path(archive).parent_path().string();
    refs_ = listMbmProblems(dir_);
  }
  MbmProblem load(const std::string& scenario, int index) const {
    for (const MbmProblemRef& r : refs_) {
      if (r.scenario == scenario && r.index == index) return loadMbmProblem(r, dir_);
    }
    throw std::runtime_error("no problem " + scenario + "/" + std::to_string(index));
  }
  std::string dir_;
  std::vector<MbmProblemRef> refs_;
};

TEST_F(MbmSpeed, HullPretestAnswersAsTheExactMeshesInTwoScenarios) {
  for (const std::string scenario : {"table_pick_ur5", "bookshelf_small_ur5"}) {
    SCOPED_TRACE(scenario);
    const MbmProblem p = load(scenario, 1);
    const CollisionWorld fast = makeMbmWorld(p);
    CollisionWorldOptions options = p.options;
    options.hull_pretest = false;
    const CollisionWorld exact(fast.armPtr(), Gripper(p.scene.gripper), p.scene, options);
    const int hand = fast.arm().linkIndex("robotiq_85_base_link");
    ASSERT_GE(hand, 0);
    const int colliding =
        expectSameAnswers(exact, fast, -1.0, 2500, kSeed, fast.arm().links()[hand].name);
    EXPECT_GT(colliding, 250);
    EXPECT_LT(colliding, 2250);
  }
}

TEST_F(MbmSpeed, SegmentsAgreeWithTheExactMeshes) {
  const MbmProblem p = load("table_pick_ur5", 1);
  const CollisionWorld fast = makeMbmWorld(p);
  CollisionWorldOptions options = p.options;
  options.hull_pretest = false;
  const CollisionWorld exact(fast.armPtr(), Gripper(p.scene.gripper), p.scene, options);
  std::mt19937 rng(kSeed + 1);
  std::uniform_real_distribution<double> step(-0.3, 0.3);
  int colliding = 0;
  const std::vector<Eigen::VectorXd> qs = randomConfigs(300, kSeed + 2);
  for (size_t k = 0; k < qs.size(); ++k) {
    Eigen::VectorXd q_b = qs[k];
    for (int j = 0; j < 6; ++j) q_b[j] += step(rng);
    SegmentQuery query;
    query.check_endpoints = k % 3 != 0;
    const SegmentReport e = exact.checkSegment(qs[k], q_b, -1.0, std::nullopt, query);
    const SegmentReport f = fast.checkSegment(qs[k], q_b, -1.0, std::nullopt, query);
    ASSERT_EQ(f.collision, e.collision) << "segment " << k;
    EXPECT_EQ(f.t, e.t) << "segment " << k;
    EXPECT_EQ(f.checked, e.checked) << "segment " << k;
    colliding += e.collision;
  }
  EXPECT_GT(colliding, 30);
  EXPECT_LT(colliding, 270);
}

// The hand's meshes are cut into pieces, whose whole trees are built only when a distance
// needs them: the clearance is the exact world's.
TEST_F(MbmSpeed, ClearanceAgreesWithTheExactMeshes) {
  const MbmProblem p = load("table_pick_ur5", 1);
  const CollisionWorld fast = makeMbmWorld(p);
  CollisionWorldOptions options = p.options;
  options.hull_pretest = false;
  const CollisionWorld exact(fast.armPtr(), Gripper(p.scene.gripper), p.scene, options);
  CollisionQuery query;
  query.want_clearance = true;
  query.clearance_limit = 0.05;
  int near = 0;
  for (const Eigen::VectorXd& q : randomConfigs(150, kSeed + 6)) {
    const CollisionReport e = exact.check(q, -1.0, std::nullopt, query);
    const CollisionReport f = fast.check(q, -1.0, std::nullopt, query);
    ASSERT_EQ(f.collision, e.collision);
    EXPECT_DOUBLE_EQ(f.clearance, e.clearance);
    EXPECT_EQ(f.closest_pair, e.closest_pair);
    near += !e.collision && e.clearance < 0.05;
  }
  EXPECT_GT(near, 10);
}

// Worlds of one arm share its link shapes: a second world (another scenario, other bodies)
// answers as one whose arm was loaded anew, for the hand's detailed meshes too.
TEST_F(MbmSpeed, SecondWorldOfTheSharedArmAnswersAsAFreshOne) {
  const MbmProblem first = load("table_pick_ur5", 1);
  const MbmProblem second = load("cage_ur5", 1);
  const CollisionWorld one = makeMbmWorld(first);
  const CollisionWorld two = makeMbmWorld(second);
  ASSERT_EQ(one.armPtr(), two.armPtr());  // the arm model is shared by construction
  const ArmModelPtr fresh = loadSceneArm(second.scene);
  const CollisionWorld alone(fresh, Gripper(second.scene.gripper), second.scene, second.options);
  int colliding = 0;
  for (const Eigen::VectorXd& q : randomConfigs(1500, kSeed + 3)) {
    const CollisionReport r = checkAll(two, q, -1.0);
    EXPECT_EQ(r.pairs, checkAll(alone, q, -1.0).pairs);
    colliding += r.collision;
  }
  EXPECT_GT(colliding, 100);
}

// The UR5 of example-robot-data (real meshes) on the pedestal of the bundled workcell, with the
// scene's parallel-jaw gripper.
TEST(MbmSpeedUr5Workcell, HullPretestAnswersAsTheExactMeshes) {
  HANDEY_SHARED_DATA_OR_SKIP(root, "robots/example-robot-data");
  UrdfOptions urdf;
  urdf.packages["example-robot-data"] = root;
  urdf.tool_link = "tool0";
  urdf.srdf = root + "/robots/ur_description/srdf/ur5.srdf";
  urdf.base_pose = Pose(Eigen::Translation3d(0.0, 0.0, 0.101));
  const ArmModelPtr arm =
      ArmModel::loadUrdf(root + "/robots/ur_description/urdf/ur5_robot.urdf", urdf);
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  CollisionWorldOptions exact_options;
  exact_options.hull_pretest = false;
  const CollisionWorld fast(arm, Gripper(scene.gripper), scene);
  const CollisionWorld exact(arm, Gripper(scene.gripper), scene, exact_options);
  const int colliding = expectSameAnswers(exact, fast, 0.04, 2500, kSeed + 4, "");
  EXPECT_GT(colliding, 250);

  // The link shapes are shared per option: a world of the same arm with the links' convex
  // hulls (conservative) answers as one of a freshly loaded arm, not as the exact ones.
  CollisionWorldOptions hulls;
  hulls.link_convex_hulls = true;
  const CollisionWorld shared_hulls(arm, Gripper(scene.gripper), scene, hulls);
  const ArmModelPtr fresh =
      ArmModel::loadUrdf(root + "/robots/ur_description/urdf/ur5_robot.urdf", urdf);
  const CollisionWorld alone_hulls(fresh, Gripper(scene.gripper), scene, hulls);
  int differ = 0;
  for (const Eigen::VectorXd& q : randomConfigs(1000, kSeed + 5)) {
    const CollisionReport h = checkAll(shared_hulls, q, 0.04);
    EXPECT_EQ(h.pairs, checkAll(alone_hulls, q, 0.04).pairs);
    differ += h.pairs != checkAll(fast, q, 0.04).pairs;
  }
  EXPECT_GT(differ, 0);
}

}  // namespace
}  // namespace handey
