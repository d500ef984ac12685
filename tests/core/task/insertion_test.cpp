// Insertion into tight places: flush against one wall, into a channel 0 to 0.5 mm wider than
// the part, a square peg into a square hole. The part comes down along the walls it may touch
// and covers its last 5 mm as a slow guarded move; the contact rule (a touch is at most
// 0.5 mm deep) is the planner's and validation's alike.

#include <gtest/gtest.h>

#include <limits>

#include "core/collision/collision_world.hpp"
#include "core/task/contact_rule.hpp"
#include "core/task/interpreter.hpp"
#include "core/task/plan_building_internal.hpp"
#include "core/task/plan_validator.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// The regrasp workcell with only the table, the pedestal, the ceiling and block_1
// (40 x 50 x 45 mm, upright in the V-area).
Scene bareCell() {
  const Scene full = loadScene(test::modelPath("scenes/regrasp.scene.json"));
  Scene scene = full;
  for (const Body& b : full.bodies()) {
    if (b.name != "table" && b.name != "pedestal" && b.name != "ceiling" && b.name != "block_1") {
      scene.removeBody(b.name);
    }
  }
  return scene;
}

// A channel along world y: a floor `floor` thick and two walls `wall_height` above it, `width`
// apart inside, `length` long, standing on the table with the middle of its floor's top at
// (x, y, floor), reaching from y - length / 2 to y + length / 2. Its frame: the cross-section in x
// (across) and y (up), extruded along z; the body turned so that its y is the world's z.
Pose addChannel(Scene& scene, const std::string& name, double width, double x, double y,
                double floor = 0.01, double wall_height = 0.015, double wall = 0.01,
                double length = 0.1) {
  const double w = width / 2, top = floor + wall_height;
  const std::vector<Eigen::Vector2d> section = {{-w - wall, 0}, {w + wall, 0},   {w + wall, top},
                                                {w, top},       {w, floor},      {-w, floor},
                                                {-w, top},      {-w - wall, top}};
  Body body;
  body.name = name;
  body.role = BodyRole::Part;
  body.shape.kind = Shape::Kind::Mesh;
  body.geometry = std::make_shared<const Polyhedron>(Polyhedron::extrudedPolygon(section, length));
  Pose pose = Pose::Identity();
  pose.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y + length / 2, 0.0);  // its z runs along -y
  body.pose = pose;
  scene.addBody(body);
  return pose;
}

// Block_1 into the channel: its bottom on the floor, its -x face against the wall at -x (in the
// channel's frame the wall's inner face has normal +x), its middle halfway along.
Task channelTask(double floor = 0.01, double wall_height = 0.015, double width = 0.04) {
  const std::string text = R"({"format": "handey-task/1", "steps": [{"place": "block_1",
    "on": "channel", "relations": [
    {"type": "against", "a": {"point": [0, 0, -0.0225], "normal": [0, 0, -1]},
                        "b": {"point": [0, )" +
                           std::to_string(floor) + R"(, 0.05], "normal": [0, 1, 0]}},
    {"type": "against", "a": {"point": [-0.02, 0, 0], "normal": [-1, 0, 0]},
                        "b": {"point": [)" +
                           std::to_string(-width / 2) + ", " +
                           std::to_string(floor + wall_height / 2) +
                           R"(, 0.05], "normal": [1, 0, 0]}},
    {"type": "parallel", "a": {"point": [0, 0.025, 0], "normal": [0, 1, 0]},
                         "b": {"point": [0, 0.005, 0.1], "normal": [0, 0, 1]}, "sense": "opposite"}],
    "reference": {"xyz": [0.0, 0.0325, 0.05], "rpy": [-1.5707963267948966, 0, 0]}}]})";
  return parseTask(text, "channel.task.json");
}

void expectGuardedInsertion(const Plan& plan) {
  bool down = false, insert = false;
  for (const PlanOp& op : plan.ops) {
    if (op.kind != PlanOp::Kind::Move) continue;
    if (op.purpose == "down at the goal") {
      down = true;
      EXPECT_EQ(op.contact_end, PlanOp::ContactEnd::None);
      EXPECT_FALSE(op.contacts.empty());
    }
    if (op.purpose == "insert at the goal") {
      insert = true;
      EXPECT_EQ(op.contact_end, PlanOp::ContactEnd::Last);
      EXPECT_EQ(op.planner, "guarded");
      // 5 mm at a tenth of the speed: slower than the plain moves by far.
      EXPECT_GT(op.times.back(), 0.05);
    }
  }
  EXPECT_TRUE(down);
  EXPECT_TRUE(insert);
}

class Channel : public ::testing::TestWithParam<double> {};

TEST_P(Channel, APartGoesInBetweenTwoWallsWithTheClearanceGiven) {
  const double clearance = GetParam();
  Scene scene = bareCell();
  addChannel(scene, "channel", 0.04 + clearance, 0.32, 0.36);
  const Task task = channelTask(0.01, 0.015, 0.04 + clearance);
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  expectGuardedInsertion(plan);
  const ValidationReport r = validatePlan(scene, task, plan);
  EXPECT_TRUE(r.ok) << (r.problems.empty() ? "" : r.problems.front());
  // Flush against the wall at -x: the block's -x face on the wall's inner face.
  const Pose& goal = plan.task_steps[0].final_pose;
  EXPECT_NEAR(goal.translation().x(), 0.32 - (0.04 + clearance) / 2 + 0.02, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Clearance, Channel, ::testing::Values(0.0, 0.00025, 0.0005));

TEST(Insertion, FlushAgainstOneWall) {
  // A channel far wider than the block: only the wall it is put against is near.
  Scene scene = bareCell();
  addChannel(scene, "channel", 0.12, 0.32, 0.36);
  const Task task = channelTask(0.01, 0.015, 0.12);
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failure_reason;
  expectGuardedInsertion(plan);
  EXPECT_TRUE(validatePlan(scene, task, plan).ok);
}

// Walls taller than the 5 cm pre-distance (48 mm, the block 45 mm high): coming down from
// 5 cm above its goal the block would start a millimetre or two from flush with their top,
// where a part held a tenth of a millimetre off already touches them. The descent starts where
// the block clears the walls by kAboveClearance.
TEST(Insertion, TheDescentIntoADeepChannelStartsAboveItsWalls) {
  Scene scene = bareCell();
  const double floor = 0.01, wall_height = 0.048, width = 0.04025;
  addChannel(scene, "channel", width, 0.32, 0.36, floor, wall_height);
  const Task task = channelTask(floor, wall_height, width);
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  expectGuardedInsertion(plan);
  EXPECT_TRUE(validatePlan(scene, task, plan).ok);
  const CollisionWorld world = makeCollisionWorld(scene);
  const Body& block = scene.body("block_1");
  bool seen = false;
  for (const PlanOp& op : plan.ops) {
    if (op.kind != PlanOp::Kind::Move || op.purpose != "above at the goal") continue;
    seen = true;
    const Pose part = world.arm().toolPose(op.path.back()) * op.held_in_tool;
    double lowest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& v : block.geometry->vertices()) {
      lowest = std::min(lowest, (part * v).z());
    }
    EXPECT_GE(lowest, floor + wall_height + plan_building::kAboveClearance - 1e-6);
  }
  EXPECT_TRUE(seen);
}

TEST(Insertion, ASquarePegInASquareHole) {
  // The hole: a channel 20.2 mm wide closed at both ends by two blocks, 20 mm deep; the peg a
  // 20 x 20 x 50 mm box standing in the V-area.
  Scene scene = bareCell();
  scene.removeBody("block_1");
  test::addBox(scene, "peg", BodyRole::Part, {0.02, 0.02, 0.05},
               test::translation(0.5, -0.05, 0.025));
  const double hole = 0.0202, floor = 0.01, depth = 0.02, length = 0.06;
  addChannel(scene, "base", hole, 0.32, 0.36, floor, depth, 0.01, length);
  const double inner = hole / 2;
  test::addBox(scene, "end_a", BodyRole::Obstacle, {hole, (length - hole) / 2, depth},
               test::translation(0.32, 0.36 - length / 2 + (length - hole) / 4, floor + depth / 2));
  test::addBox(scene, "end_b", BodyRole::Obstacle, {hole, (length - hole) / 2, depth},
               test::translation(0.32, 0.36 + length / 2 - (length - hole) / 4, floor + depth / 2));
  const std::string text = R"({"format": "handey-task/1", "steps": [{"place": "peg",
    "on": "base", "relations": [
    {"type": "against", "a": {"point": [0, 0, -0.025], "normal": [0, 0, -1]},
                        "b": {"point": [0, 0.01, 0.03], "normal": [0, 1, 0]}},
    {"type": "against", "a": {"point": [-0.01, 0, 0], "normal": [-1, 0, 0]},
                        "b": {"point": [)" +
                           std::to_string(-inner) + R"(, 0.02, 0.03], "normal": [1, 0, 0]}},
    {"type": "parallel", "a": {"point": [0, 0.01, 0], "normal": [0, 1, 0]},
                         "b": {"point": [0, 0.005, 0.06], "normal": [0, 0, 1]}, "sense": "opposite"}],
    "reference": {"xyz": [0.0, 0.035, 0.03], "rpy": [-1.5707963267948966, 0, 0]}}]})";
  const Task task = parseTask(text, "peg.task.json");
  const Plan plan = planTask(scene, task);
  ASSERT_EQ(plan.status, Plan::Status::Ok) << plan.failed_stage << ": " << plan.failure_reason;
  expectGuardedInsertion(plan);
  const ValidationReport r = validatePlan(scene, task, plan);
  EXPECT_TRUE(r.ok) << (r.problems.empty() ? "" : r.problems.front());
}

TEST(ContactRule, ATouchIsAllowedAndAnOverlapIsNot) {
  Scene scene = bareCell();
  addChannel(scene, "channel", 0.04, 0.32, 0.36);
  const Pose at_wall = test::translation(0.32, 0.41, 0.0325);  // flush in the channel
  EXPECT_LT(contactDepth(scene, "block_1", at_wall, "channel"), 1e-6);
  Pose into = at_wall;
  into.translation().x() -= 0.001;  // 1 mm into the wall
  EXPECT_NEAR(contactDepth(scene, "block_1", into, "channel"), 0.001, 2e-4);
  const HeldPart held{"block_1", Pose::Identity()};
  CollisionReport report;
  report.collision = true;
  report.pairs = {{"block_1", "channel"}};
  EXPECT_TRUE(
      contactViolations(report, scene, &held, at_wall, {"channel"}, kContactTolerance, false)
          .empty());
  EXPECT_EQ(
      contactViolations(report, scene, &held, into, {"channel"}, kContactTolerance, false).size(),
      1u);
  // Within the window at the move's contact end, any depth; never for a body not listed.
  EXPECT_TRUE(
      contactViolations(report, scene, &held, into, {"channel"}, kContactTolerance, true).empty());
  EXPECT_EQ(
      contactViolations(report, scene, &held, at_wall, {"table"}, kContactTolerance, true).size(),
      1u);
}

}  // namespace
}  // namespace handey
