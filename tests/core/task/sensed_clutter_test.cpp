// What the range finder saw is an obstacle for every motion of a plan: the plan records the
// boxes it was planned against, validation checks every move against them (and refuses a plan
// through them with the pair and the depth), and re-simulated against the truth, with the
// clutter as the solid it is, the plans of the bundled tasks keep clear of it.

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan.hpp"
#include "core/task/plan_validator.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The plan re-simulated in the world as it really is: the clutter a solid obstacle, the part
// where it really is when the gripper closes on it.
ValidationReport againstTheTruth(const Scene& scene, const Task& task, const Plan& plan) {
  Scene truth;
  truth.name = scene.name;
  truth.source = scene.source;
  truth.base_dir = scene.base_dir;
  truth.robot = scene.robot;
  truth.gripper = scene.gripper;
  truth.range_finder = scene.range_finder;
  truth.v_area = scene.v_area;
  truth.regrasp_area = scene.regrasp_area;
  truth.state = scene.state;
  ValidationOptions options;
  for (const Body& b : scene.bodies()) {
    Body copy = b;
    if (copy.role == BodyRole::Clutter) {
      copy.role = BodyRole::Obstacle;
      options.watched_bodies.push_back(copy.name);
    }
    truth.addBody(copy);
  }
  for (const NamedFrame& f : scene.frames()) truth.addFrame(f);
  options.held_from_world = true;
  options.check_fingerprint = false;
  options.position_tolerance = 0.005;
  options.angle_tolerance = 3.0 * M_PI / 180.0;
  options.contact_tolerance = 0.005;  // what the localizer may be off by
  return validatePlan(truth, task, plan, options);
}

struct Case {
  std::string scene, task;
};

Plan planOf(const Case& c, Scene* scene_out = nullptr, Task* task_out = nullptr) {
  const Scene scene = loadScene(test::modelPath(c.scene));
  const Task task = loadTask(test::modelPath(c.task));
  if (scene_out) *scene_out = scene;
  if (task_out) *task_out = task;
  return planTask(scene, task);
}

TEST(SensedClutter, ThePlanRecordsWhatWasSeenAndKeepsClearOfTheTrueClutter) {
  Scene scene;
  Task task;
  const Plan plan = planOf({"scenes/figure1.scene.json", "tasks/figure1.task.json"}, &scene, &task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  ASSERT_EQ(plan.task_steps.size(), 1u);
  ASSERT_TRUE(plan.task_steps[0].sensed.has_value());
  const SensedOccupancy& sensed = *plan.task_steps[0].sensed;
  EXPECT_GT(sensed.boxes.size(), 10u);
  EXPECT_GT(sensed.clutter_pixels, 500);
  EXPECT_NE(sensed.source.find("simulated"), std::string::npos);
  EXPECT_NE(sensed.policy.find("clutter"), std::string::npos);
  bool timed = false;
  for (const auto& [stage, ms] : plan.timing_ms) timed = timed || stage == "occupancy";
  EXPECT_TRUE(timed);
  const ValidationReport truth = againstTheTruth(scene, task, plan);
  EXPECT_TRUE(truth.ok) << (truth.problems.empty() ? "" : truth.problems.front());
  EXPECT_TRUE(truth.watched_hits.empty());
  EXPECT_GE(truth.watched_clearance, 0.003)
      << truth.watched_pair.first << " / " << truth.watched_pair.second;
}

TEST(SensedClutter, AMoveThroughWhatWasSeenIsRefusedWithThePairAndTheDepth) {
  Scene scene;
  Task task;
  Plan plan = planOf({"scenes/figure1.scene.json", "tasks/figure1.task.json"}, &scene, &task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  ASSERT_TRUE(validatePlan(scene, task, plan).ok);
  // A box around the gripper where the approach ends (the grasp), as if the sensor had seen
  // something there.
  const PlanOp* approach = nullptr;
  for (const PlanOp& op : plan.ops) {
    if (op.kind == PlanOp::Kind::Move && op.purpose == "approach") approach = &op;
  }
  ASSERT_NE(approach, nullptr);
  const CollisionWorld world = makeCollisionWorld(scene);
  const Pose g = world.arm().toolPose(approach->path.back()) * world.gripper().mountPose();
  const Eigen::Vector3d finger = g * Eigen::Vector3d(0.0, approach->opening / 2 + 0.006, 0.07);
  plan.task_steps[0].sensed->boxes.push_back(SensedOccupancy::box(
      finger - Eigen::Vector3d::Constant(0.01), finger + Eigen::Vector3d::Constant(0.01)));
  const ValidationReport r = validatePlan(scene, task, plan);
  ASSERT_FALSE(r.ok);
  bool named = false;
  for (const std::string& p : r.problems) {
    named = named ||
            (p.find("/ sensed") != std::string::npos && p.find("mm deep") != std::string::npos &&
             p.find("approach") != std::string::npos);
  }
  EXPECT_TRUE(named) << r.problems.front();
  // Without the box the same plan passes: what was seen is what the plan says it saw.
  plan.task_steps[0].sensed->boxes.pop_back();
  EXPECT_TRUE(validatePlan(scene, task, plan).ok);
}

TEST(SensedClutter, WithoutAVAreaThePlanSaysTheClutterIsNotAvoided) {
  // An empty V-area: A is looked for in the whole map, not known to rest on the table, and no
  // occupancy model can be built; the plan says so.
  Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  scene.v_area.max = scene.v_area.min;
  const Plan plan = planTask(scene, loadTask(test::modelPath("tasks/figure1.task.json")));
  ASSERT_FALSE(plan.task_steps.empty()) << plan.failed_stage << ": " << plan.failure_reason;
  ASSERT_TRUE(plan.task_steps[0].sensed.has_value());
  EXPECT_TRUE(plan.task_steps[0].sensed->boxes.empty());
  EXPECT_NE(plan.task_steps[0].sensed->note.find("not avoided"), std::string::npos)
      << plan.task_steps[0].sensed->note;
}

TEST(SensedClutter, ThePlanFileKeepsTheBoxesAndRefusesAMalformedOne) {
  const Plan plan = planOf({"scenes/figure1.scene.json", "tasks/figure1.task.json"});
  ASSERT_EQ(plan.status, Plan::Status::Ok);
  const std::string text = planToJson(plan);
  const Plan back = parsePlan(text, "p.plan.json");
  ASSERT_TRUE(back.task_steps[0].sensed.has_value());
  const SensedOccupancy& a = *plan.task_steps[0].sensed;
  const SensedOccupancy& b = *back.task_steps[0].sensed;
  ASSERT_EQ(a.boxes.size(), b.boxes.size());
  for (size_t k = 0; k < a.boxes.size(); ++k) {
    EXPECT_LT((a.boxes[k] - b.boxes[k]).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_EQ(a.policy, b.policy);
  EXPECT_EQ(planDigest(plan), planDigest(back));
  // A box whose max is below its min, and one of five numbers.
  nlohmann::json j = nlohmann::json::parse(text);
  auto& box = j["task_steps"][0]["sensed"]["boxes"][0];
  std::swap(box[0], box[3]);
  test::expectError([&] { parsePlan(j.dump(), "p.plan.json"); }, "p.plan.json",
                    "task_steps[0].sensed.boxes[0]", "max above its min");
  std::swap(box[0], box[3]);
  box.erase(box.begin());
  test::expectError([&] { parsePlan(j.dump(), "p.plan.json"); }, "p.plan.json",
                    "task_steps[0].sensed.boxes[0]", "");
  // The digest binds the boxes: a plan whose boxes were edited is another plan.
  Plan edited = plan;
  edited.task_steps[0].sensed->boxes.pop_back();
  EXPECT_NE(planDigest(plan), planDigest(edited));
}

// Every task of the bundled suite, re-simulated against the truth: clear of the clutter by the
// 3 mm the README states (an independent re-simulation once found five of these plans, among
// them figure1_00, figure1_06, figure1_09, regrasp_02 and regrasp_03, driving 1 to 31 mm into
// clutter boxes the range finder saw).
std::vector<std::pair<std::string, std::string>> suiteTasks() {
  const nlohmann::json suite = nlohmann::json::parse(
      std::ifstream(test::modelPath("bench/suite.json")), nullptr, true, false);
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& t : suite.at("tasks")) {
    out.emplace_back(t.at("scene").get<std::string>(), t.at("task").get<std::string>());
  }
  return out;
}

class BundledPlan : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(BundledPlan, KeepsClearOfTheTrueClutter) {
  const auto& [scene_file, task_file] = GetParam();
  Scene scene;
  Task t;
  const Plan plan = planOf({"bench/" + scene_file, "bench/" + task_file}, &scene, &t);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  const ValidationReport truth = againstTheTruth(scene, t, plan);
  EXPECT_TRUE(truth.ok) << (truth.problems.empty() ? "" : truth.problems.front());
  EXPECT_TRUE(truth.watched_hits.empty()) << truth.watched_hits.front();
  EXPECT_GE(truth.watched_clearance, 0.003)
      << truth.watched_pair.first << " / " << truth.watched_pair.second;
}

INSTANTIATE_TEST_SUITE_P(Suite, BundledPlan, ::testing::ValuesIn(suiteTasks()),
                         [](const auto& info) {
                           std::string name = info.param.first;
                           return name.substr(0, name.find('.'));
                         });

}  // namespace
}  // namespace handey
