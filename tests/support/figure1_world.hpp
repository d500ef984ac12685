#pragma once
// The Figure-1 workcell's collision world with part A held a little off the grip point: the
// fixture of the tests of the 3+3 planner's approximate arm (planning) and of what it is built
// from (collision).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>

#include "core/collision/collision_world.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {

class Figure1World : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = loadScene(modelPath("scenes/figure1.scene.json"));
    world_ = std::make_unique<CollisionWorld>(makeCollisionWorld(scene_));
    held_ = HeldPart{"A", world_->gripper().gripPointInTool() *
                              Pose(Eigen::Translation3d(-0.03, -0.008, -0.02))};
  }
  Scene scene_;
  std::unique_ptr<CollisionWorld> world_;
  HeldPart held_;
};

}  // namespace handey::test
