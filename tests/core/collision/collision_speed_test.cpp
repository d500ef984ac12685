// The collision world's speed-ups keep its answers: the convex-hull pre-test of
// non-convex meshes reports exactly the pairs the exact meshes do, on thousands of seeded
// configurations of the bundled workcell, at configurations a hair from contact and along
// segments; link shapes shared between worlds of one arm model answer as shapes built alone,
// and a shape is never taken for another one that reuses its address.

#include <gtest/gtest.h>

#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr unsigned kSeed = 20261215;

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

CollisionWorldOptions exactOnly() {
  CollisionWorldOptions options;
  options.hull_pretest = false;
  return options;
}

Eigen::VectorXd randomWithinLimits(const ArmModel& arm, std::mt19937& rng) {
  Eigen::VectorXd q(arm.dof());
  for (int i = 0; i < arm.dof(); ++i) {
    q[i] =
        std::uniform_real_distribution<double>(arm.joints()[i].lower, arm.joints()[i].upper)(rng);
  }
  return q;
}

// One sample: a configuration, an opening and, every other time, part A held near the grip
// point (A is a non-convex mesh, so its pairs go through the hull pre-test).
struct Sample {
  Eigen::VectorXd q;
  double opening = 0.0;
  std::optional<HeldPart> held;
};

std::vector<Sample> samples(const CollisionWorld& world, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> opening(world.gripper().openingMin(),
                                                 world.gripper().openingMax());
  std::uniform_real_distribution<double> offset(-0.03, 0.03);
  std::vector<Sample> out;
  for (int k = 0; k < count; ++k) {
    Sample s;
    s.q = randomWithinLimits(world.arm(), rng);
    s.opening = opening(rng);
    if (k % 2 == 0) {
      s.held = HeldPart{"A", world.gripper().gripPointInTool() *
                                 Pose(Eigen::Translation3d(offset(rng), offset(rng), offset(rng)))};
    }
    out.push_back(s);
  }
  return out;
}

CollisionReport checkAll(const CollisionWorld& world, const Sample& s) {
  CollisionQuery all;
  all.all_pairs = true;
  return world.check(s.q, s.opening, s.held, all);
}

bool namesA(const CollisionReport& r) {
  for (const auto& [a, b] : r.pairs) {
    if (a == "A" || b == "A") return true;
  }
  return false;
}

class Figure1Speed : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = figure1();
    arm_ = loadSceneArm(scene_);
    fast_ = std::make_unique<CollisionWorld>(arm_, Gripper(scene_.gripper), scene_);
    exact_ = std::make_unique<CollisionWorld>(arm_, Gripper(scene_.gripper), scene_, exactOnly());
  }
  Scene scene_;
  ArmModelPtr arm_;
  std::unique_ptr<CollisionWorld> fast_, exact_;
};

TEST_F(Figure1Speed, HullPretestReportsEveryPairTheExactMeshesDo) {
  int colliding = 0, free = 0, with_a = 0;
  const std::vector<Sample> all = samples(*fast_, 4000, kSeed);
  for (size_t k = 0; k < all.size(); ++k) {
    const CollisionReport e = checkAll(*exact_, all[k]);
    const CollisionReport f = checkAll(*fast_, all[k]);
    ASSERT_EQ(f.collision, e.collision) << "sample " << k << ", seed " << kSeed;
    ASSERT_EQ(f.pairs, e.pairs) << "sample " << k << ", seed " << kSeed;
    colliding += e.collision;
    free += !e.collision;
    with_a += namesA(e);
  }
  // Both answers are common, and part A's mesh pairs are among the colliding ones.
  EXPECT_GT(colliding, 400);
  EXPECT_GT(free, 400);
  EXPECT_GT(with_a, 100);
}

TEST_F(Figure1Speed, ClearanceIsUnchanged) {
  CollisionQuery query;
  query.want_clearance = true;
  int finite = 0;
  const std::vector<Sample> all = samples(*fast_, 300, kSeed + 1);
  for (size_t k = 0; k < all.size(); ++k) {
    const Sample& s = all[k];
    const CollisionReport e = exact_->check(s.q, s.opening, s.held, query);
    const CollisionReport f = fast_->check(s.q, s.opening, s.held, query);
    ASSERT_EQ(f.collision, e.collision) << "sample " << k;
    EXPECT_DOUBLE_EQ(f.clearance, e.clearance) << "sample " << k;
    EXPECT_EQ(f.closest_pair, e.closest_pair) << "sample " << k;
    finite += !e.collision && e.clearance > 0.0;
  }
  EXPECT_GT(finite, 30);
}

// Pairs of a free and a colliding configuration bisected until they are 1e-9 of the way apart:
// the pre-test must not turn a contact a hair deep into "free", nor the reverse.
TEST_F(Figure1Speed, ConfigurationsAHairFromContactAgree) {
  const std::vector<Sample> all = samples(*fast_, 1500, kSeed + 2);
  int brackets = 0, held_brackets = 0;
  for (size_t k = 0; k + 1 < all.size() && brackets < 150; k += 2) {
    // Same held part and opening at both ends; only q moves.
    Sample lo = all[k], hi = all[k];
    hi.q = all[k + 1].q;
    const bool lo_hit = exact_->check(lo.q, lo.opening, lo.held).collision;
    const bool hi_hit = exact_->check(hi.q, hi.opening, hi.held).collision;
    if (lo_hit == hi_hit) continue;
    if (lo_hit) std::swap(lo, hi);  // lo free, hi colliding
    for (int step = 0; step < 30; ++step) {
      Sample mid = lo;
      mid.q = 0.5 * (lo.q + hi.q);
      (exact_->check(mid.q, mid.opening, mid.held).collision ? hi : lo) = mid;
    }
    ++brackets;
    const CollisionReport hit = checkAll(*exact_, hi);
    held_brackets += namesA(hit);
    EXPECT_FALSE(fast_->check(lo.q, lo.opening, lo.held).collision) << "bracket at " << k;
    EXPECT_TRUE(fast_->check(hi.q, hi.opening, hi.held).collision) << "bracket at " << k;
    EXPECT_EQ(checkAll(*fast_, hi).pairs, hit.pairs) << "bracket at " << k;
  }
  EXPECT_GE(brackets, 100);
  EXPECT_GT(held_brackets, 10);  // contacts of part A's mesh among them
}

TEST_F(Figure1Speed, SegmentsAgree) {
  std::mt19937 rng(kSeed + 3);
  std::uniform_real_distribution<double> step(-0.3, 0.3);
  const std::vector<Sample> all = samples(*fast_, 400, kSeed + 4);
  int colliding = 0;
  for (size_t k = 0; k < all.size(); ++k) {
    const Sample& s = all[k];
    Eigen::VectorXd q_b = s.q;
    for (int j = 0; j < q_b.size(); ++j) q_b[j] += step(rng);
    SegmentQuery query;
    query.earliest = k % 2 == 1;
    const SegmentReport e = exact_->checkSegment(s.q, q_b, s.opening, s.held, query);
    const SegmentReport f = fast_->checkSegment(s.q, q_b, s.opening, s.held, query);
    ASSERT_EQ(f.collision, e.collision) << "segment " << k;
    EXPECT_EQ(f.t, e.t) << "segment " << k;
    EXPECT_EQ(f.checked, e.checked) << "segment " << k;
    EXPECT_EQ(f.report.pairs, e.report.pairs) << "segment " << k;
    colliding += e.collision;
  }
  EXPECT_GT(colliding, 40);
  EXPECT_LT(colliding, 360);
}

// Worlds of one arm model share the link shapes; each answers as a world of a freshly loaded
// arm (whose shapes are built anew), also after the first world sharing them is gone.
TEST_F(Figure1Speed, WorldsSharingAnArmAnswerAsWorldsBuiltAlone) {
  const ArmModelPtr fresh_arm = loadSceneArm(scene_);
  const CollisionWorld alone(fresh_arm, Gripper(scene_.gripper), scene_);
  fast_.reset();
  Scene other = scene_;
  other.removeBody("B");
  const CollisionWorld shared(arm_, Gripper(scene_.gripper), other);
  const CollisionWorld other_alone(fresh_arm, Gripper(scene_.gripper), other);
  int colliding = 0;
  for (const Sample& s : samples(*exact_, 1500, kSeed + 5)) {
    const CollisionReport r = checkAll(shared, s);
    EXPECT_EQ(r.pairs, checkAll(other_alone, s).pairs);
    EXPECT_EQ(checkAll(*exact_, s).pairs, checkAll(alone, s).pairs);
    colliding += r.collision;
  }
  EXPECT_GT(colliding, 150);
}

// A box-shaped mesh body is rebuilt again and again, small and big in turn: a polyhedron
// allocated where a destroyed one was (the allocator hands the freed block back at once) must
// not inherit the destroyed one's shapes.
TEST_F(Figure1Speed, ANewShapeAtAReusedAddressIsBuiltAnew) {
  const Eigen::VectorXd home = Eigen::Map<const Eigen::VectorXd>(
      scene_.robot.home.data(), static_cast<Eigen::Index>(scene_.robot.home.size()));
  // A cube 0.4 m out along the tool's z axis: the small one (2 cm) is clear of the arm, the
  // big one (1 m) swallows the gripper.
  const Pose where = arm_->toolPose(home) * Pose(Eigen::Translation3d(0.0, 0.0, 0.4));
  Scene scene = scene_;
  CollisionQuery all;
  all.all_pairs = true;
  for (int round = 0; round < 24; ++round) {
    const bool big = round % 2 == 1;
    // Not make_shared: its block would outlive the polyhedron while a weak pointer remains.
    PolyhedronPtr poly(
        new Polyhedron(Polyhedron::box(Eigen::Vector3d::Constant(big ? 1.0 : 0.02))));
    Body cube;
    cube.name = "cube";
    cube.role = BodyRole::Obstacle;
    cube.shape.kind = Shape::Kind::Mesh;
    cube.geometry = poly;
    cube.pose = Pose(Eigen::Translation3d(where.translation()));
    scene.addBody(std::move(cube));
    bool cube_hit = false;
    {
      const CollisionWorld world(arm_, Gripper(scene_.gripper), scene);
      for (const auto& [a, b] : world.check(home, 0.04, std::nullopt, all).pairs) {
        cube_hit = cube_hit || b == "cube";
      }
    }
    EXPECT_EQ(cube_hit, big) << "round " << round;
    scene.removeBody("cube");
  }
}

}  // namespace
}  // namespace handey
