// The boxes of what the range finder saw (Scene::sensed) in the collision world: obstacles for
// every moving object, found through the grid as a plain loop would find them, named "sensed",
// ignorable by name, replaceable, with the depth of a moving object inside a box.

#include <gtest/gtest.h>

#include <random>

#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/arm_configs.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

// The gripper's grip point, pointing down, at part A's grasp (models/README.md).
Eigen::Vector3d gripPointAtGraspA(const CollisionWorld& world) {
  const Pose tool = world.arm().toolPose(test::graspA());
  return (tool * world.gripper().mountPose() * world.gripper().gripPoint()).translation();
}

TEST(SensedCollision, ABoxWhereTheGripperIsCollidesAndCanBeIgnoredOrReplaced) {
  Scene scene = figure1();
  const Eigen::VectorXd q = test::graspA();
  {
    const CollisionWorld plain = makeCollisionWorld(scene);
    CollisionQuery query;
    query.ignore_bodies = {"A"};
    ASSERT_FALSE(plain.check(q, 0.0, std::nullopt, query).collision);
    const Eigen::Vector3d p = gripPointAtGraspA(plain);
    scene.sensed.boxes.push_back(SensedOccupancy::box(p - Eigen::Vector3d(0.01, 0.01, 0.01),
                                                      p + Eigen::Vector3d(0.01, 0.01, 0.01)));
  }
  CollisionWorld world = makeCollisionWorld(scene);
  EXPECT_EQ(world.sensedBoxCount(), 1);
  CollisionQuery query;
  query.ignore_bodies = {"A"};
  query.all_pairs = true;
  const CollisionReport hit = world.check(q, 0.0, std::nullopt, query);
  ASSERT_TRUE(hit.collision);
  bool sensed = false;
  for (const auto& [a, b] : hit.pairs) sensed = sensed || b == kSensedBodyName;
  EXPECT_TRUE(sensed);
  // "sensed" is not a body of the scene, but may be left out by name.
  const std::vector<std::string> names = world.bodyNames();
  EXPECT_EQ(std::count(names.begin(), names.end(), kSensedBodyName), 0);
  query.ignore_bodies = {"A", kSensedBodyName};
  EXPECT_FALSE(world.check(q, 0.0, std::nullopt, query).collision);
  // The contact names the object and how deep it is in the box (the 2 cm box straddles the
  // grip point, so the closed fingers are in it).
  const std::optional<SensedContact> c = world.sensedContact(q, 0.0);
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->box, 0);
  // How far the finger (12 mm thick) must move to leave the 20 mm box around its middle.
  EXPECT_GT(c->depth, 0.006);
  EXPECT_LT(c->depth, 0.016 + 1e-9);
  // Replaced by nothing, the world is free again.
  world.setSensed(SensedOccupancy{});
  EXPECT_EQ(world.sensedBoxCount(), 0);
  query.ignore_bodies = {"A"};
  EXPECT_FALSE(world.check(q, 0.0, std::nullopt, query).collision);
  EXPECT_FALSE(world.sensedContact(q, 0.0).has_value());
}

TEST(SensedCollision, TheGridFindsWhatEveryBoxWouldAndClearanceCountsThem) {
  // Many small boxes over the V-area (the grid is used beyond 24): the answers at random
  // configurations agree with one box at a time, and the clearance sees the nearest box.
  Scene scene = figure1();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(0.38, 0.68), y(-0.22, 0.22), h(0.01, 0.12);
  SensedOccupancy many;
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d lo(x(rng), y(rng), 0.0);
    many.boxes.push_back(SensedOccupancy::box(lo, lo + Eigen::Vector3d(0.01, 0.012, h(rng))));
  }
  scene.sensed = many;
  const CollisionWorld world = makeCollisionWorld(scene);
  Scene bare = figure1();
  CollisionWorld single = makeCollisionWorld(bare);
  const ArmModel& arm = world.arm();
  CollisionQuery query;
  query.self = false;
  query.ignore_bodies = {"table", "A", "B"};
  int hits = 0, checked = 0;
  std::mt19937 qrng(11);
  for (int trial = 0; trial < 300; ++trial) {
    // Configurations with the hand low over the V-area, where the boxes are.
    Eigen::VectorXd q = test::graspA();
    for (int j = 0; j < arm.dof(); ++j) {
      q[j] += std::uniform_real_distribution<double>(-0.35, 0.35)(qrng);
    }
    q = q.cwiseMax(arm.lowerLimits()).cwiseMin(arm.upperLimits());
    const bool grid = world.check(q, 0.05, std::nullopt, query).collision;
    bool any = false;
    for (size_t k = 0; k < many.boxes.size() && !any; ++k) {
      SensedOccupancy one;
      one.boxes = {many.boxes[k]};
      single.setSensed(one);
      any = single.check(q, 0.05, std::nullopt, query).collision;
    }
    EXPECT_EQ(grid, any) << "trial " << trial;
    hits += grid ? 1 : 0;
    ++checked;
    if (!grid && trial % 10 == 0) {
      CollisionQuery near = query;
      near.want_clearance = true;
      near.clearance_limit = 0.5;
      const CollisionReport r = world.check(q, 0.05, std::nullopt, near);
      double best = 0.5;
      for (const auto& b : many.boxes) {
        SensedOccupancy one;
        one.boxes = {b};
        single.setSensed(one);
        best = std::min(best, single.check(q, 0.05, std::nullopt, near).clearance);
      }
      EXPECT_NEAR(r.clearance, best, 1e-9) << "trial " << trial;
    }
  }
  EXPECT_GT(hits, 10);
  EXPECT_LT(hits, checked - 10);
}

TEST(SensedCollision, AMalformedBoxIsRefused) {
  Scene scene = figure1();
  CollisionWorld world = makeCollisionWorld(scene);
  SensedOccupancy bad;
  bad.boxes.push_back(SensedOccupancy::box({0.5, 0.0, 0.0}, {0.4, 0.1, 0.1}));
  test::expectError([&] { world.setSensed(bad); }, "", "sensed.boxes[0]", "max above min");
  bad.boxes[0] = SensedOccupancy::box({0.5, 0.0, 0.0}, {0.6, NAN, 0.1});
  test::expectError([&] { world.setSensed(bad); }, "", "sensed.boxes[0]", "finite");
}

}  // namespace
}  // namespace handey
