// The re-simulation against the truth (ValidationOptions::held_from_world), as the generated
// benchmark uses it: the part is taken into the hand where it really lies, the closing jaws
// square it and slide it to their middle when it is within their open span, and what the
// localizer missed is a note; a part beyond the jaws' reach is a fault.

#include <gtest/gtest.h>

#include "core/collision/collision_world.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_validator.hpp"
#include "core/task/task_generator.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/generated_task.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

struct Planned {
  Scene scene;
  Task task;
  Plan plan;
  Eigen::Vector3d closing = Eigen::Vector3d::Zero();  // the jaws' closing axis at the grasp
};

Planned figure1Plan() {
  Planned p;
  p.scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  p.task = loadTask(test::modelPath("tasks/figure1.task.json"));
  p.plan = planTask(p.scene, p.task);
  const CollisionWorld world = makeCollisionWorld(p.scene);
  for (size_t k = 1; k < p.plan.ops.size(); ++k) {
    if (p.plan.ops[k].kind != PlanOp::Kind::Close) continue;
    const Pose g =
        world.arm().toolPose(p.plan.ops[k - 1].path.back()) * world.gripper().mountPose();
    p.closing = g.linear().col(1);
    break;
  }
  return p;
}

ValidationOptions truthOptions() {
  ValidationOptions o;
  o.held_from_world = true;
  o.check_fingerprint = false;
  o.position_tolerance = 0.005;
  o.angle_tolerance = 3.0 * M_PI / 180.0;
  return o;
}

TEST(TruthCheck, APartALittleOffIsCentredAndSquaredByTheJaws) {
  Planned p = figure1Plan();
  ASSERT_EQ(p.plan.status, Plan::Status::Ok) << p.plan.failure_reason;
  ASSERT_GT(p.closing.norm(), 0.5);
  // The part really lies 2 mm along the closing axis and 2 degrees about the vertical off
  // where the plan located it.
  Scene truth = p.scene;
  Pose off = p.plan.task_steps[0].located_pose;
  off.linear() = Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * off.linear();
  off.translation() += 0.002 * p.closing;
  truth.setPose("A", off);
  const ValidationOptions options = truthOptions();
  const ValidationReport r = validatePlan(truth, p.task, p.plan, options);
  EXPECT_TRUE(r.ok) << (r.problems.empty() ? "" : r.problems.front());
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes.front().find("the closing jaws took it"), std::string::npos) << r.notes.front();
  // The plain check holds the plan to its own belief (its sense puts A where it was located).
  ValidationOptions plain;
  plain.check_fingerprint = false;
  EXPECT_TRUE(validatePlan(truth, p.task, p.plan, plain).ok);  // it takes the sensed pose
}

TEST(TruthCheck, APartBeyondTheJawsOpenSpanIsAFault) {
  Planned p = figure1Plan();
  ASSERT_EQ(p.plan.status, Plan::Status::Ok);
  // 9 mm along the closing axis: more than the 5 mm the open fingers leave on either side.
  Scene truth = p.scene;
  Pose off = p.plan.task_steps[0].located_pose;
  off.translation() += 0.009 * p.closing;
  truth.setPose("A", off);
  const ValidationReport r = validatePlan(truth, p.task, p.plan, truthOptions());
  EXPECT_FALSE(r.ok);
}

// A part taken from the side: the jaws' closing axis is horizontal and their approach nearly
// so. A part resting on the table a few degrees off turns about the vertical as the pads close
// (not about the approach axis), and about the vertical through the grip point, not through
// the flange a hand's length away.
TEST(TruthCheck, APartTakenFromTheSideIsSquaredAboutTheVertical) {
  // Seed 5, task 38: a square peg 20.1 mm across, upright, into a hole without clearance,
  // which the UR5 takes from the side.
  const std::optional<GeneratedTask> generated = test::generatedTask(5, 38);
  if (!generated) GTEST_SKIP() << "../shared/data/robots is absent: the UR5 and ABB cells need it";
  const GeneratedTask& t = *generated;
  ASSERT_TRUE(t.hasCategory("fixture:hole")) << t.name;
  InterpreterOptions options;
  options.seed = t.seed;
  const Plan plan = planTask(t.scene, t.task, options);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  const CollisionWorld world = makeCollisionWorld(t.scene);
  Pose g = Pose::Identity();
  for (size_t k = 1; k < plan.ops.size(); ++k) {
    if (plan.ops[k].kind != PlanOp::Kind::Close) continue;
    g = world.arm().toolPose(plan.ops[k - 1].path.back()) * world.gripper().mountPose();
    break;
  }
  ASSERT_LT(std::abs(g.linear().col(1).z()), 0.2) << "the closing axis is not horizontal";
  ASSERT_LT(std::abs(g.linear().col(2).z()), 0.5)
      << "the grasp is not from the side: " << g.linear().col(2).transpose();
  // The truth: A 6 degrees about the vertical through its centre off where it was located.
  Scene truth = t.scene;
  for (const std::string& c : t.clutter) truth.removeBody(c);
  Pose off = plan.task_steps[0].located_pose;
  off.linear() = Eigen::AngleAxisd(6.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * off.linear();
  truth.setPose("A", off);
  ValidationOptions vo = truthOptions();
  vo.contact_tolerance = 0.001;
  vo.symmetry_tolerance = 0.001;
  const ValidationReport r = validatePlan(truth, t.task, plan, vo);
  EXPECT_TRUE(r.ok) << (r.problems.empty() ? "" : r.problems.front());
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes.front().find("the closing jaws took it"), std::string::npos) << r.notes.front();
}

TEST(TruthCheck, APartHalfATurnOffThroughANearSymmetryIsTheSameSolid) {
  // g8_0049: a chamfered profile whose hidden lower chamfers differ by 2.9 mm: the range
  // finder cannot tell it from its half turn about the vertical. The truth is the other one of
  // the two, whichever the localizer answered.
  const std::optional<GeneratedTask> generated = test::generatedTask(8, 49);
  if (!generated) GTEST_SKIP() << "../shared/data/robots is absent: the ABB cell needs it";
  const GeneratedTask& t = *generated;
  ASSERT_NE(t.description.find("chamfered"), std::string::npos) << t.description;
  InterpreterOptions options;
  options.seed = t.seed;
  const Plan plan = planTask(t.scene, t.task, options);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  const Pose located = plan.task_steps[0].located_pose;
  const Polyhedron& shape = *t.scene.findBody("A")->geometry;
  Pose turn = Pose::Identity();
  const Eigen::Vector3d up = located.linear().transpose() * Eigen::Vector3d::UnitZ();
  turn.linear() = Eigen::AngleAxisd(M_PI, up).toRotationMatrix();
  turn.translation() = shape.bounds().center() - turn.linear() * shape.bounds().center();
  Scene truth = t.scene;
  for (const std::string& c : t.clutter) truth.removeBody(c);
  truth.setPose("A", located * turn);
  ValidationOptions vo = truthOptions();
  vo.contact_tolerance = 0.001;
  vo.symmetry_tolerance = 0.001;
  ValidationReport r = validatePlan(truth, t.task, plan, vo);
  EXPECT_FALSE(r.ok);
  bool named = false;
  for (const std::string& p : r.problems)
    named = named || p.find("does not end at its final pose") != std::string::npos;
  EXPECT_TRUE(named) << (r.problems.empty() ? "" : r.problems.front());
  vo.symmetry_tolerance = kSameSolidTolerance;
  r = validatePlan(truth, t.task, plan, vo);
  EXPECT_TRUE(r.ok) << (r.problems.empty() ? "" : r.problems.front());
  ASSERT_EQ(r.near_symmetries.size(), 1u);
  EXPECT_NE(r.near_symmetries.front().find("a near-symmetry of the part"), std::string::npos)
      << r.near_symmetries.front();
}

}  // namespace
}  // namespace handey
