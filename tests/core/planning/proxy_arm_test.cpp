// The approximate arm of the 3+3 planner: links 0..3 plus boxes rigidly attached to links, the
// pair tables that follow what a box stands for, its check and its segment check.

#include "core/planning/proxy_arm.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "core/collision/collision_world.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/arm_configs.hpp"
#include "tests/support/figure1_world.hpp"
#include "tests/support/name_pairs.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::graspA;
using test::hasPair;
using test::homeOf;
using test::randomWithinLimits;

constexpr unsigned kSeed = 20240717;
constexpr int kWristLink = 3;  // links()[3] carries the box

// The box in link 3's frame enclosing the distal corners at one configuration.
ProxyBox enclosingBox(const CollisionWorld& world, const Eigen::VectorXd& q, double opening,
                      const std::optional<HeldPart>& held) {
  std::vector<Eigen::Vector3d> corners;
  world.distalCorners(q, kWristLink, opening, held, corners);
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& c : corners) box.extend(c);
  ProxyBox out;
  out.name = "wrist_box";
  out.link = kWristLink;
  out.pose = Pose(Eigen::Translation3d(box.center()));
  out.size = box.sizes();
  out.stands_for = world.distalObjects(kWristLink, held);
  return out;
}

class ProxyFigure1 : public test::Figure1World {
 protected:
  bool isLinkUpTo3(const std::string& name) const {
    for (int k = 0; k <= kWristLink; ++k) {
      if (world_->arm().links()[k].name == name) return true;
    }
    return false;
  }
};

TEST_F(ProxyFigure1, PairTablesFollowWhatTheBoxStandsFor) {
  const Eigen::VectorXd home = homeOf(scene_);
  const auto& links = world_->arm().links();
  ProxyBox box = enclosingBox(*world_, home, 0.08, held_);
  const ProxyArmPtr proxy = makeProxy(*world_, kWristLink, {box});
  const auto pairs = proxy->selfPairs();
  // Never against its own link (rigidly joined); against the links the wrist links, the hand
  // and the held part are checked against in the full model.
  EXPECT_FALSE(hasPair(pairs, "wrist_box", links[3].name));
  EXPECT_TRUE(hasPair(pairs, "wrist_box", links[2].name));
  EXPECT_TRUE(hasPair(pairs, "wrist_box", links[1].name));
  // The pairs among links 0..3 are the full model's.
  for (int a = 0; a <= kWristLink; ++a) {
    for (int b = a + 1; b <= kWristLink; ++b) {
      if (links[a].collision.empty() || links[b].collision.empty()) continue;
      EXPECT_EQ(hasPair(pairs, links[a].name, links[b].name),
                !world_->isDisabled(links[a].name, links[b].name))
          << links[a].name << "/" << links[b].name;
    }
  }
  // Standing for nothing named: every link but its own and the adjacent ones.
  box.stands_for.clear();
  const auto plain = makeProxy(*world_, kWristLink, {box})->selfPairs();
  EXPECT_TRUE(hasPair(plain, "wrist_box", links[1].name));
  EXPECT_FALSE(hasPair(plain, "wrist_box", links[2].name));
  EXPECT_FALSE(hasPair(plain, "wrist_box", links[3].name));
  // Joints beyond link 3 do not move the approximate arm.
  const ProxyArmPtr plain_proxy = makeProxy(*world_, kWristLink, {box});
  const Eigen::VectorXd& lever = plain_proxy->leverArms();
  ASSERT_EQ(lever.size(), 6);
  for (int j = 0; j < 3; ++j) EXPECT_GT(lever[j], 0.1) << j;
  for (int j = 3; j < 6; ++j) EXPECT_EQ(lever[j], 0.0) << j;
}

TEST_F(ProxyFigure1, AnEnclosingBoxIsConservativeForEveryPairItStandsFor) {
  // At random configurations the box enclosing links 4-6, the gripper and the held part at
  // that configuration collides wherever the full model has a collision that does not lie
  // wholly among link 3 and the distal objects (those pairs depend on the wrist alone).
  std::mt19937 rng(kSeed + 1);
  const ArmModel& arm = world_->arm();
  std::set<std::string> distal;
  for (const std::string& n : world_->distalObjects(kWristLink, held_)) distal.insert(n);
  distal.insert(arm.links()[kWristLink].name);
  CollisionQuery all;
  all.all_pairs = true;
  int colliding = 0, proxy_only = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::VectorXd q = randomWithinLimits(arm, rng);
    const CollisionReport full = world_->check(q, 0.04, held_, all);
    bool relevant = false;
    for (const auto& [a, b] : full.pairs) {
      if (!(distal.count(a) && distal.count(b))) relevant = true;
    }
    const ProxyBox box = enclosingBox(*world_, q, 0.04, held_);
    const CollisionReport approx = checkProxy(*world_, q, kWristLink, {box});
    if (relevant) {
      ++colliding;
      EXPECT_TRUE(approx.collision) << "trial " << trial << ": full model has "
                                    << full.pairs.front().first << "/" << full.pairs.front().second;
    } else if (approx.collision) {
      ++proxy_only;
    }
  }
  EXPECT_GT(colliding, 30);  // the sample does exercise collisions
  EXPECT_GT(proxy_only, 0);  // and the box is bigger than what it encloses
}

TEST_F(ProxyFigure1, ALongBoxOnTheForearmHitsTheWorldAndTheHeldPartsBodyIsLeftOut) {
  // Gripper over part A: a box around the fingers' region stands for the held part A. A's own
  // body then leaves the environment (as when held); a box standing for nothing named hits it.
  const Eigen::VectorXd q = graspA();
  const Pose to3 = world_->arm().linkPoses(q)[kWristLink].inverse();
  const Pose a_world = scene_.body("A").pose;
  ProxyBox box;
  box.name = "probe";
  box.link = kWristLink;
  box.pose = to3 * Pose(Eigen::Translation3d(a_world.translation() + Eigen::Vector3d(0, 0, 0.03)));
  box.size = Eigen::Vector3d(0.03, 0.03, 0.03);
  CollisionQuery all;
  all.all_pairs = true;
  const CollisionReport bare = checkProxy(*world_, q, kWristLink, {box}, all);
  ASSERT_TRUE(bare.collision);
  EXPECT_TRUE(hasPair(bare.pairs, "probe", "A"));
  box.stands_for = {"A"};
  const CollisionReport standing = checkProxy(*world_, q, kWristLink, {box}, all);
  EXPECT_FALSE(hasPair(standing.pairs, "probe", "A"));
  // Ignoring the body has the same effect.
  box.stands_for.clear();
  all.ignore_bodies = {"A"};
  EXPECT_FALSE(hasPair(checkProxy(*world_, q, kWristLink, {box}, all).pairs, "probe", "A"));

  // A 3 m long box along the forearm reaches the table or the ceiling at home.
  ProxyBox pole;
  pole.name = "pole";
  pole.link = kWristLink;
  pole.size = Eigen::Vector3d(3.0, 3.0, 3.0);
  const CollisionReport hit = checkProxy(*world_, homeOf(scene_), kWristLink, {pole}, {});
  ASSERT_TRUE(hit.collision);
  EXPECT_EQ(hit.pairs.front().first, "pole");
  // Clearance of a small box far from everything is positive and names the box or a link.
  CollisionQuery clearance;
  clearance.want_clearance = true;
  ProxyBox small = pole;
  small.size = Eigen::Vector3d(0.02, 0.02, 0.02);
  small.pose = Pose(Eigen::Translation3d(0.0, 0.0, 0.4));
  const CollisionReport far = checkProxy(*world_, homeOf(scene_), kWristLink, {small}, clearance);
  EXPECT_FALSE(far.collision);
  EXPECT_GT(far.clearance, 0.0);
  EXPECT_LT(far.clearance, std::numeric_limits<double>::infinity());
}

TEST_F(ProxyFigure1, ProxySegmentResolutionBoundsTheDisplacementOfTheBoxAndLinks) {
  const Eigen::VectorXd home = homeOf(scene_);
  const ProxyBox box = enclosingBox(*world_, home, 0.08, held_);
  const ProxyArmPtr proxy = makeProxy(*world_, kWristLink, {box});
  const ArmModel& arm = world_->arm();
  auto points = [&](const Eigen::VectorXd& q) {
    std::vector<Eigen::Vector3d> out;
    const std::vector<Pose> poses = arm.linkPoses(q);
    for (int k = 1; k <= kWristLink; ++k) {
      for (const LinkGeometry& g : arm.links()[k].collision) {
        for (const Eigen::Vector3d& v : g.shape->vertices()) out.push_back(poses[k] * g.origin * v);
      }
    }
    const Eigen::Vector3d h = 0.5 * box.size;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                   (c & 4) ? h.z() : -h.z());
      out.push_back(poses[kWristLink] * box.pose * corner);
    }
    return out;
  };
  std::mt19937 rng(kSeed + 2);
  double worst_ratio = 0.0;
  for (int i = 0; i < 20; ++i) {
    const Eigen::VectorXd q_a = randomWithinLimits(arm, rng);
    Eigen::VectorXd q_b = q_a;
    std::normal_distribution<double> n(0.0, 0.08);
    for (int j = 0; j < 6; ++j) q_b[j] += n(rng);
    const double bound = proxy->leverArms().dot((q_b - q_a).cwiseAbs());
    const std::vector<Eigen::Vector3d> p0 = points(q_a);
    for (int s = 1; s <= 16; ++s) {
      const std::vector<Eigen::Vector3d> p1 = points(q_a + (s / 16.0) * (q_b - q_a));
      double moved = 0.0;
      for (size_t v = 0; v < p0.size(); ++v) moved = std::max(moved, (p1[v] - p0[v]).norm());
      EXPECT_LE(moved, bound * s / 16.0 + 1e-12) << "segment " << i;
      if (s == 16 && bound > 0) worst_ratio = std::max(worst_ratio, moved / bound);
    }
    SegmentQuery query;
    query.resolution = 0.005;
    const SegmentReport report = checkProxySegment(*world_, q_a, q_b, *proxy, query);
    EXPECT_NEAR(report.displacement_bound, bound, 1e-12);
    EXPECT_EQ(report.steps, std::max(1, static_cast<int>(std::ceil(bound / 0.005))));
  }
  EXPECT_GT(worst_ratio, 0.2);
}

TEST_F(ProxyFigure1, ProxySegmentFindsAThinPlateBetweenFreeEnds) {
  // The box swept by joint 1 crosses a 2 mm plate that neither end nor the middle touches.
  Eigen::VectorXd q_a = homeOf(scene_), q_b = homeOf(scene_), q_plate = homeOf(scene_);
  q_a[0] = -1.2;
  q_b[0] = 1.2;
  q_plate[0] = 0.5;
  ProxyBox box;
  box.name = "wrist_box";
  box.link = kWristLink;
  box.size = Eigen::Vector3d(0.05, 0.05, 0.05);
  box.pose = Pose(Eigen::Translation3d(0.0, 0.0, 0.55));  // beyond the wrist centre
  const Eigen::Vector3d c = (world_->arm().linkPoses(q_plate)[kWristLink] * box.pose).translation();
  const Eigen::Vector3d tangent = Eigen::Vector3d(-c.y(), c.x(), 0.0).normalized();
  Pose plate_pose = Pose::Identity();
  plate_pose.linear().col(0) = tangent;
  plate_pose.linear().col(1) = Eigen::Vector3d::UnitZ().cross(tangent);
  plate_pose.linear().col(2) = Eigen::Vector3d::UnitZ();
  plate_pose.translation() = c;
  Scene scene = scene_;
  test::addBox(scene, "plate", BodyRole::Obstacle, Eigen::Vector3d(0.002, 0.03, 0.03), plate_pose);
  const CollisionWorld world = makeCollisionWorld(scene);
  const ProxyArmPtr proxy = makeProxy(world, kWristLink, {box});
  ASSERT_FALSE(checkProxy(world, q_a, *proxy).collision);
  ASSERT_FALSE(checkProxy(world, q_b, *proxy).collision);
  ASSERT_FALSE(checkProxy(world, 0.5 * (q_a + q_b), *proxy).collision);
  ASSERT_TRUE(checkProxy(world, q_plate, *proxy).collision);
  const SegmentReport report = checkProxySegment(world, q_a, q_b, *proxy);
  ASSERT_TRUE(report.collision);
  EXPECT_EQ(report.report.pairs.at(0),
            std::make_pair(std::string("wrist_box"), std::string("plate")));
  EXPECT_NEAR(report.t, (0.5 + 1.2) / 2.4, 0.05);
  SegmentQuery earliest;
  earliest.earliest = true;
  const SegmentReport first = checkProxySegment(world, q_a, q_b, *proxy, earliest);
  ASSERT_TRUE(first.collision);
  EXPECT_LE(first.t, report.t);
  EXPECT_FALSE(
      checkProxy(world, q_a + (first.t - 1.0 / first.steps) * (q_b - q_a), *proxy).collision);
  // A proxy made by another world is refused.
  EXPECT_THROW(checkProxy(*world_, q_a, *proxy), ContractViolation);
}

TEST_F(ProxyFigure1, BadProxyInputNamesTheField) {
  ProxyBox box;
  box.name = "b";
  box.link = kWristLink;
  box.size = Eigen::Vector3d(0.1, 0.1, 0.1);
  test::expectError([&] { makeProxy(*world_, 9, {box}); }, "", "last_link", "out of range");
  ProxyBox far = box;
  far.link = 4;
  test::expectError([&] { makeProxy(*world_, kWristLink, {far}); }, "", "boxes[0].link",
                    "out of range");
  ProxyBox flat = box;
  flat.size.z() = 0.0;
  test::expectError([&] { makeProxy(*world_, kWristLink, {flat}); }, "", "boxes[0].size",
                    "positive");
  ProxyBox unknown = box;
  unknown.stands_for = {"nope"};
  test::expectError([&] { makeProxy(*world_, kWristLink, {unknown}); }, "", "boxes[0].stands_for",
                    "nope");
  Eigen::VectorXd short_q(4);
  short_q.setZero();
  test::expectError([&] { checkProxy(*world_, short_q, kWristLink, {box}); }, "", "q", "6");
}

}  // namespace
}  // namespace handey

namespace handey {
namespace {

// A proxy belongs to the model that made it: a copy of the world (the same model) takes it, a
// world built apart refuses it as a broken contract, not as bad input.
TEST(ProxyContract, AProxyOfAnotherModelIsAContractViolation) {
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const CollisionWorld world = makeCollisionWorld(scene);
  const CollisionWorld copy = world;
  const CollisionWorld apart = makeCollisionWorld(scene);
  ProxyBox box;
  box.name = "wrist_box";
  box.link = kWristLink;
  box.size = Eigen::Vector3d(0.1, 0.1, 0.1);
  const ProxyArmPtr proxy = makeProxy(world, kWristLink, {box});
  const Eigen::VectorXd home = homeOf(scene);
  EXPECT_EQ(checkProxy(copy, home, *proxy).collision, checkProxy(world, home, *proxy).collision);
  EXPECT_THROW(checkProxy(apart, home, *proxy), ContractViolation);
  EXPECT_THROW(checkProxySegment(apart, home, home, *proxy), ContractViolation);
}

}  // namespace
}  // namespace handey
