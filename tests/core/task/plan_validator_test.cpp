// The plan validator on a hand-made plan of the Figure-1 task: the plan passes, and each rule
// broken once is reported with the operation named.

#include "core/task/plan_validator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>

#include "core/collision/collision_world.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::HandPlan;

class PlanValidatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { hand_ = std::make_unique<HandPlan>(test::makeFigure1HandPlan()); }
  static void TearDownTestSuite() { hand_.reset(); }

  void SetUp() override {
    ASSERT_TRUE(hand_->ok) << hand_->why;
    plan_ = hand_->plan;
  }

  ValidationReport validate(const Plan& plan) const {
    return validatePlan(hand_->scene, hand_->task, plan);
  }
  ValidationReport validate(const Scene& scene, const Plan& plan) const {
    return validatePlan(scene, hand_->task, plan);
  }

  /// Index of the first op of that kind and purpose.
  int opIndex(PlanOp::Kind kind, const std::string& purpose = "") const {
    for (size_t i = 0; i < plan_.ops.size(); ++i) {
      const PlanOp& op = plan_.ops[i];
      if (op.kind == kind && (purpose.empty() || op.purpose == purpose)) return static_cast<int>(i);
    }
    ADD_FAILURE() << "no op " << toString(kind) << " " << purpose;
    return 0;
  }

  static std::string all(const ValidationReport& r) {
    std::string text;
    for (const std::string& p : r.problems) text += p + "\n";
    return text;
  }

  /// True when some problem starts with the op's label and contains `text`.
  static bool reports(const ValidationReport& r, int op, const std::string& text) {
    const std::string label = "op " + std::to_string(op) + " (";
    return std::any_of(r.problems.begin(), r.problems.end(), [&](const std::string& p) {
      return p.rfind(label, 0) == 0 && p.find(text) != std::string::npos;
    });
  }
  static bool reportsAnywhere(const ValidationReport& r, const std::string& text) {
    return std::any_of(r.problems.begin(), r.problems.end(),
                       [&](const std::string& p) { return p.find(text) != std::string::npos; });
  }

  static std::unique_ptr<HandPlan> hand_;
  Plan plan_;
};

std::unique_ptr<HandPlan> PlanValidatorTest::hand_;

TEST_F(PlanValidatorTest, TheHandMadePlanPasses) {
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(r.ok) << all(r);
  EXPECT_TRUE(r.problems.empty());
  EXPECT_EQ(r.moves_checked, 6);
  EXPECT_GE(r.segments_checked, 50);
  EXPECT_GT(r.min_clearance, 0.0);
  EXPECT_LE(r.min_clearance, 0.05);
}

TEST_F(PlanValidatorTest, ASharedModelGivesTheSameAnswerAndIsLeftAsItWas) {
  const WorkcellPtr model = Workcell::build(hand_->scene);
  const ValidationReport r = validatePlan(model, hand_->task, plan_);
  EXPECT_TRUE(r.ok) << all(r);
  EXPECT_NEAR(r.min_clearance, validate(plan_).min_clearance, 1e-12);
  // The re-simulation moved A in its own copy: in the model A is still where the scene has it,
  // so its grasp configuration sees it between the fingers.
  const int approach = opIndex(PlanOp::Kind::Move, "approach");
  CollisionQuery query;
  query.all_pairs = true;
  const CollisionReport closed = model->collision().check(
      plan_.ops[approach].path.back(), hand_->width - 0.002, std::nullopt, query);
  EXPECT_TRUE(closed.collision);
  // Validating again in the same model gives the same answer.
  EXPECT_NEAR(validatePlan(model, hand_->task, plan_).min_clearance, r.min_clearance, 1e-12);
}

TEST_F(PlanValidatorTest, AStalePlanIsReported) {
  plan_.scene_fingerprint = "0123456789abcdef";
  const ValidationReport r = validate(plan_);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(reportsAnywhere(r, "stale")) << all(r);

  Scene moved = hand_->scene;
  moved.setPose("laser_camera", test::translation(0.82, 0.42, 0.13));
  const ValidationReport r2 = validate(moved, hand_->plan);
  EXPECT_TRUE(reportsAnywhere(r2, "stale")) << all(r2);
}

TEST_F(PlanValidatorTest, AFailedPlanIsReported) {
  plan_.status = Plan::Status::Failed;
  plan_.failed_stage = "grasp";
  const ValidationReport r = validate(plan_);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(reportsAnywhere(r, "status is failed (stage grasp)")) << all(r);
}

TEST_F(PlanValidatorTest, AWaypointOutsideTheJointLimits) {
  const int gross = opIndex(PlanOp::Kind::Move, "to the V-area");
  PlanOp& op = plan_.ops[gross];
  ASSERT_GE(op.path.size(), 2u);
  op.path.back()[0] = 10.0;  // far beyond any limit
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, gross, "outside the joint limits: joint 1")) << all(r);
  // The next move then starts elsewhere than the arm is.
  EXPECT_TRUE(reports(r, gross + 1, "does not start where the arm is")) << all(r);
}

TEST_F(PlanValidatorTest, AMoveThatDoesNotStartWhereTheArmIs) {
  const int approach = opIndex(PlanOp::Kind::Move, "approach");
  plan_.ops[approach].path.front()[2] += 0.01;
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, approach, "does not start where the arm is: joint 3")) << all(r);
  EXPECT_EQ(r.problems.size(), 1u) << all(r);
}

TEST_F(PlanValidatorTest, AMoveWithAnotherOpeningThanTheGripperHas) {
  const int depart = opIndex(PlanOp::Kind::Move, "depart");
  plan_.ops[depart].opening = hand_->width + 0.01;
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, depart, "says the gripper is at")) << all(r);
}

TEST_F(PlanValidatorTest, AMoveThatNamesAnotherPartThanTheHeldOne) {
  const int depart = opIndex(PlanOp::Kind::Move, "depart");
  plan_.ops[depart].part = "B";
  ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, depart, "the gripper holds 'A'")) << all(r);

  plan_ = hand_->plan;
  plan_.ops[depart].held_in_tool.translation().x() += 0.001;
  r = validate(plan_);
  EXPECT_TRUE(reports(r, depart, "another pose in the tool")) << all(r);

  plan_ = hand_->plan;
  plan_.ops[depart].part.clear();
  r = validate(plan_);
  EXPECT_TRUE(reports(r, depart, "does not name the part it carries")) << all(r);
}

TEST_F(PlanValidatorTest, AMoveThroughAnObstacle) {
  // A post where the first gross motion passes.
  const int gross = opIndex(PlanOp::Kind::Move, "to the V-area");
  const PlanOp& op = plan_.ops[gross];
  CollisionWorld probe = makeCollisionWorld(hand_->scene);
  const Eigen::VectorXd mid = op.path[op.path.size() / 2];
  const Pose tool = probe.arm().toolPose(mid);
  Scene scene = hand_->scene;
  test::addBox(scene, "post", BodyRole::Obstacle, Eigen::Vector3d(0.05, 0.05, 0.05), tool);
  plan_.scene_fingerprint = sceneFingerprint(scene);
  const ValidationReport r = validate(scene, plan_);
  EXPECT_TRUE(reports(r, gross, "collides:")) << all(r);
  EXPECT_TRUE(reports(r, gross, "post")) << all(r);
  EXPECT_FALSE(reportsAnywhere(r, "stale")) << all(r);
}

TEST_F(PlanValidatorTest, ContactsAreAcceptedOnlyNearTheEndsAndOnlyForTheListedBodies) {
  // Raise the table by 0.5 mm: A, resting on it, is now 0.5 mm inside it at the grasp.
  Scene scene = hand_->scene;
  Pose table = scene.body("table").pose;
  table.translation().z() += 0.0005;
  scene.setPose("table", table);
  plan_.scene_fingerprint = sceneFingerprint(scene);
  const int depart = opIndex(PlanOp::Kind::Move, "depart");
  // Listed as a contact: the start of the depart is accepted.
  ValidationReport r = validate(scene, plan_);
  EXPECT_FALSE(reports(r, depart, "collides")) << all(r);
  // Not listed: A / table at the start of the depart.
  plan_.ops[depart].contacts.clear();
  r = validate(scene, plan_);
  EXPECT_TRUE(reports(r, depart, "segment 0 collides: A / table")) << all(r);
  // Listed, but the depart now starts with a 10 mm lateral slide on the table (A stays 0.5 mm
  // in it for longer than the contact reach).
  plan_ = hand_->plan;
  plan_.scene_fingerprint = sceneFingerprint(scene);
  CollisionWorld world = makeCollisionWorld(scene);
  const IkSolverPtr ik = IkSolver::create(world.armPtr());
  PlanOp& op = plan_.ops[depart];
  const Pose start = world.arm().toolPose(op.path.front());
  Pose side = start;
  side.translation().x() += 0.01;
  std::vector<Eigen::VectorXd> slide, back;
  ASSERT_TRUE(test::hand_plan::cartesianLine(*ik, op.path.front(), start, side, 4, slide));
  ASSERT_TRUE(test::hand_plan::cartesianLine(*ik, slide.back(), side, start, 4, back));
  // Slide, back to the original start, then the original depart.
  std::vector<Eigen::VectorXd> path = slide;
  path.insert(path.end(), back.begin() + 1, back.end() - 1);
  path.insert(path.end(), op.path.begin(), op.path.end());
  op.path = path;
  op.times.assign(path.size(), 0.0);
  for (size_t k = 1; k < path.size(); ++k) op.times[k] = op.times[k - 1] + 1.0;
  r = validate(scene, plan_);
  EXPECT_TRUE(reports(r, depart, "collides: A / table")) << all(r);
}

TEST_F(PlanValidatorTest, AMoveTooFastForTheJoints) {
  const int gross = opIndex(PlanOp::Kind::Move, "to the goal");
  for (double& t : plan_.ops[gross].times) t *= 0.2;
  ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, gross, "is too fast: joint")) << all(r);

  plan_ = hand_->plan;
  plan_.ops[gross].times.pop_back();
  r = validate(plan_);
  EXPECT_TRUE(reports(r, gross, "time(s) for")) << all(r);

  plan_ = hand_->plan;
  const int insert = opIndex(PlanOp::Kind::Move, "insert");
  ASSERT_GE(plan_.ops[insert].times.size(), 3u);
  std::swap(plan_.ops[insert].times[1], plan_.ops[insert].times[2]);
  r = validate(plan_);
  EXPECT_TRUE(reports(r, insert, "times decrease at waypoint 2")) << all(r);
}

TEST_F(PlanValidatorTest, AMoveWithOneWaypoint) {
  const int gross = opIndex(PlanOp::Kind::Move, "to the V-area");
  plan_.ops[gross].path.resize(1);
  plan_.ops[gross].times.resize(1);
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, gross, "a move needs at least 2")) << all(r);
}

TEST_F(PlanValidatorTest, AnAffixThatDoesNotFollowAClose) {
  const int close = opIndex(PlanOp::Kind::Close);
  const int affix = opIndex(PlanOp::Kind::Affix);
  plan_.ops.erase(plan_.ops.begin() + close);
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, affix - 1, "does not come right after a close")) << all(r);
  EXPECT_TRUE(reports(r, affix - 1, "neither finger touches")) << all(r);
}

TEST_F(PlanValidatorTest, AnAffixWhereThePartIsNot) {
  const int affix = opIndex(PlanOp::Kind::Affix);
  plan_.ops[affix].held_in_tool.translation().z() += 0.002;
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, affix, "does not put 'A' where it is")) << all(r);
}

TEST_F(PlanValidatorTest, AClosingWidthThatDoesNotHoldThePart) {
  const int close = opIndex(PlanOp::Kind::Close);
  const int affix = opIndex(PlanOp::Kind::Affix);
  plan_.ops[close].opening = hand_->width + 0.005;  // stops short of the part
  for (PlanOp& op : plan_.ops) {
    if (op.kind == PlanOp::Kind::Move && op.part == "A") op.opening = plan_.ops[close].opening;
  }
  ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, affix, "neither finger touches")) << all(r);

  plan_ = hand_->plan;
  plan_.ops[close].opening = hand_->width - 0.005;  // into the part
  for (PlanOp& op : plan_.ops) {
    if (op.kind == PlanOp::Kind::Move && op.part == "A") op.opening = plan_.ops[close].opening;
  }
  r = validate(plan_);
  EXPECT_TRUE(reports(r, affix, "fingers still touch 'A'")) << all(r);
}

TEST_F(PlanValidatorTest, AnAffixWhileAPartIsHeld) {
  const int affix = opIndex(PlanOp::Kind::Affix);
  plan_.ops.insert(plan_.ops.begin() + affix + 1, plan_.ops[affix]);
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, affix + 1, "already holds 'A'")) << all(r);
}

TEST_F(PlanValidatorTest, AGripperOpeningOutOfRange) {
  const int open = opIndex(PlanOp::Kind::Open);
  plan_.ops[open].opening = 0.5;
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, open, "outside the gripper's range")) << all(r);
}

TEST_F(PlanValidatorTest, AnUnfixWithoutOpening) {
  const int open = opIndex(PlanOp::Kind::Open);
  const int unfix = opIndex(PlanOp::Kind::Unfix);
  plan_.ops.erase(plan_.ops.begin() + open);
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, unfix - 1, "has not opened")) << all(r);
}

TEST_F(PlanValidatorTest, AnUnfixAtAnotherPoseThanThePartIs) {
  const int unfix = opIndex(PlanOp::Kind::Unfix);
  plan_.ops[unfix].pose.translation().y() += 0.003;
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, unfix, "the pose it leaves 'A' at")) << all(r);
  // A is left where the op says: 3 mm off its final pose.
  EXPECT_TRUE(reportsAnywhere(r, "task step 0: 'A' does not end at its final pose")) << all(r);
}

TEST_F(PlanValidatorTest, AnUnfixOfAPartThatIsNotHeld) {
  const int unfix = opIndex(PlanOp::Kind::Unfix);
  plan_.ops[unfix].part = "B";
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, unfix, "'B' is not held (the gripper holds 'A')")) << all(r);
  EXPECT_TRUE(reportsAnywhere(r, "ends with 'A' still held")) << all(r);
}

TEST_F(PlanValidatorTest, ASenseOfABodyThatIsNotAPart) {
  const int sense = opIndex(PlanOp::Kind::Sense);
  plan_.ops[sense].part = "table";
  ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, sense, "'table' is obstacle, not a part")) << all(r);
  plan_.ops[sense].part = "nothing";
  r = validate(plan_);
  EXPECT_TRUE(reports(r, sense, "'nothing' is not a body of the scene")) << all(r);
}

TEST_F(PlanValidatorTest, APartThatDoesNotEndWhereTheRelationsPutIt) {
  // The same plan against a task whose A goes 5 mm higher.
  Task task = hand_->task;
  task.steps[0].relations[0].offset = 0.005;
  const ValidationReport r = validatePlan(hand_->scene, task, plan_);
  EXPECT_TRUE(reportsAnywhere(r, "task step 0: 'A' does not end at its final pose")) << all(r);
  EXPECT_TRUE(reportsAnywhere(r, "5.00 mm")) << all(r);
}

TEST_F(PlanValidatorTest, APlanThatEndsHoldingThePart) {
  const int open = opIndex(PlanOp::Kind::Open);
  plan_.ops.resize(static_cast<size_t>(open));
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reportsAnywhere(r, "ends with 'A' still held")) << all(r);
}

TEST_F(PlanValidatorTest, OperationsOfAStepTheTaskDoesNotHave) {
  plan_.ops.back().task_step = 3;
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, static_cast<int>(plan_.ops.size()) - 1, "the task has 1 step(s)"))
      << all(r);
}

TEST_F(PlanValidatorTest, AContactThatIsNotAModelledBody) {
  const int insert = opIndex(PlanOp::Kind::Move, "insert");
  plan_.ops[insert].contacts.push_back("clutter_1");
  const ValidationReport r = validate(plan_);
  EXPECT_TRUE(reports(r, insert, "contact 'clutter_1', which is not a modelled body")) << all(r);
}

TEST_F(PlanValidatorTest, TheSavedPlanValidatesAsTheOneInMemory) {
  const std::string path = test::tempDir() + "/figure1.plan.json";
  savePlan(plan_, path);
  const ValidationReport r = validate(loadPlan(path));
  EXPECT_TRUE(r.ok) << all(r);
}

}  // namespace
}  // namespace handey
