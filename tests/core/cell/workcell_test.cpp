// The workcell model: built once, shared read-only; every user moves bodies in its own copy of
// the model's collision world, so copies and threads do not see each other's states.
#include "core/cell/workcell.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <random>
#include <thread>
#include <vector>

#include "core/common/error.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/arm_configs.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::homeOf;

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

// The table lifted through the arm's shoulder: the arm at home collides with it.
Pose liftedTable(const Scene& scene) {
  Pose pose = scene.body("table").pose;
  pose.translation().z() += 0.6;
  return pose;
}

std::vector<Eigen::VectorXd> randomConfigurations(const ArmModel& arm, int count) {
  std::mt19937 rng(7);
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k < count; ++k) {
    Eigen::VectorXd q(arm.dof());
    for (int i = 0; i < arm.dof(); ++i) {
      const Joint& j = arm.joints()[static_cast<size_t>(i)];
      q[i] = std::uniform_real_distribution<double>(j.lower, j.upper)(rng);
    }
    out.push_back(q);
  }
  return out;
}

TEST(Workcell, ACopyOfTheModelsWorldMovesItsBodiesAlone) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  const Eigen::VectorXd home = homeOf(scene);
  ASSERT_FALSE(model->collision().check(home, -1.0).collision);
  CollisionWorld mine = model->collision();
  mine.setBodyPose("table", liftedTable(scene));
  EXPECT_TRUE(mine.check(home, -1.0).collision);
  EXPECT_FALSE(model->collision().check(home, -1.0).collision) << "the model is unchanged";
  // A copy of the copy starts from its state, and goes its own way from there.
  CollisionWorld again = mine;
  again.setBodyPose("table", scene.body("table").pose);
  EXPECT_FALSE(again.check(home, -1.0).collision);
  EXPECT_TRUE(mine.check(home, -1.0).collision);
}

TEST(Workcell, ThreadsQueryOneModelEachInItsOwnState) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  const std::vector<Eigen::VectorXd> qs = randomConfigurations(model->arm(), 200);
  // The answers one thread gets, for the model as built and with the table lifted.
  CollisionWorld lifted = model->collision();
  lifted.setBodyPose("table", liftedTable(scene));
  std::vector<char> expect_model, expect_lifted;
  for (const Eigen::VectorXd& q : qs) {
    expect_model.push_back(model->collision().check(q, 0.04).collision ? 1 : 0);
    expect_lifted.push_back(lifted.check(q, 0.04).collision ? 1 : 0);
  }
  ASSERT_NE(expect_model, expect_lifted) << "the lifted table must change some answers";
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      CollisionWorld world = model->collision();  // each thread's own state
      if (t % 2 == 1) world.setBodyPose("table", liftedTable(scene));
      const std::vector<char>& expect = t % 2 == 1 ? expect_lifted : expect_model;
      for (int round = 0; round < 3; ++round) {
        for (size_t k = 0; k < qs.size(); ++k) {
          if ((world.check(qs[k], 0.04).collision ? 1 : 0) != expect[k]) ++wrong;
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(wrong.load(), 0);
}

TEST(Workcell, AStateAnswersAsAWorldBuiltFromTheSceneItDescribes) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  Scene world = scene;
  Pose a = world.body("A").pose;
  a.translation() += Eigen::Vector3d(-0.05, 0.12, 0.0);
  world.setPose("A", a);
  Eigen::Matrix<double, 6, 1> box;
  box << 0.3, -0.2, 0.0, 0.45, 0.1, 0.3;
  world.sensed.boxes.push_back(box);
  world.sensed.source = "a test box";

  const CellState state = model->stateOf(world);
  ASSERT_EQ(state.moved.size(), 1u);
  EXPECT_TRUE(state.moved.at("A").isApprox(a));
  ASSERT_TRUE(state.sensed.has_value());
  const CollisionWorld in_state = model->collisionIn(state);
  const CollisionWorld built = makeCollisionWorld(world);
  int differ = 0, hits = 0;
  for (const Eigen::VectorXd& q : randomConfigurations(model->arm(), 300)) {
    const bool x = in_state.check(q, 0.06).collision;
    hits += x ? 1 : 0;
    if (x != built.check(q, 0.06).collision) ++differ;
  }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(hits, 0);
  EXPECT_EQ(in_state.sensedBoxCount(), 1);
  EXPECT_EQ(model->collision().sensedBoxCount(), 0);
}

TEST(Workcell, AWorldOfOtherBodiesDoesNotFitAndGetsItsOwnModel) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  Scene moved = scene;
  moved.setPose("B", test::translation(0.3, 0.3, 0.0178));
  moved.state.q = {0.1, -1.2, 1.4, 0.0, 0.5, 0.0};
  EXPECT_TRUE(model->fits(moved));
  EXPECT_EQ(Workcell::forScene(moved, model), model);
  Scene more = scene;
  test::addBox(more, "crate", BodyRole::Obstacle, Eigen::Vector3d(0.1, 0.1, 0.1),
               test::translation(0.6, -0.4, 0.05));
  EXPECT_FALSE(model->fits(more));
  const WorkcellPtr other = Workcell::forScene(more, model);
  EXPECT_NE(other, model);
  EXPECT_TRUE(other->collision().hasBody("crate"));
  test::expectError([&] { model->stateOf(more); }, more.source, "bodies.crate", "not built with");
}

TEST(Workcell, PartModelsAreBuiltOnceAndShared) {
  const Scene scene = figure1();
  const WorkcellPtr model = Workcell::build(scene);
  const Localizer& a = model->localizer("A");
  EXPECT_EQ(&a, &model->localizer("A"));
  EXPECT_NE(&a, &model->localizer("B"));
  const std::vector<Placement>& placements = model->placements("A");
  EXPECT_EQ(&placements, &model->placements("A"));
  EXPECT_FALSE(placements.empty());
  test::expectError([&] { model->localizer("table"); }, scene.source, "part", "no part 'table'");
  test::expectError([&] { model->placements("nothing"); }, scene.source, "part",
                    "no part 'nothing'");
}

TEST(Workcell, TheInterpreterPlansTheSameInASharedModel) {
  const Scene scene = figure1();
  const Task task = loadTask(test::modelPath("tasks/figure1.task.json"));
  const Plan fresh = planTask(scene, task);
  const WorkcellPtr model = Workcell::build(scene);
  const Plan shared = planTask(model, task);
  const Plan again = planTask(model, task);  // the model is as the first plan found it
  ASSERT_EQ(fresh.status, Plan::Status::Ok) << fresh.failure_reason;
  for (const Plan* p : {&shared, &again}) {
    ASSERT_EQ(p->status, Plan::Status::Ok) << p->failure_reason;
    ASSERT_EQ(p->ops.size(), fresh.ops.size());
    for (size_t k = 0; k < fresh.ops.size(); ++k) {
      ASSERT_EQ(p->ops[k].path.size(), fresh.ops[k].path.size()) << "op " << k;
      for (size_t i = 0; i < fresh.ops[k].path.size(); ++i) {
        EXPECT_TRUE(p->ops[k].path[i].isApprox(fresh.ops[k].path[i], 1e-12)) << "op " << k;
      }
    }
  }
}

}  // namespace
}  // namespace handey
