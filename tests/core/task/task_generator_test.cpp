#include "core/task/task_generator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>

#include "core/collision/collision_world.hpp"
#include "core/collision/penetration.hpp"
#include "core/common/error.hpp"
#include "core/planning/placements.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

bool sharedDataPresent() {
  return !test::sharedDataPath("robots/example-robot-data").empty() &&
         !test::sharedDataPath("robots/abb_irb120_support").empty();
}

TaskGeneratorOptions options(int count, long long seed, std::vector<std::string> arms) {
  TaskGeneratorOptions o;
  o.count = count;
  o.seed = seed;
  o.arms = std::move(arms);
  o.models_dir = test::modelPath("");
  o.shared_data_dir = std::string(HANDEY_SHARED_DATA_DIR);
  return o;
}

// One generator per arm set, shared by the tests (loading the arms is the slow part).
const TaskGenerator& generator(const std::vector<std::string>& arms, int count = 40,
                               long long seed = 1) {
  static std::map<std::string, std::unique_ptr<TaskGenerator>> made;
  std::string key = std::to_string(count) + "/" + std::to_string(seed);
  for (const std::string& a : arms) key += "/" + a;
  auto& slot = made[key];
  if (!slot) slot = std::make_unique<TaskGenerator>(options(count, seed, arms));
  return *slot;
}

// The arms this machine has: all three with the external data, else the bundled PUMA.
std::vector<std::string> availableArms() {
  if (sharedDataPresent()) return {"puma", "ur5", "abb"};
  return {"puma"};
}

// The first `n` tasks of seed 1, generated once.
const std::vector<GeneratedTask>& tasks(int n = 40) {
  static std::map<int, std::vector<GeneratedTask>> made;
  auto& list = made[n];
  if (list.empty()) {
    const TaskGenerator& g = generator(availableArms(), 40);
    for (int i = 0; i < n; ++i) list.push_back(g.generate(i));
  }
  return list;
}

std::vector<std::string> partNames(const GeneratedTask& t) {
  std::vector<std::string> out;
  for (const TaskStep& s : t.task.steps) out.push_back(s.place);
  return out;
}

double lowestZ(const Body& body) {
  double z = 1e9;
  for (const Eigen::Vector3d& v : body.geometry->vertices()) z = std::min(z, (body.pose * v).z());
  return z;
}

// Distance between two solids seen from above: between their convex footprints (0 when they
// overlap).
double footprintGap(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb) {
  const auto hull = [](const Polyhedron& p, const Pose& pose) {
    std::vector<Eigen::Vector2d> points;
    const Polyhedron hull_solid = p.convexHull();
    for (const Eigen::Vector3d& v : hull_solid.vertices()) points.push_back((pose * v).head<2>());
    return points;
  };
  const std::vector<Eigen::Vector2d> ha = hull(a, pa), hb = hull(b, pb);
  // Separating axis over every direction between pairs of points is overkill: sample 360
  // directions; a gap along one of them is a lower bound on the true gap.
  double best = 0.0;
  for (int k = 0; k < 360; ++k) {
    const Eigen::Vector2d d(std::cos(k * M_PI / 180.0), std::sin(k * M_PI / 180.0));
    double amax = -1e9, bmin = 1e9;
    for (const auto& p : ha) amax = std::max(amax, d.dot(p));
    for (const auto& p : hb) bmin = std::min(bmin, d.dot(p));
    best = std::max(best, bmin - amax);
  }
  return best;
}

TEST(TaskGenerator, SameSeedAndIndexGiveTheSameTaskWhateverTheCount) {
  const TaskGenerator& small = generator({"puma"}, 6, 3);
  const TaskGenerator& large = generator({"puma"}, 30, 3);
  for (int i : {0, 4, 5}) {
    const GeneratedTask a = small.generate(i);
    const GeneratedTask b = large.generate(i);
    const GeneratedTask again = small.generate(i);
    std::string why;
    EXPECT_TRUE(approxEqual(a.scene, b.scene, 0.0, &why)) << "task " << i << ": " << why;
    EXPECT_TRUE(approxEqual(a.scene, again.scene, 0.0, &why)) << "task " << i << ": " << why;
    EXPECT_EQ(taskToJson(a.task), taskToJson(b.task)) << "task " << i;
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.seed, b.seed);
    EXPECT_EQ(a.seed, TaskGenerator::taskSeed(3, i));
    EXPECT_EQ(a.categories, b.categories);
    // The witness too (the description names its regrasps, if any).
    EXPECT_EQ(a.description, b.description);
    EXPECT_EQ(a.expected.regrasps, b.expected.regrasps);
    // Generated meshes are equal vertex for vertex, not only by name.
    for (const std::string& name : a.generated_meshes) {
      EXPECT_EQ(a.scene.body(name).geometry->vertices(), b.scene.body(name).geometry->vertices())
          << name;
    }
  }
}

TEST(TaskGenerator, DifferentSeedsGiveDifferentTasks) {
  const GeneratedTask a = generator({"puma"}, 6, 3).generate(0);
  const GeneratedTask b = generator({"puma"}, 6, 4).generate(0);
  EXPECT_NE(a.seed, b.seed);
  EXPECT_FALSE(approxEqual(a.scene, b.scene, 1e-6));
  EXPECT_NE(a.scene.body("A").pose.translation(), b.scene.body("A").pose.translation());
}

TEST(TaskGenerator, EveryCategoryAppearsInFortyTasks) {
  std::set<std::string> seen;
  int unsolvable = 0;
  for (const GeneratedTask& t : tasks()) {
    seen.insert(t.categories.begin(), t.categories.end());
    unsolvable += t.expected.solvable ? 0 : 1;
  }
  std::vector<std::string> wanted = {"part:box",
                                     "part:extruded",
                                     "part:L",
                                     "part:T",
                                     "part:U",
                                     "part:stepped",
                                     "part:prism",
                                     "fixture:plate",
                                     "fixture:wall",
                                     "fixture:slot",
                                     "fixture:step",
                                     "fixture:hole",
                                     "fixture:channel",
                                     "fixture:tray",
                                     "start:upright",
                                     "start:lying",
                                     "clutter:near_a",
                                     "clutter:path",
                                     "clutter:goal",
                                     "regrasp",
                                     "regrasp:1",
                                     "regrasp:2",
                                     "two_step",
                                     "unsolvable:reach",
                                     "unsolvable:blocked",
                                     "unsolvable:too_wide",
                                     "unsolvable:outside_v_area",
                                     "unsolvable:regrasp_area",
                                     "arm:puma"};
  if (sharedDataPresent()) {
    wanted.push_back("arm:ur5");
    wanted.push_back("arm:abb");
  }
  for (const std::string& c : wanted) EXPECT_TRUE(seen.count(c)) << "no task has " << c;
  // A minority is unsolvable: one in eight.
  EXPECT_EQ(unsolvable, 5);
}

TEST(TaskGenerator, PartsAreClosedAndStartRestingOnAStablePlacementInTheVArea) {
  for (const GeneratedTask& t : tasks()) {
    for (const std::string& name : partNames(t)) {
      const Body& a = t.scene.body(name);
      ASSERT_EQ(a.role, BodyRole::Part);
      ASSERT_TRUE(a.geometry->isClosed()) << t.name << " " << name;
      EXPECT_GT(a.geometry->volume(), 0.0) << t.name;
      const std::vector<Placement> stable = stablePlacements(*a.geometry);
      ASSERT_FALSE(stable.empty()) << t.name;
      EXPECT_GE(a.geometry->bounds().sizes().z(), 0.02 - 1e-9) << t.name;
      // On the table, on one of its stable faces: the face straight down at z = 0.
      EXPECT_NEAR(lowestZ(a), 0.0, 1e-9) << t.name;
      const Eigen::Vector3d down = a.pose.linear().transpose() * -Eigen::Vector3d::UnitZ();
      const bool on_stable = std::any_of(stable.begin(), stable.end(), [&](const Placement& p) {
        return p.normal.dot(down) > 1.0 - 1e-9;
      });
      EXPECT_TRUE(on_stable) << t.name << ": " << name << " does not rest on a stable face";
      // Inside the V-area, except where the task is to be refused for lying outside it.
      const bool outside = t.hasCategory("unsolvable:outside_v_area");
      bool all_in = true, any_in = false;
      for (const Eigen::Vector3d& v : a.geometry->vertices()) {
        const Eigen::Vector3d w = a.pose * v;
        const bool in = t.scene.v_area.contains(w + Eigen::Vector3d(0, 0, 1e-9));
        all_in = all_in && in;
        any_in = any_in || in;
      }
      if (outside) {
        EXPECT_FALSE(any_in) << t.name;
      } else {
        EXPECT_TRUE(all_in) << t.name << ": " << name << " leaves the V-area";
      }
    }
  }
}

TEST(TaskGenerator, GoalsSatisfyTheirRelationsAndOnlyTouchTheFixture) {
  for (const GeneratedTask& t : tasks()) {
    for (size_t k = 0; k < t.task.steps.size(); ++k) {
      const SolveReport r = solveStep(t.scene, t.task, static_cast<int>(k), false);
      ASSERT_NE(r.status, SolveReport::Status::Inconsistent) << t.name << ": " << r.conflict_reason;
      for (const RelationResidual& res : r.residuals) {
        EXPECT_LT(res.angle, 1e-6) << t.name;
        EXPECT_LT(res.distance, 1e-6) << t.name;
      }
      const TaskStep& step = t.task.steps[k];
      const Body& a = t.scene.body(step.place);
      const Body& b = t.scene.body(step.on);
      EXPECT_LE(penetrationDepth(*a.geometry, r.pose_world, *b.geometry, b.pose), 2e-4) << t.name;
      // Relations name faces by point and normal, so the files need no face numbers.
      for (const Relation& rel : step.relations) {
        EXPECT_FALSE(rel.a.byIndex());
        EXPECT_FALSE(rel.b.byIndex());
      }
    }
  }
}

TEST(TaskGenerator, ClutterStaysOffThePartsTheirGoalsAndTheFixture) {
  for (const GeneratedTask& t : tasks()) {
    std::vector<std::pair<const Polyhedron*, Pose>> keep_off;
    for (size_t k = 0; k < t.task.steps.size(); ++k) {
      const Body& a = t.scene.body(t.task.steps[k].place);
      keep_off.emplace_back(a.geometry.get(), a.pose);
      keep_off.emplace_back(a.geometry.get(),
                            solveStep(t.scene, t.task, static_cast<int>(k), false).pose_world);
    }
    const Body& b = t.scene.body("B");
    keep_off.emplace_back(b.geometry.get(), b.pose);
    for (const std::string& name : t.clutter) {
      const Body& c = t.scene.body(name);
      EXPECT_EQ(c.role, BodyRole::Clutter);
      EXPECT_NEAR(lowestZ(c), 0.0, 1e-9);
      for (const auto& [shape, pose] : keep_off) {
        EXPECT_EQ(penetrationDepth(*c.geometry, c.pose, *shape, pose), 0.0)
            << t.name << " " << name;
        // Seen from above, 3 cm apart at least (room for a finger and the planner's margin).
        EXPECT_GE(footprintGap(*c.geometry, c.pose, *shape, pose), 0.029) << t.name << " " << name;
      }
      // The regrasp area is kept free.
      EXPECT_FALSE(t.scene.regrasp_area.contains(c.pose.translation()));
    }
  }
}

// The witness grasp of each solvable task: the arm reaches it without collision in the truth
// (the clutter as the solid it is).
TEST(TaskGenerator, WitnessGraspsAreReachableAndFreeInTheTruth) {
  std::map<std::string, std::shared_ptr<const CollisionWorld>> worlds;
  int checked = 0;
  for (const GeneratedTask& t : tasks(16)) {
    if (!t.expected.solvable) continue;
    const Scene truth = truthWorld(t);
    const CollisionWorld world = makeCollisionWorld(truth);
    const IkSolverPtr ik = IkSolver::create(world.armPtr());
    const Gripper gripper(truth.gripper);
    for (const WitnessGrasp& w : t.witnesses) {
      ASSERT_TRUE(w.at_start) << t.name;
      ASSERT_TRUE(w.at_goal) << t.name;
      EXPECT_LE(w.width, gripper.openingMax());
      const Pose tool = *w.at_start * gripper.mountPose().inverse();
      const IkSolutions solutions = ik->solve(tool);
      ASSERT_TRUE(solutions.ok()) << t.name;
      bool free = false;
      for (const IkJoints& q : solutions.solutions) {
        free = free || !world.check(Eigen::VectorXd(q), w.width + 0.01).collision;
      }
      EXPECT_TRUE(free) << t.name << ": the witness grasp of " << w.part << " collides";
      ++checked;
    }
  }
  EXPECT_GT(checked, 8);
}

// ---- regrasp witnesses ----------------------------------------------------------------------

bool near(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm() < 1e-9 && rotationDistance(a, b) < 1e-9;
}

// Lowest point (world z) of the gripper's boxes at `g`, from their corners.
double lowestGripperZ(const Gripper& gripper, const Pose& g, double opening) {
  double z = 1e9;
  for (const GripperBox& box : gripper.boxes(opening)) {
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d c((k & 1 ? 0.5 : -0.5) * box.size.x(),
                              (k & 2 ? 0.5 : -0.5) * box.size.y(),
                              (k & 4 ? 0.5 : -0.5) * box.size.z());
      z = std::min(z, (g * box.pose * c).z());
    }
  }
  return z;
}

// Whether the arm's own IK solver gives a configuration at which the gripper at `g`, open a
// centimetre wider than `width`, hits nothing in `world` (the part where the world has it).
bool openGripperFree(const CollisionWorld& world, const IkSolver& ik, const Pose& g, double width) {
  const Gripper& gripper = world.gripper();
  const IkSolutions solutions = ik.solve(g * gripper.mountPose().inverse());
  const double open = std::min(gripper.openingMax(), width + 0.01);
  for (const IkJoints& q : solutions.solutions) {
    if (!world.check(Eigen::VectorXd(q), open).collision) return true;
  }
  return false;
}

// Checks a witness's grasps at both ends against the truth (the parts before it at their goals,
// as the generator has them), and its regrasps, independently of the generator's own checks:
// the grasps chain (each the same grasp in the part's frame on both sides of a put-down), each
// placement rests the part stably on the table inside the regrasp area, and at each put-down
// and pick-up the arm's own IK solver gives a configuration at which the gripper, open with the
// part resting there and closed on it holding it, hits nothing (the held part only touches the
// table it rests on), the fingertips 2 mm above the table. Returns how many put-down and
// pick-up hand states it checked.
int checkWitness(const GeneratedTask& t, size_t step, const WitnessGrasp& w, CollisionWorld& world,
                 const IkSolver& ik) {
  const std::string where = t.name + " " + w.part;
  const Body& part = t.scene.body(w.part);
  const Pose start = part.pose;
  const Pose goal = solveStep(t.scene, t.task, static_cast<int>(step), false).pose_world;
  EXPECT_TRUE(w.at_start && w.at_goal) << where;
  if (!w.at_start || !w.at_goal) return 0;
  for (size_t k = 0; k < t.task.steps.size(); ++k) {
    const std::string& name = t.task.steps[k].place;
    world.setBodyPose(name, k < step
                                ? solveStep(t.scene, t.task, static_cast<int>(k), false).pose_world
                                : t.scene.body(name).pose);
  }
  EXPECT_TRUE(openGripperFree(world, ik, *w.at_start, w.width)) << where << ": at the start";
  world.setBodyPose(w.part, goal);
  EXPECT_TRUE(openGripperFree(world, ik, *w.at_goal, w.goal_width)) << where << ": at the goal";
  world.setBodyPose(w.part, start);
  if (w.same) {
    EXPECT_TRUE(w.regrasps.empty()) << where;
    EXPECT_EQ(w.width, w.goal_width) << where;
    EXPECT_TRUE(near(start.inverse() * *w.at_start, goal.inverse() * *w.at_goal)) << where;
    return 0;
  }
  EXPECT_FALSE(w.regrasps.empty()) << where;
  EXPECT_LE(w.regrasps.size(), 2u) << where;
  if (w.regrasps.empty()) return 0;
  // The chain of grasps, in the part's frame.
  EXPECT_TRUE(near(start.inverse() * *w.at_start,
                   w.regrasps.front().part_world.inverse() * w.regrasps.front().put_down))
      << where << ": the first put-down is not the grasp at the start";
  for (size_t k = 0; k + 1 < w.regrasps.size(); ++k) {
    EXPECT_TRUE(near(w.regrasps[k].part_world.inverse() * w.regrasps[k].pick_up,
                     w.regrasps[k + 1].part_world.inverse() * w.regrasps[k + 1].put_down))
        << where << ": pick-up " << k << " is not the next put-down";
  }
  EXPECT_TRUE(near(w.regrasps.back().part_world.inverse() * w.regrasps.back().pick_up,
                   goal.inverse() * *w.at_goal))
      << where << ": the last pick-up is not the grasp at the goal";
  EXPECT_NEAR(w.regrasps.front().put_down_width, w.width, 1e-12) << where;
  EXPECT_NEAR(w.regrasps.back().pick_up_width, w.goal_width, 1e-12) << where;

  const Gripper& gripper = world.gripper();
  const std::vector<Placement> placements = computePlacements(*part.geometry);
  const AxisBox& area = t.scene.regrasp_area;
  int checked = 0;
  for (const WitnessRegrasp& r : w.regrasps) {
    // Resting on the table, on the stable face it names, inside the regrasp area.
    const bool indexed = r.placement >= 0 && r.placement < static_cast<int>(placements.size());
    EXPECT_TRUE(indexed) << where << ": placement " << r.placement;
    if (!indexed) continue;
    const Placement& p = placements[static_cast<size_t>(r.placement)];
    EXPECT_TRUE(p.stable) << where;
    const Eigen::Vector3d down = r.part_world.linear().transpose() * -Eigen::Vector3d::UnitZ();
    EXPECT_GT(p.normal.dot(down), 1.0 - 1e-9) << where << ": not resting on its placement";
    double lowest = 1e9;
    for (const Eigen::Vector3d& v : part.geometry->vertices()) {
      const Eigen::Vector3d x = r.part_world * v;
      lowest = std::min(lowest, x.z());
      EXPECT_TRUE(x.x() >= area.min.x() - 1e-9 && x.x() <= area.max.x() + 1e-9 &&
                  x.y() >= area.min.y() - 1e-9 && x.y() <= area.max.y() + 1e-9 &&
                  x.z() <= area.max.z() + 1e-9)
          << where << ": the part leaves the regrasp area";
    }
    EXPECT_NEAR(lowest, 0.0, 1e-9) << where << ": not resting on the table";
    // The hand states.
    world.setBodyPose(w.part, r.part_world);
    for (const auto& [g, width] :
         {std::pair{r.put_down, r.put_down_width}, std::pair{r.pick_up, r.pick_up_width}}) {
      EXPECT_LE(width, gripper.openingMax()) << where;
      EXPECT_LE(g.linear()(2, 2), 0.2) << where << ": a grasp from below";
      const double open = std::min(gripper.openingMax(), width + 0.01);
      EXPECT_GE(lowestGripperZ(gripper, g, open), 0.002 - 1e-9) << where << ": fingertips low";
      const Pose tool = g * gripper.mountPose().inverse();
      const IkSolutions solutions = ik.solve(tool);
      EXPECT_TRUE(solutions.ok()) << where << ": no IK at a put-down or pick-up";
      const HeldPart held{w.part, tool.inverse() * r.part_world};
      CollisionQuery holding;
      holding.ignore_bodies = {"table"};
      bool free = false;
      for (const IkJoints& q : solutions.solutions) {
        const Eigen::VectorXd qv(q);
        free = free || (!world.check(qv, open).collision &&
                        !world.check(qv, gripper.clampOpening(width), held, holding).collision);
      }
      EXPECT_TRUE(free) << where << ": no collision-free arm at a put-down or pick-up";
      ++checked;
    }
  }
  world.setBodyPose(w.part, start);
  return checked;
}

// A task is solvable only with a witness: a grasp that works at both ends, or the regrasps that
// join one at the start to one at the goal, as many as the task expects.
void expectWitnessed(const GeneratedTask& t, int* regrasped) {
  if (!t.expected.solvable) return;
  EXPECT_GE(t.expected.regrasps, 0) << t.name;
  CollisionWorld world = makeCollisionWorld(truthWorld(t));
  const IkSolverPtr ik = IkSolver::create(world.armPtr());
  int regrasps = 0;
  ASSERT_EQ(t.witnesses.size(), t.task.steps.size()) << t.name;
  for (size_t k = 0; k < t.witnesses.size(); ++k) {
    const WitnessGrasp& w = t.witnesses[k];
    EXPECT_EQ(w.part, t.task.steps[k].place) << t.name;
    regrasps += static_cast<int>(w.regrasps.size());
    const int checked = checkWitness(t, k, w, world, *ik);
    if (w.same) continue;
    EXPECT_GT(checked, 0) << t.name;
    ++*regrasped;
  }
  EXPECT_EQ(t.expected.regrasps, regrasps) << t.name;
  EXPECT_EQ(t.hasCategory("regrasp"), regrasps > 0) << t.name;
  EXPECT_EQ(t.hasCategory("regrasp:1"), regrasps == 1) << t.name;
  EXPECT_EQ(t.hasCategory("regrasp:2"), regrasps == 2) << t.name;
}

TEST(TaskGenerator, EverySolvableTaskHasAWitnessThatHoldsInTheTruth) {
  int regrasped = 0;
  for (const GeneratedTask& t : tasks()) expectWitnessed(t, &regrasped);
  // The regrasp kinds at least: 3 of each (one and two regrasps) in 40 tasks.
  EXPECT_GE(regrasped, 6);
}

// The tasks of seeds 2 and 3 that were once labelled solvable with no regrasp sequence behind
// them (A lying on another side): now with a witness, and the same on a second generation.
TEST(TaskGenerator, LyingTasksThatOnceHadNoRegraspSequenceHaveAWitness) {
  int regrasped = 0;
  for (const auto& [seed, index] : {std::pair{2LL, 17}, std::pair{3LL, 5}, std::pair{3LL, 28}}) {
    const TaskGenerator& g = generator(availableArms(), 40, seed);
    const GeneratedTask t = g.generate(index);
    ASSERT_TRUE(t.expected.solvable) << t.name;
    EXPECT_TRUE(t.hasCategory("start:lying")) << t.name;
    expectWitnessed(t, &regrasped);
    const GeneratedTask again = g.generate(index);
    ASSERT_EQ(again.witnesses.size(), t.witnesses.size());
    for (size_t k = 0; k < t.witnesses.size(); ++k) {
      ASSERT_EQ(again.witnesses[k].regrasps.size(), t.witnesses[k].regrasps.size()) << t.name;
      for (size_t j = 0; j < t.witnesses[k].regrasps.size(); ++j) {
        EXPECT_TRUE(
            near(again.witnesses[k].regrasps[j].put_down, t.witnesses[k].regrasps[j].put_down));
      }
    }
    EXPECT_EQ(again.description, t.description);
  }
}

TEST(TaskGenerator, UnsolvableTasksSayWhyTheyAre) {
  for (const GeneratedTask& t : tasks()) {
    if (t.expected.solvable) {
      EXPECT_TRUE(t.expected.stage.empty());
      continue;
    }
    EXPECT_FALSE(t.expected.stage.empty()) << t.name;
    EXPECT_FALSE(t.expected.keyword.empty()) << t.name;
    const Body& a = t.scene.body("A");
    if (t.hasCategory("unsolvable:too_wide")) {
      EXPECT_GT(a.geometry->bounds().sizes().minCoeff(), t.scene.gripper.opening_max);
      EXPECT_EQ(t.expected.keyword, "too wide");
    }
    if (t.hasCategory("unsolvable:reach")) {
      // Beyond the sum of the arm's link lengths and the gripper.
      const Pose goal = solveStep(t.scene, t.task, 0, false).pose_world;
      EXPECT_GT((goal.translation() - t.scene.robot.base_pose.translation()).norm(), 1.0);
      EXPECT_EQ(t.expected.stage, "goal");
    }
    if (t.hasCategory("unsolvable:blocked")) {
      ASSERT_EQ(t.witnesses.size(), 1u);
      EXPECT_FALSE(t.witnesses[0].at_goal) << "a grasp was found at the goal of " << t.name;
      EXPECT_TRUE(t.witnesses[0].at_start);
    }
    if (t.hasCategory("unsolvable:regrasp_area")) {
      EXPECT_LT(t.scene.regrasp_area.size().head<2>().maxCoeff(),
                a.geometry->bounds().sizes().minCoeff());
    }
  }
}

TEST(TaskGenerator, BadOptionsNameTheOption) {
  TaskGeneratorOptions o = options(0, 1, {"puma"});
  test::expectError([&] { TaskGenerator g(o); }, "", "--generate", "1 to 10000");
  o.count = 10001;
  test::expectError([&] { TaskGenerator g(o); }, "", "--generate", "1 to 10000");
  o = options(3, -1, {"puma"});
  test::expectError([&] { TaskGenerator g(o); }, "", "--seed", ">= 0");
  o = options(3, 1, {"puma", "kuka"});
  test::expectError([&] { TaskGenerator g(o); }, "", "--arms", "kuka");
  o = options(3, 1, {});
  test::expectError([&] { TaskGenerator g(o); }, "", "--arms", "names no arm");
  o = options(3, 1, {"ur5"});
  o.shared_data_dir = test::tempDir() + "/nothing";
  try {
    TaskGenerator g(o);
    ADD_FAILURE() << "no error for a missing UR5";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--shared-data");
    EXPECT_NE(std::string(e.what()).find("UR5"), std::string::npos) << e.what();
  }
  o = options(3, 1, {"puma"});
  o.models_dir = test::tempDir() + "/nothing";
  try {
    TaskGenerator g(o);
    ADD_FAILURE() << "no error for a missing PUMA";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--models");
  }
  test::expectError([&] { generator({"puma"}, 6, 3).generate(6); }, "", "index", "does not exist");
}

TEST(TaskGenerator, TheExternalArmsGetCellsTheyReach) {
  HANDEY_SHARED_DATA_OR_SKIP(ur5, "robots/example-robot-data");
  HANDEY_SHARED_DATA_OR_SKIP(abb, "robots/abb_irb120_support");
  // The constructor checks each cell: home free, V-area in view and reached from above, the
  // regrasp area and the fixtures' region reached.
  const TaskGenerator& g = generator({"ur5", "abb"}, 4, 2);
  for (int i = 0; i < 4; ++i) {
    const GeneratedTask t = g.generate(i);
    EXPECT_TRUE(t.arm == "ur5" || t.arm == "abb") << t.arm;
    EXPECT_TRUE(t.hasCategory("arm:" + t.arm));
    EXPECT_EQ(t.scene.robot.tool_link, "tool0");
    EXPECT_TRUE(fs::exists(t.scene.robot.urdf_resolved));
  }
}

TEST(TaskGenerator, WrittenFilesReproduceTheTask) {
  const GeneratedTask t = generator({"puma"}, 6, 3).generate(4);
  const std::string dir = test::tempDir() + "/written";
  const auto [scene_path, task_path] = writeGeneratedTask(t, dir);
  const Scene scene = loadScene(scene_path);
  const Task task = loadTask(task_path);
  ASSERT_EQ(scene.bodies().size(), t.scene.bodies().size());
  for (const Body& b : t.scene.bodies()) {
    const Body& w = scene.body(b.name);
    EXPECT_EQ(w.role, b.role) << b.name;
    EXPECT_LT((w.pose.translation() - b.pose.translation()).norm(), 1e-9) << b.name;
    EXPECT_NEAR(w.geometry->volume(), b.geometry->volume(), 1e-9 + 1e-6 * b.geometry->volume())
        << b.name;
    EXPECT_EQ(w.geometry->faces().size(), b.geometry->faces().size()) << b.name;
  }
  ASSERT_EQ(task.steps.size(), t.task.steps.size());
  // The relations still put A where the generator meant it.
  for (size_t k = 0; k < task.steps.size(); ++k) {
    const Pose written = solveStep(scene, task, static_cast<int>(k), false).pose_world;
    const Pose generated = solveStep(t.scene, t.task, static_cast<int>(k), false).pose_world;
    EXPECT_LT((written.translation() - generated.translation()).norm(), 1e-6);
    EXPECT_LT(rotationDistance(written, generated), 1e-6);
  }
  EXPECT_EQ(truthWorld(t).body(t.clutter.empty() ? "B" : t.clutter.front()).role,
            t.clutter.empty() ? BodyRole::Part : BodyRole::Obstacle);
}

// ---- through the command line -------------------------------------------------------------

TEST(BenchPlanGenerated, BadOptionsExitTwoNamingTheOption) {
  const std::string models = " --models " + test::modelPath("");
  for (const auto& [args, option] : std::vector<std::pair<std::string, std::string>>{
           {"--generate 0", "--generate"},
           {"--generate 10001", "--generate"},
           {"--generate 2.5", "--generate"},
           {"--generate many", "--generate"},
           {"--generate 2 --seed -1", "--seed"},
           {"--generate 2 --seed 0.5", "--seed"},
           {"--generate 2 --arms puma,kuka", "--arms"},
           {"--generate 2 --arms puma,", "--arms"},
           {"--generate 2 --arms ur5 --shared-data /nonexistent", "--shared-data"},
           {"--arms puma", "--arms"},
       }) {
    const test::CliResult r = test::runCli("bench plan " + args + models);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
  }
}

TEST(BenchPlanGenerated, FourTasksGiveTheReport) {
  const std::string dir = test::tempDir() + "/bench";
  const std::string arms = sharedDataPresent() ? "" : " --arms puma";
  const test::CliResult r =
      test::runCli("bench plan --generate 4 --seed 1 --models " + test::modelPath("") +
                   " --shared-data " + HANDEY_SHARED_DATA_DIR + arms + " --write " + dir);
  ASSERT_TRUE(r.exit_code == 0 || r.exit_code == 1) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* key : {"generator", "tasks", "solvable", "planned", "planned_truth_valid",
                          "success_rate", "touching_clutter", "touching_any", "unsolvable",
                          "unsolvable_refused", "unsolvable_right_stage", "unsolvable_right_reason",
                          "per_category", "median_stage_ms", "median_total_ms", "results"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["tasks"], 4);
  EXPECT_EQ(j["generator"]["seed"], 1);
  ASSERT_EQ(j["results"].size(), 4u);
  for (const auto& row : j["results"]) {
    for (const char* key :
         {"name", "arm", "categories", "expected", "status", "failed_stage", "reason", "regrasps",
          "truth_check", "truth_valid", "touches_clutter", "touches_any", "timing_ms", "seed",
          "witness", "scene_file", "task_file"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    EXPECT_TRUE(fs::exists(row["scene_file"].get<std::string>()));
    if (row["status"] == "ok") {
      for (const char* key :
           {"ok", "problems", "min_clearance", "clutter_clearance", "touches_clutter"}) {
        EXPECT_TRUE(row["truth_check"].contains(key)) << key;
      }
    }
  }
  EXPECT_TRUE(j["per_category"].contains("arm:puma"));
  EXPECT_EQ(j["per_category"]["arm:puma"]["solvable"].get<int>() +
                j["per_category"]["arm:puma"]["unsolvable"].get<int>(),
            j["per_category"]["arm:puma"]["tasks"].get<int>());
  EXPECT_NE(r.err.find("per category"), std::string::npos);
  EXPECT_EQ(r.exit_code, j["planned_truth_valid"] == j["solvable"] ? 0 : 1);
  // A written task plans again through `plan` as it did in the benchmark.
  const auto& first = j["results"][0];
  const test::CliResult again =
      test::runCli("plan --scene " + first["scene_file"].get<std::string>() + " --task " +
                   first["task_file"].get<std::string>() + " --seed " +
                   std::to_string(first["seed"].get<std::uint64_t>()));
  EXPECT_EQ(again.exit_code, first["status"] == "ok" ? 0 : 1) << again.err;
}

}  // namespace
}  // namespace handey
