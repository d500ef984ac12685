#include "core/planning/regrasp_planner.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/common/error.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The bundled regrasp workcell: three blocks to put into fixtures that hold them on their side
// (walls along two faces, the floor under a third), so that only the grasps on the faces that
// touch the table at the start permit the assembly.
class RegraspTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new Scene(loadScene(test::modelPath("scenes/regrasp.scene.json")));
    world_ = new CollisionWorld(makeCollisionWorld(*scene_));
    ik_ = new IkSolverPtr(IkSolver::create(world_->armPtr()));
  }
  static void TearDownTestSuite() {
    delete ik_;
    delete world_;
    delete scene_;
  }

  static Pose goalOf(const std::string& block) {
    const Task task = loadTask(test::modelPath("tasks/regrasp_" + block + ".task.json"));
    const SolveReport solved = solveStep(*scene_, task, 0);
    EXPECT_NE(solved.status, SolveReport::Status::Inconsistent);
    return solved.pose_world;
  }

  static RegraspPlan plan(const std::string& block, RegraspGraphPtr* graph_out = nullptr) {
    const RegraspGraphPtr graph = cache_.get(*scene_, block, *world_, **ik_);
    if (graph_out != nullptr) *graph_out = graph;
    RegraspQuery query;
    query.start_pose = scene_->body(block).pose;
    query.goal_pose = goalOf(block);
    return planRegrasp(*graph, *world_, **ik_, query);
  }

  // Independent of the planner's bookkeeping: the configuration reaches the grasp (FK), and
  // the arm holding the part there collides with nothing. In the regrasp area the part is
  // held `lift` above the table (the configurations put it down from there).
  static void expectHolds(const RegraspGraph& graph, const GraspChoice& choice,
                          const Pose& part_world, bool in_area) {
    const Grasp& grasp = graph.grasps()[static_cast<size_t>(choice.grasp)];
    Pose part = part_world;
    if (in_area) part.translation().z() += RegraspOptions().lift;
    const Pose tool = world_->arm().toolPose(Eigen::VectorXd(choice.q));
    const Pose expected = part * grasp.gripperPose(choice.theta, scene_->gripper) *
                          world_->gripper().mountPose().inverse();
    EXPECT_LT((tool.translation() - expected.translation()).norm(), 1e-6);
    EXPECT_LT(rotationDistance(tool, expected), 1e-6);
    const double opening = std::min(grasp.width, scene_->gripper.opening_max);
    CollisionQuery query;
    query.all_pairs = true;
    CollisionReport r;
    if (in_area) {
      r = world_->check(Eigen::VectorXd(choice.q), opening,
                        HeldPart{graph.part(), tool.inverse() * part}, query);
    } else {
      query.ignore_bodies = {graph.part()};
      r = world_->check(Eigen::VectorXd(choice.q), opening, std::nullopt, query);
    }
    EXPECT_FALSE(r.collision) << (r.pairs.empty() ? ""
                                                  : r.pairs[0].first + " / " + r.pairs[0].second);
  }

  // Faces of the block that touch the table where it starts (normal pointing down).
  static std::set<int> bottomFaces(const std::string& block) {
    std::set<int> out;
    const Body& body = scene_->body(block);
    for (const Face& f : body.geometry->faces()) {
      if (std::abs((body.pose.linear() * f.normal).z()) > 0.999) out.insert(f.index);
    }
    return out;
  }

  static Scene* scene_;
  static CollisionWorld* world_;
  static IkSolverPtr* ik_;
  static RegraspCache cache_;
};
Scene* RegraspTest::scene_ = nullptr;
CollisionWorld* RegraspTest::world_ = nullptr;
IkSolverPtr* RegraspTest::ik_ = nullptr;
RegraspCache RegraspTest::cache_;

// The stage contract: a plan reports Ok with its two phases timed; a query whose stop has
// fired (the operator's cancel, a passed deadline) reports that, not "impossible".
TEST_F(RegraspTest, TheReportFollowsTheStageContract) {
  const RegraspPlan p = plan("block_1");
  ASSERT_EQ(p.status, RegraspPlan::Status::Found) << p.stage.reason;
  EXPECT_EQ(p.stage.status, StageStatus::Ok);
  EXPECT_GT(p.stage.timing.total_ms, 0.0);
  ASSERT_EQ(p.stage.timing.phases_ms.size(), 2u);
  EXPECT_EQ(p.stage.timing.phases_ms[0].first, "grasps");
  EXPECT_EQ(p.stage.timing.phases_ms[1].first, "search");

  const RegraspGraphPtr graph = cache_.get(*scene_, "block_1", *world_, **ik_);
  RegraspQuery query;
  query.start_pose = scene_->body("block_1").pose;
  query.goal_pose = goalOf("block_1");
  std::atomic<bool> cancel{true};
  query.stop = StopCondition::after(0.0, &cancel);
  const RegraspPlan cancelled = planRegrasp(*graph, *world_, **ik_, query);
  EXPECT_EQ(cancelled.status, RegraspPlan::Status::Impossible);
  EXPECT_EQ(cancelled.stage.status, StageStatus::Cancelled);
  EXPECT_TRUE(cancelled.steps.empty());
  query.stop = StopCondition(StopCondition::Clock::now());  // a deadline already passed
  EXPECT_EQ(planRegrasp(*graph, *world_, **ik_, query).stage.status, StageStatus::Timeout);
}

TEST_F(RegraspTest, OnlyGraspsOnTheFacesUnderThePartPermitTheAssemblySoItIsTurnedOverOnce) {
  RegraspGraphPtr graph;
  const RegraspPlan p = plan("block_1", &graph);
  ASSERT_EQ(p.status, RegraspPlan::Status::Found) << p.stage.reason;
  ASSERT_EQ(p.steps.size(), 1u);
  const std::set<int> bottom = bottomFaces("block_1");  // top and bottom at the start
  // The assembly grasps are all on the faces that touched the table; no start grasp is.
  ASSERT_FALSE(p.final_grasps.empty());
  for (int j : p.final_grasps) {
    EXPECT_TRUE(bottom.count(graph->grasps()[static_cast<size_t>(j)].face)) << "grasp " << j;
  }
  for (int j : p.start_grasps) {
    EXPECT_FALSE(bottom.count(graph->grasps()[static_cast<size_t>(j)].face)) << "grasp " << j;
  }
  const RegraspStep& step = p.steps[0];
  // Turned over: it rests on a side face, neither the start's bottom nor its top.
  for (int f : graph->placements()[static_cast<size_t>(step.placement)].touching_faces) {
    EXPECT_FALSE(bottom.count(f));
  }
  EXPECT_EQ(step.put_down.grasp, p.start.grasp);
  EXPECT_EQ(step.pick_up.grasp, p.goal.grasp);
  EXPECT_TRUE(bottom.count(graph->grasps()[static_cast<size_t>(step.pick_up.grasp)].face));
  expectHolds(*graph, p.start, scene_->body("block_1").pose, false);
  expectHolds(*graph, step.put_down, step.part_world, true);
  expectHolds(*graph, step.pick_up, step.part_world, true);
  expectHolds(*graph, p.goal, goalOf("block_1"), false);
  // The part rests inside the regrasp area.
  EXPECT_TRUE(scene_->regrasp_area.contains(step.part_world.translation()));
  EXPECT_GT(p.joint_motion, 0.0);
}

TEST_F(RegraspTest, APartThatCannotBeTurnedOverDirectlyNeedsTwoRegrasps) {
  // block_2 is too tall on its wide faces for the regrasp area, and a wall beside it at the
  // start keeps the fingers off them.
  RegraspGraphPtr graph;
  const RegraspPlan p = plan("block_2", &graph);
  ASSERT_EQ(p.status, RegraspPlan::Status::Found) << p.stage.reason;
  ASSERT_EQ(p.steps.size(), 2u);
  EXPECT_EQ(p.steps[0].put_down.grasp, p.start.grasp);
  EXPECT_EQ(p.steps[0].pick_up.grasp, p.steps[1].put_down.grasp);
  EXPECT_EQ(p.steps[1].pick_up.grasp, p.goal.grasp);
  for (const RegraspStep& s : p.steps) {
    EXPECT_TRUE(graph->placementUse()[static_cast<size_t>(s.placement)].fits);
    expectHolds(*graph, s.put_down, s.part_world, true);
    expectHolds(*graph, s.pick_up, s.part_world, true);
  }
  // Two placements do not fit (standing on the wide faces, 6.5 cm tall under a 6 cm area).
  int misfits = 0;
  for (const PlacementUse& u : graph->placementUse()) {
    if (!u.fits) {
      ++misfits;
      EXPECT_NE(u.reason.find("height"), std::string::npos) << u.reason;
    }
  }
  EXPECT_EQ(misfits, 2);
}

TEST_F(RegraspTest, AnImpossibleCaseSaysWhichGraspsAreReachableAndWhichPermitTheAssembly) {
  // block_3 is too wide across one pair of faces, and on them too tall for the area.
  const RegraspPlan p = plan("block_3");
  EXPECT_EQ(p.status, RegraspPlan::Status::Impossible);
  EXPECT_TRUE(p.steps.empty());
  EXPECT_FALSE(p.start_grasps.empty());
  EXPECT_FALSE(p.final_grasps.empty());
  EXPECT_NE(p.stage.reason.find("pick the part up"), std::string::npos) << p.stage.reason;
  EXPECT_NE(p.stage.reason.find("permit the assembly"), std::string::npos) << p.stage.reason;
  EXPECT_NE(p.stage.reason.find("joined by no sequence"), std::string::npos) << p.stage.reason;
}

TEST_F(RegraspTest, AGoalNoGraspCanHoldIsImpossibleWithThatReason) {
  // The goal inside the table: no grasp holds it there.
  const RegraspGraphPtr graph = cache_.get(*scene_, "block_1", *world_, **ik_);
  RegraspQuery query;
  query.start_pose = scene_->body("block_1").pose;
  query.goal_pose = test::translation(0.45, 0.0, -0.2);
  const RegraspPlan p = planRegrasp(*graph, *world_, **ik_, query);
  EXPECT_EQ(p.status, RegraspPlan::Status::Impossible);
  EXPECT_TRUE(p.final_grasps.empty());
  EXPECT_NE(p.stage.reason.find("no grasp holds the part at its goal"), std::string::npos)
      << p.stage.reason;
}

TEST_F(RegraspTest, AGraspThatPicksUpAndAssemblesNeedsNoRegrasp) {
  // The goal: the same block a little further along the table, resting as it does now.
  const RegraspGraphPtr graph = cache_.get(*scene_, "block_1", *world_, **ik_);
  RegraspQuery query;
  query.start_pose = scene_->body("block_1").pose;
  query.goal_pose = scene_->body("block_1").pose * test::translation(0.0, 0.05, 0.0);
  const RegraspPlan p = planRegrasp(*graph, *world_, **ik_, query);
  ASSERT_EQ(p.status, RegraspPlan::Status::Direct) << p.stage.reason;
  EXPECT_TRUE(p.steps.empty());
  EXPECT_EQ(p.start.grasp, p.goal.grasp);
}

TEST_F(RegraspTest, StartingWithThePartInHandFindsTheSameNumberOfRegrasps) {
  RegraspGraphPtr graph;
  const RegraspPlan resting = plan("block_2", &graph);
  ASSERT_EQ(resting.status, RegraspPlan::Status::Found);
  RegraspQuery query;
  query.in_hand = std::make_pair(resting.start.grasp, resting.start.theta);
  query.goal_pose = goalOf("block_2");
  const RegraspPlan p = planRegrasp(*graph, *world_, **ik_, query);
  ASSERT_EQ(p.status, RegraspPlan::Status::Found) << p.stage.reason;
  EXPECT_EQ(p.steps.size(), 2u);
  EXPECT_EQ(p.start_grasps, std::vector<int>{resting.start.grasp});
  query.in_hand = std::make_pair(1000, 0.0);
  test::expectError([&] { planRegrasp(*graph, *world_, **ik_, query); }, "", "in_hand",
                    "not one of");
}

TEST_F(RegraspTest, ThePartInHandIsRecognisedAmongTheGraspsOnTheCommandLine) {
  RegraspGraphPtr graph;
  const RegraspPlan resting = plan("block_2", &graph);
  ASSERT_EQ(resting.status, RegraspPlan::Status::Found);
  const Grasp& g = graph->grasps()[static_cast<size_t>(resting.start.grasp)];
  const Pose in_part = g.gripperPose(resting.start.theta + 0.01, scene_->gripper);
  const auto match = matchGrasp(*graph, scene_->gripper, in_part);
  ASSERT_TRUE(match.has_value());
  EXPECT_EQ(match->first, resting.start.grasp);
  EXPECT_NEAR(match->second, resting.start.theta + 0.01, 1e-9);
  // Moved along the edge: no grasp is there.
  EXPECT_FALSE(matchGrasp(*graph, scene_->gripper, in_part * test::translation(0.01, 0, 0)));

  std::ifstream in(test::modelPath("scenes/regrasp.scene.json"));
  nlohmann::json s = nlohmann::json::parse(in);
  s["robot"]["urdf"] = test::modelPath("robots/puma560/puma560.urdf");
  const Pose in_tool = scene_->gripper.mount_pose * in_part.inverse();
  const Eigen::Vector3d rpy = rpyFromRotation(in_tool.linear());
  s["state"] = {
      {"held",
       {{"part", "block_2"},
        {"pose_in_tool",
         {{"xyz",
           {in_tool.translation().x(), in_tool.translation().y(), in_tool.translation().z()}},
          {"rpy", {rpy.x(), rpy.y(), rpy.z()}}}}}}};
  const std::string dir = test::tempDir();
  std::ofstream(dir + "/held.scene.json") << s.dump(2);
  const test::CliResult r = test::runCli("regrasp --scene " + dir + "/held.scene.json --task " +
                                         test::modelPath("tasks/regrasp_block_2.task.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["start_in_hand"].get<bool>());
  // The grasp recognised holds the gripper where it is held (a grasp of the graph may have a
  // twin at the same pose: either is the one in hand).
  const int in_hand = j["start_grasp"]["grasp"].get<int>();
  ASSERT_GE(in_hand, 0);
  ASSERT_LT(in_hand, static_cast<int>(graph->grasps().size()));
  const Pose recognised = graph->grasps()[static_cast<size_t>(in_hand)].gripperPose(
      j["start_grasp"]["theta"].get<double>(), scene_->gripper);
  EXPECT_LT((recognised.translation() - in_part.translation()).norm(), 0.002);
  EXPECT_LT(rotationDistance(recognised, in_part), 2.0 * M_PI / 180.0);
  EXPECT_EQ(j["regrasps"], 2);
  // Held some other way: named as bad input.
  const Pose odd = scene_->gripper.mount_pose * (in_part * test::translation(0.02, 0, 0)).inverse();
  s["state"]["held"]["pose_in_tool"]["xyz"] = {odd.translation().x(), odd.translation().y(),
                                               odd.translation().z()};
  std::ofstream(dir + "/odd_held.scene.json") << s.dump(2);
  const test::CliResult bad =
      test::runCli("regrasp --scene " + dir + "/odd_held.scene.json --task " +
                   test::modelPath("tasks/regrasp_block_2.task.json"));
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("state.held.pose_in_tool"), std::string::npos) << bad.err;
}

TEST_F(RegraspTest, TheMapsHoldExactlyTheSamplesWhereTheArmHoldsThePartFreely) {
  const RegraspGraphPtr graph = cache_.get(*scene_, "block_1", *world_, **ik_);
  ASSERT_EQ(graph->thetaCount(), 36);
  ASSERT_EQ(graph->phiCount(), 36);
  const Pose mount_inverse = world_->gripper().mountPose().inverse();
  int checked_valid = 0, checked_invalid = 0;
  for (int i = 0; i < static_cast<int>(graph->placements().size()); ++i) {
    for (int j = 0; j < static_cast<int>(graph->grasps().size()); ++j) {
      const ThetaPhiMap& m = graph->map(i, j);
      const Grasp& grasp = graph->grasps()[static_cast<size_t>(j)];
      for (int k = 0; k < m.n_phi; k += 7) {
        for (int t = 0; t < m.n_theta; ++t) {
          Pose part = graph->partPose(i, k);
          part.translation().z() += RegraspOptions().lift;
          const Pose tool =
              part * grasp.gripperPose(graph->thetaAt(t), scene_->gripper) * mount_inverse;
          const IkSolutions ik = (*ik_)->solve(tool);
          bool any_free = false;
          const double opening = std::min(grasp.width, scene_->gripper.opening_max);
          for (const IkJoints& q : ik.solutions) {
            any_free = any_free || !world_
                                        ->check(Eigen::VectorXd(q), opening,
                                                HeldPart{"block_1", tool.inverse() * part})
                                        .collision;
          }
          // Outside the grasping range the fingers would cut the part: never valid.
          bool in_range = false;
          for (const AngleInterval& r : grasp.range) {
            in_range = in_range || r.contains(graph->thetaAt(t)) ||
                       r.contains(graph->thetaAt(t) + 1e-9) || r.contains(graph->thetaAt(t) - 1e-9);
          }
          if (m.valid(k, t)) {
            ++checked_valid;
            EXPECT_TRUE(any_free && in_range) << i << "/" << j << " phi " << k << " theta " << t;
          } else if (in_range && !any_free) {
            ++checked_invalid;  // no IK branch holds it there freely
          } else if (in_range && any_free) {
            // Only the gripper too close to the table top (within table_clearance with the part
            // resting on it) is decided without the arm.
            ++checked_invalid;
            const Pose g =
                graph->partPose(i, k) * grasp.gripperPose(graph->thetaAt(t), scene_->gripper);
            bool dips = false;
            for (const GripperBox& box : world_->gripper().boxes(opening)) {
              for (int c = 0; c < 8; ++c) {
                const Eigen::Vector3d corner((c & 1 ? 0.5 : -0.5) * box.size.x(),
                                             (c & 2 ? 0.5 : -0.5) * box.size.y(),
                                             (c & 4 ? 0.5 : -0.5) * box.size.z());
                dips = dips || (g * box.pose * corner).z() <
                                   scene_->regrasp_area.min.z() + RegraspOptions().table_clearance;
              }
            }
            EXPECT_TRUE(dips) << i << "/" << j << " phi " << k << " theta " << t;
          }
        }
      }
    }
  }
  EXPECT_GT(checked_valid, 100);
  EXPECT_GT(checked_invalid, 10);
}

TEST_F(RegraspTest, TheGraphEdgesFollowThePapersRules) {
  const RegraspGraphPtr graph = cache_.get(*scene_, "block_1", *world_, **ik_);
  for (const RegraspGraph::PlacementEdge& e : graph->placementEdges()) {
    EXPECT_FALSE(graph->map(e.from, e.grasp).empty());
    EXPECT_FALSE(graph->map(e.to, e.grasp).empty());
  }
  const std::vector<RegraspGraph::GraspEdge> edges = graph->graspEdges();
  ASSERT_FALSE(edges.empty());
  for (const RegraspGraph::GraspEdge& e : edges) {
    EXPECT_TRUE(graph->map(e.placement, e.from).phiValid(e.phi));
    EXPECT_TRUE(graph->map(e.placement, e.to).phiValid(e.phi));
  }
  for (const auto& [i, j] : graph->vertices()) EXPECT_FALSE(graph->map(i, j).empty());
}

TEST_F(RegraspTest, GraphsAreCachedPerPartGripperAndWorkcell) {
  RegraspCache cache;
  const RegraspGraphPtr a = cache.get(*scene_, "block_3", *world_, **ik_);
  // Another task, the part elsewhere: the same graph.
  Scene moved = *scene_;
  moved.setPose("block_3", test::translation(0.5, 0.0, 0.0175));
  EXPECT_EQ(cache.get(moved, "block_3", *world_, **ik_), a);
  EXPECT_EQ(cache.builds(), 1);
  // A changed workcell (an obstacle moved), gripper or resolution: rebuilt.
  Scene changed = *scene_;
  changed.setPose("start_wall", test::translation(0.3, -0.42, 0.03));
  const CollisionWorld changed_world = makeCollisionWorld(changed);
  EXPECT_NE(cache.get(changed, "block_3", changed_world, **ik_), a);
  EXPECT_EQ(cache.builds(), 2);
  Scene other_gripper = *scene_;
  other_gripper.gripper.finger.z() = 0.07;
  const CollisionWorld gripper_world = makeCollisionWorld(other_gripper);
  cache.get(other_gripper, "block_3", gripper_world, **ik_);
  EXPECT_EQ(cache.builds(), 3);
  RegraspOptions fine;
  fine.resolution = 5.0 * kPi / 180.0;
  cache.get(*scene_, "block_3", *world_, **ik_, fine);
  EXPECT_EQ(cache.builds(), 4);
  EXPECT_EQ(cache.get(*scene_, "block_3", *world_, **ik_), a);
  EXPECT_EQ(cache.size(), 4);
}

TEST_F(RegraspTest, BuildingTwiceGivesTheSameMaps) {
  const RegraspGraphPtr a = buildRegraspGraph(*scene_, "block_2", *world_, **ik_);
  const RegraspGraphPtr b = buildRegraspGraph(*scene_, "block_2", *world_, **ik_);
  ASSERT_EQ(a->grasps().size(), b->grasps().size());
  for (int i = 0; i < static_cast<int>(a->placements().size()); ++i) {
    for (int j = 0; j < static_cast<int>(a->grasps().size()); ++j) {
      EXPECT_EQ(a->map(i, j).cell, b->map(i, j).cell);
    }
  }
}

TEST_F(RegraspTest, BadInputNamesTheField) {
  Scene empty_area = *scene_;
  empty_area.regrasp_area.max = empty_area.regrasp_area.min;
  test::expectError([&] { buildRegraspGraph(empty_area, "block_1", *world_, **ik_); },
                    scene_->source, "regrasp_area", "empty");
  RegraspOptions zero;
  zero.resolution = 0.0;
  test::expectError([&] { buildRegraspGraph(*scene_, "block_1", *world_, **ik_, zero); },
                    scene_->source, "resolution", "positive");
  RegraspOptions odd;
  odd.resolution = 7.0 * kPi / 180.0;
  test::expectError([&] { buildRegraspGraph(*scene_, "block_1", *world_, **ik_, odd); },
                    scene_->source, "resolution", "whole number");
  RegraspOptions nan;
  nan.resolution = std::nan("");
  test::expectError([&] { buildRegraspGraph(*scene_, "block_1", *world_, **ik_, nan); },
                    scene_->source, "resolution", "positive");
  test::expectError([&] { buildRegraspGraph(*scene_, "nothing", *world_, **ik_); }, scene_->source,
                    "part", "no body named 'nothing'");
  test::expectError([&] { buildRegraspGraph(*scene_, "table", *world_, **ik_); }, scene_->source,
                    "part", "not a part");
  const RegraspGraphPtr graph = cache_.get(*scene_, "block_1", *world_, **ik_);
  RegraspQuery neither;
  test::expectError([&] { planRegrasp(*graph, *world_, **ik_, neither); }, "", "start", "either");
  RegraspQuery not_finite;
  not_finite.start_pose = scene_->body("block_1").pose;
  not_finite.goal_pose.translation().x() = std::nan("");
  test::expectError([&] { planRegrasp(*graph, *world_, **ik_, not_finite); }, "", "pose",
                    "not finite");
}

// ---- The command line -------------------------------------------------------------------

TEST(RegraspCli, PlacementsListsEveryHullFaceWithItsMargin) {
  const test::CliResult r = test::runCli(
      "placements --scene " + test::modelPath("scenes/regrasp.scene.json") + " --part block_2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["stable_count"], 6);
  ASSERT_EQ(j["placements"].size(), 6u);
  int fitting = 0;
  for (const auto& p : j["placements"]) {
    EXPECT_TRUE(p["stable"].get<bool>());
    EXPECT_GT(p["margin"].get<double>(), 0.0);
    EXPECT_EQ(p["touching_faces"].size(), 1u);
    fitting += p["fits_regrasp_area"].get<bool>() ? 1 : 0;
  }
  EXPECT_EQ(fitting, 4);
}

TEST(RegraspCli, RegraspPrintsTheSequenceOrWhyThereIsNone) {
  const std::string scene = test::modelPath("scenes/regrasp.scene.json");
  const test::CliResult one = test::runCli("regrasp --scene " + scene + " --task " +
                                           test::modelPath("tasks/regrasp_block_1.task.json"));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const nlohmann::json j = nlohmann::json::parse(one.out);
  EXPECT_EQ(j["status"], "found");
  EXPECT_EQ(j["regrasps"], 1);
  ASSERT_EQ(j["steps"].size(), 1u);
  EXPECT_EQ(j["steps"][0]["put_down"]["q"].size(), 6u);
  EXPECT_EQ(j["steps"][0]["pick_up"]["q"].size(), 6u);
  EXPECT_TRUE(j["graph"].contains("build_ms"));

  const test::CliResult none = test::runCli("regrasp --scene " + scene + " --task " +
                                            test::modelPath("tasks/regrasp_block_3.task.json"));
  EXPECT_EQ(none.exit_code, 1) << none.err;
  const nlohmann::json n = nlohmann::json::parse(none.out);
  EXPECT_EQ(n["status"], "impossible");
  EXPECT_FALSE(n["reachable_grasps"].empty());
  EXPECT_FALSE(n["assembly_grasps"].empty());
  EXPECT_NE(none.err.find("joined by no sequence"), std::string::npos) << none.err;

  const test::CliResult zero =
      test::runCli("regrasp --scene " + scene + " --task " +
                   test::modelPath("tasks/regrasp_block_1.task.json") + " --resolution 0");
  EXPECT_EQ(zero.exit_code, 2);
  EXPECT_NE(zero.err.find("--resolution"), std::string::npos) << zero.err;
}

TEST(RegraspCli, AnEmptyRegraspAreaIsBadInput) {
  // A copy of the bundled scene whose regrasp area has no height.
  std::ifstream in(test::modelPath("scenes/regrasp.scene.json"));
  nlohmann::json s = nlohmann::json::parse(in);
  s["regrasp_area"]["max"][2] = 0.0;
  const std::string dir = test::tempDir();
  s["robot"]["urdf"] = test::modelPath("robots/puma560/puma560.urdf");
  const std::string file = dir + "/empty_area.scene.json";
  std::ofstream(file) << s.dump(2);
  const test::CliResult r = test::runCli("regrasp --scene " + file + " --task " +
                                         test::modelPath("tasks/regrasp_block_1.task.json"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("regrasp_area"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("empty_area.scene.json"), std::string::npos) << r.err;
}

// An STL of two cubes, the smaller inside out: closed, positive volume, and a centre of mass
// outside both.
void writeInconsistentStl(const std::string& path) {
  std::ofstream out(path);
  out << "solid odd\n";
  const auto cube = [&](const Eigen::Vector3d& c, double h, bool inverted) {
    const Polyhedron box = Polyhedron::box(Eigen::Vector3d::Constant(2 * h));
    for (const Eigen::Vector3i& t : box.triangles()) {
      const Eigen::Vector3d a = box.vertices()[t[0]] + c;
      const Eigen::Vector3d b = box.vertices()[t[inverted ? 2 : 1]] + c;
      const Eigen::Vector3d d = box.vertices()[t[inverted ? 1 : 2]] + c;
      const Eigen::Vector3d n = (b - a).cross(d - a).normalized();
      out << "facet normal " << n.x() << " " << n.y() << " " << n.z() << "\nouter loop\n";
      for (const Eigen::Vector3d& v : {a, b, d}) {
        out << "vertex " << v.x() << " " << v.y() << " " << v.z() << "\n";
      }
      out << "endloop\nendfacet\n";
    }
  };
  cube(Eigen::Vector3d::Zero(), 0.02, false);
  cube(Eigen::Vector3d(0.12, 0, 0), 0.018, true);
  out << "endsolid odd\n";
}

TEST(RegraspCli, APartWhoseCentreOfMassLiesOutsideItsHullIsBadInput) {
  const std::string dir = test::tempDir();
  writeInconsistentStl(dir + "/odd.stl");
  std::ifstream in(test::modelPath("scenes/regrasp.scene.json"));
  nlohmann::json s = nlohmann::json::parse(in);
  s["robot"]["urdf"] = test::modelPath("robots/puma560/puma560.urdf");
  for (auto& body : s["bodies"]) {
    if (body["name"] == "block_1") body["shape"] = {{"mesh", "odd.stl"}, {"scale", 1}};
  }
  const std::string file = dir + "/odd.scene.json";
  std::ofstream(file) << s.dump(2);
  const test::CliResult r = test::runCli("placements --scene " + file + " --part block_1");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("odd.stl"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("centre of mass"), std::string::npos) << r.err;
  const test::CliResult g = test::runCli("regrasp --scene " + file + " --task " +
                                         test::modelPath("tasks/regrasp_block_1.task.json"));
  EXPECT_EQ(g.exit_code, 2) << g.err;
  EXPECT_NE(g.err.find("odd.stl"), std::string::npos) << g.err;
}

}  // namespace
}  // namespace handey
