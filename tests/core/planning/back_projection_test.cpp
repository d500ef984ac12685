#include "core/planning/back_projection.hpp"

#include <gtest/gtest.h>

#include <set>

#include "core/common/error.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::addBox;

Pose at(double x, double y, double z) { return test::translation(x, y, z); }

// The Figure-1 cell with a 40 mm cube "cube" on the table and a 60 mm block "block"
// elsewhere, a post beside the block; the goal puts the cube on top of the block, 1 mm from the
// post (which leaves no room for a finger on the cube's +x face).
struct CubeOnBlock {
  Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  Pose goal = at(0.45, 0.30, 0.06 + 0.02);
  CubeOnBlock() {
    addBox(scene, "cube", BodyRole::Part, {0.04, 0.04, 0.04}, at(0.55, -0.05, 0.02));
    addBox(scene, "block", BodyRole::Part, {0.06, 0.06, 0.06}, at(0.45, 0.30, 0.03));
    addBox(scene, "post", BodyRole::Obstacle, {0.02, 0.06, 0.16}, at(0.481, 0.30, 0.08));
  }
  GraspRequest request() const {
    GraspRequest rq;
    rq.part = scene.body("cube").geometry;
    rq.part_name = "cube";
    rq.part_pose = scene.body("cube").pose;
    rq.gripper = scene.gripper;
    rq.obstacles.push_back({"table", scene.body("table").geometry, scene.body("table").pose});
    return rq;
  }
};

TEST(BackProjection, CarriesTheAssemblyIntoThePartsFrame) {
  const CubeOnBlock cell;
  const std::vector<GraspObstacle> virt = backProject(cell.scene, "cube", cell.goal, 0.05);
  std::set<std::string> names;
  for (const GraspObstacle& o : virt) {
    names.insert(o.name);
    EXPECT_TRUE(o.assembly);
  }
  // The block under the goal and the post beside it; not the cube, not far bodies.
  EXPECT_EQ(names.count("block (assembled)"), 1u);
  EXPECT_EQ(names.count("post (assembled)"), 1u);
  EXPECT_EQ(names.count("cube (assembled)"), 0u);
  EXPECT_EQ(names.count("pedestal (assembled)"), 0u);
  for (const GraspObstacle& o : virt) {
    if (o.name != "block (assembled)") continue;
    // Relative to the cube now, the block sits where it sits relative to the cube at the goal.
    const Pose rel_goal = cell.goal.inverse() * cell.scene.body("block").pose;
    const Pose rel_now = cell.scene.body("cube").pose.inverse() * o.pose;
    EXPECT_TRUE(rel_now.isApprox(rel_goal, 1e-12));
    EXPECT_NEAR(o.pose.translation().z(), 0.02 - 0.05, 1e-12);  // right under the cube now
  }
}

TEST(BackProjection, GraspsThatWouldHitThePostAreRejectedAndOthersSurvive) {
  const CubeOnBlock cell;
  const GraspReport plain = planGrasps(cell.request());
  GraspRequest rq = cell.request();
  for (GraspObstacle& o : backProject(cell.scene, "cube", cell.goal, 0.05))
    rq.obstacles.push_back(o);
  const GraspReport assembled = planGrasps(rq);
  ASSERT_EQ(plain.grasps.size(), assembled.grasps.size());
  int blocked = 0, survived = 0;
  for (const Grasp& g : assembled.grasps) {
    // The same candidate without the assembly.
    const Grasp* before = nullptr;
    for (const Grasp& p : plain.grasps)
      if (p.edge == g.edge && p.face == g.face) before = &p;
    ASSERT_NE(before, nullptr);
    if (g.valid) {
      ++survived;
      EXPECT_TRUE(before->valid) << "the assembly only takes grasps away";
    }
    if (g.reason == GraspRejection::BlocksAssembly) {
      ++blocked;
      EXPECT_TRUE(before->valid) << "blocked only by the assembly";
      EXPECT_EQ(g.detail, "post (assembled)");
      EXPECT_STREQ(toString(g.reason), "blocks the assembly");
    }
  }
  EXPECT_GT(blocked, 0);
  EXPECT_GT(survived, 0);
  // Survivors hold the cube by its y faces: top and bottom rest on the table now (and on the
  // block at the goal), the +x face is against the post at the goal.
  for (const Grasp& g : assembled.grasps) {
    if (!g.valid) continue;
    EXPECT_GT(std::abs(g.axis.y()), 0.99) << "axis " << g.axis.transpose();
  }
}

TEST(BackProjection, RejectsAnUnknownPart) {
  const CubeOnBlock cell;
  EXPECT_THROW(backProject(cell.scene, "nothing", cell.goal, 0.05), InputError);
  Pose bad = cell.goal;
  bad.translation().x() = std::nan("");
  EXPECT_THROW(backProject(cell.scene, "cube", bad, 0.05), InputError);
}

}  // namespace
}  // namespace handey
