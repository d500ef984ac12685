// The monitoring mode: teleoperation logs replayed through
// `handey-cli monitor` and through the Monitor itself. A grasp that blocks the assembly raises
// its alarm at the sample that closes the gripper and clears at the release; reaching toward
// an obstacle raises the clearance alarm before the contact; an unreachable final place with
// the grasp in hand; near a singularity and a joint limit; a part left out of view; the
// Figure-1 plan replayed as teleoperation raises nothing critical.

#include "core/exec/monitor.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/common/error.hpp"
#include "core/robot/scene_arm.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/blocking_grasps.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using nlohmann::json;
using test::HandPlan;

std::string writeLog(const std::string& name, const std::vector<TeleopSample>& samples) {
  const std::string path = test::tempDir() + "/" + name;
  std::ofstream out(path);
  for (const TeleopSample& s : samples) {
    out << json{{"time", s.time},
                {"q", std::vector<double>(s.q.data(), s.q.data() + s.q.size())},
                {"gripper", s.opening}}
               .dump()
        << "\n";
  }
  return path;
}

// The alarm timeline `handey-cli monitor` prints for a log.
std::vector<json> replay(const HandPlan& hand, const std::string& log) {
  const test::CliResult r = test::runCli("monitor --scene '" + hand.scene_path + "' --task '" +
                                         hand.task_path + "' --teleop '" + log + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::vector<json> lines;
  std::istringstream in(r.out);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) lines.push_back(json::parse(line));
  }
  return lines;
}

const json* first(const std::vector<json>& lines, const std::string& event,
                  const std::string& alarm, const std::string& severity = "") {
  for (const json& l : lines) {
    if (l["event"] == event && l["alarm"] == alarm &&
        (severity.empty() || l["severity"] == severity))
      return &l;
  }
  return nullptr;
}

class MonitorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { hand_ = std::make_unique<HandPlan>(test::makeFigure1HandPlan()); }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override {
    ASSERT_TRUE(hand_->ok) << hand_->why;
    arm_ = loadSceneArm(hand_->scene, false);
    ik_ = IkSolver::create(arm_);
    home_ = sceneConfiguration(hand_->scene, *arm_);
    open_ = Gripper(hand_->scene.gripper).openingMax();
  }

  // The tool pose at which the gripper takes A with grasp g (at its theta).
  Pose toolFor(const Grasp& g) const {
    return hand_->scene.body("A").pose * g.gripperPose(g.theta, hand_->scene.gripper) *
           hand_->scene.gripper.mount_pose.inverse();
  }
  std::optional<Eigen::VectorXd> nearestIk(const Pose& tool, const Eigen::VectorXd& near) const {
    std::optional<Eigen::VectorXd> best;
    for (const IkJoints& q : ik_->solve(tool).solutions) {
      const Eigen::VectorXd v(q);
      if (!best || (v - near).norm() < (*best - near).norm()) best = v;
    }
    return best;
  }
  // Grasps of A free among the real bodies: with `blocking`, those a back-projected body of
  // the assembly rules out; otherwise those it allows.
  std::vector<Grasp> grasps(bool blocking) const {
    test::SplitGrasps split = test::graspsByAssembly(hand_->scene, "A", hand_->goal, *ik_);
    return blocking ? split.blocking : split.allowed;
  }

  static std::unique_ptr<HandPlan> hand_;
  ArmModelPtr arm_;
  IkSolverPtr ik_;
  Eigen::VectorXd home_;
  double open_ = 0.08;
};

std::unique_ptr<HandPlan> MonitorTest::hand_;

TEST_F(MonitorTest, TheFigure1PlanTeleoperatedRaisesNothingCritical) {
  const double start_opening =
      hand_->scene.state.gripper_opening < 0 ? open_ : hand_->scene.state.gripper_opening;
  const auto samples = teleopFromPlan(hand_->plan, home_, start_opening);
  ASSERT_GT(samples.size(), 50u);
  const auto lines = replay(*hand_, writeLog("figure1.jsonl", samples));
  for (const json& l : lines) {
    EXPECT_NE(l["severity"], "critical") << l.dump();
  }
  // The monitor's model followed: A ended at its final place, released.
  Monitor monitor(hand_->scene, hand_->task);
  for (const TeleopSample& s : samples) monitor.update(s);
  EXPECT_FALSE(monitor.world().held().has_value());
  EXPECT_LT((monitor.world().body("A").pose.translation() - hand_->goal.translation()).norm(),
            1e-3);
  EXPECT_EQ(monitor.currentStep(), -1) << "every step's part is at its final place";
  EXPECT_GT(monitor.stats().path_plans + monitor.stats().path_reuses, 0)
      << "the path check ran while A was held";
}

// The stage contract: the session's stop reaches the path searches, and a search it ends
// gives no verdict, so no "no path" alarm; every evaluation's time goes to the stats, phase by
// phase.
TEST_F(MonitorTest, AStoppedPathSearchRaisesNoAlarmAndTheTimingIsKept) {
  const double start_opening =
      hand_->scene.state.gripper_opening < 0 ? open_ : hand_->scene.state.gripper_opening;
  const auto samples = teleopFromPlan(hand_->plan, home_, start_opening);
  std::atomic<bool> stop{true};
  MonitorOptions options;
  options.stop = StopCondition::after(0.0, &stop);
  options.keep_path = false;
  Monitor monitor(hand_->scene, hand_->task, options);
  for (const TeleopSample& s : samples) {
    for (const AlarmEvent& e : monitor.update(s))
      EXPECT_NE(e.alarm.kind, AlarmKind::NoPathToGoal) << e.alarm.message;
  }
  EXPECT_GT(monitor.stats().path_plans, 0) << "A was held: the path check ran";
  EXPECT_EQ(monitor.stats().path_stopped, monitor.stats().path_plans);
  const StageTiming& timing = monitor.stats().timing;
  EXPECT_GT(timing.total_ms, 0.0);
  for (const char* phase : {"model", "contacts", "joints", "goal", "visibility"})
    EXPECT_GE(timing.phase(phase), 0.0) << phase;
  EXPECT_GT(timing.phase("goal"), 0.0);
}

TEST_F(MonitorTest, AGraspThatBlocksTheAssemblyRaisesAtTheCloseAndClearsAtTheRelease) {
  const std::vector<Grasp> blocking = grasps(true);
  std::optional<Eigen::VectorXd> q;
  const Grasp* chosen = nullptr;
  for (const Grasp& g : blocking) {
    q = nearestIk(toolFor(g), home_);
    if (q) {
      chosen = &g;
      break;
    }
  }
  ASSERT_NE(chosen, nullptr) << "no reachable grasp of A that blocks the assembly ("
                             << blocking.size() << " blocking candidates)";
  const std::vector<TeleopSample> samples = {
      {0.00, *q, open_}, {0.05, *q, chosen->width}, {0.10, *q, chosen->width}, {0.15, *q, open_}};
  const auto lines = replay(*hand_, writeLog("blocking.jsonl", samples));
  const json* raised = first(lines, "raised", "grasp_blocks_assembly", "critical");
  ASSERT_NE(raised, nullptr) << testing::PrintToString(lines);
  EXPECT_DOUBLE_EQ((*raised)["time"].get<double>(), 0.05) << "within one evaluation of the grasp";
  EXPECT_NE((*raised)["message"].get<std::string>().find("does not permit the assembly"),
            std::string::npos);
  const json* cleared = first(lines, "cleared", "grasp_blocks_assembly", "critical");
  ASSERT_NE(cleared, nullptr) << testing::PrintToString(lines);
  EXPECT_DOUBLE_EQ((*cleared)["time"].get<double>(), 0.15) << "cleared at the release";
  // Before the close, with the fingers around A, the same grasp was already a warning.
  EXPECT_NE(first(lines, "raised", "grasp_blocks_assembly", "warning"), nullptr);

  // A grasp the assembly allows raises nothing of the kind.
  const std::vector<Grasp> allowed = grasps(false);
  ASSERT_FALSE(allowed.empty());
  for (const Grasp& g : allowed) {
    const auto qa = nearestIk(toolFor(g), home_);
    if (!qa) continue;
    const auto ok = replay(
        *hand_,
        writeLog("allowed.jsonl", {{0.0, *qa, open_}, {0.05, *qa, g.width}, {0.10, *qa, g.width}}));
    EXPECT_EQ(first(ok, "raised", "grasp_blocks_assembly"), nullptr) << testing::PrintToString(ok);
    break;
  }
}

TEST_F(MonitorTest, ReachingTowardAnObstacleRaisesTheClearanceAlarmBeforeTheContact) {
  // The gripper, pointing down as in the plan's grasp of A, lowered onto B from 15 cm above
  // the height at which it takes A, 2 mm a step, until the fingers are well inside B.
  const PlanOp& approach = hand_->plan.ops[2];
  const Pose down = arm_->toolPose(approach.path.back());
  const auto boxOf = [](const Body& body) {
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& v : body.geometry->vertices()) box.extend(body.pose * v);
    return box;
  };
  const Eigen::AlignedBox3d a_box = boxOf(hand_->scene.body("A"));
  const Eigen::AlignedBox3d b_box = boxOf(hand_->scene.body("B"));
  // The tool relative to A's bottom centre when it takes A, carried to B's top centre.
  const Eigen::Vector3d a_foot(a_box.center().x(), a_box.center().y(), a_box.min().z());
  const Eigen::Vector3d b_top(b_box.center().x(), b_box.center().y(), b_box.max().z());
  const Eigen::Vector3d offset = down.translation() - a_foot;
  std::vector<TeleopSample> samples;
  Eigen::VectorXd near = approach.path.back();
  for (int k = 0; k <= 110; ++k) {
    Pose tool = down;
    tool.translation() = b_top + offset + Eigen::Vector3d(0, 0, 0.15 - 0.002 * k);
    const auto q = nearestIk(tool, near);
    ASSERT_TRUE(q) << "no IK " << k;
    near = *q;
    samples.push_back({0.05 * k, *q, open_});
  }
  const auto lines = replay(*hand_, writeLog("toward_b.jsonl", samples));
  const json* warned = first(lines, "raised", "low_clearance");
  const json* hit = first(lines, "raised", "collision");
  ASSERT_NE(hit, nullptr) << "the fingers end inside B: " << testing::PrintToString(lines);
  ASSERT_NE(warned, nullptr) << testing::PrintToString(lines);
  EXPECT_LT((*warned)["time"].get<double>(), (*hit)["time"].get<double>());
  EXPECT_NE((*warned)["message"].get<std::string>().find("B"), std::string::npos);
  EXPECT_NE((*hit)["message"].get<std::string>().find("B"), std::string::npos);
}

TEST_F(MonitorTest, ReachingIntoClutterTheRangeFinderSeesRaisesTheAlarms) {
  // The gripper, pointing down as in the plan's grasp of A, lowered onto clutter_1 (a box
  // 80 mm high the planner has no model of): the range finder's view of it counts.
  const PlanOp& approach = hand_->plan.ops[2];
  const Pose down = arm_->toolPose(approach.path.back());
  const Body& clutter = hand_->scene.body("clutter_1");
  const Eigen::Vector3d top = clutter.pose.translation() + Eigen::Vector3d(0, 0, 0.04);
  const Eigen::AlignedBox3d a_box = [&] {
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& v : hand_->scene.body("A").geometry->vertices()) {
      box.extend(hand_->scene.body("A").pose * v);
    }
    return box;
  }();
  const Eigen::Vector3d a_foot(a_box.center().x(), a_box.center().y(), a_box.min().z());
  const Eigen::Vector3d offset = down.translation() - a_foot;
  std::vector<TeleopSample> samples;
  Eigen::VectorXd near = approach.path.back();
  for (int k = 0; k <= 100; ++k) {
    Pose tool = down;
    tool.translation() = top + offset + Eigen::Vector3d(0, 0, 0.15 - 0.002 * k);
    const auto q = nearestIk(tool, near);
    ASSERT_TRUE(q) << "no IK " << k;
    near = *q;
    samples.push_back({0.05 * k, *q, 0.0});  // closed: the fingers come down on its top
  }
  const auto lines = replay(*hand_, writeLog("toward_clutter.jsonl", samples));
  const json* warned = first(lines, "raised", "low_clearance");
  const json* hit = first(lines, "raised", "collision");
  ASSERT_NE(hit, nullptr) << testing::PrintToString(lines);
  ASSERT_NE(warned, nullptr) << testing::PrintToString(lines);
  EXPECT_LT((*warned)["time"].get<double>(), (*hit)["time"].get<double>());
  EXPECT_NE((*hit)["message"].get<std::string>().find(kSensedBodyName), std::string::npos)
      << (*hit)["message"];
}

TEST_F(MonitorTest, AnUnreachableFinalPlaceWithTheGraspInHandIsRaised) {
  // B far beyond the arm's reach: wherever A is taken, it cannot be put against B.
  Scene scene = hand_->scene;
  Pose far = scene.body("B").pose;
  far.translation() += Eigen::Vector3d(3.0, 0.0, 0.0);
  scene.setPose("B", far);
  const PlanOp& approach = hand_->plan.ops[2];
  const double width = hand_->width;
  Monitor monitor(scene, hand_->task);
  monitor.update({0.0, approach.path.back(), open_});
  const auto events = monitor.update({0.05, approach.path.back(), width});
  ASSERT_TRUE(monitor.world().held().has_value());
  bool raised = false;
  for (const AlarmEvent& e : events) {
    if (e.type == AlarmEvent::Type::Raised && e.alarm.kind == AlarmKind::NoIkAtGoal) {
      raised = true;
      EXPECT_EQ(e.alarm.severity, AlarmSeverity::Critical);
      EXPECT_NE(e.alarm.message.find("final place"), std::string::npos) << e.alarm.message;
    }
  }
  EXPECT_TRUE(raised);
  EXPECT_EQ(monitor.stats().goal_checks, 1);
  // The same grasp in the real workcell reaches its final place.
  Monitor fine(hand_->scene, hand_->task);
  fine.update({0.0, approach.path.back(), open_});
  fine.update({0.05, approach.path.back(), width});
  for (const Alarm& a : fine.active()) EXPECT_NE(a.kind, AlarmKind::NoIkAtGoal) << a.message;
}

TEST_F(MonitorTest, JointLimitsAndSingularitiesAreWarnedOf) {
  Monitor monitor(hand_->scene, hand_->task);
  const Eigen::VectorXd regular = hand_->plan.ops[2].path.back();  // where it takes A
  Eigen::VectorXd q = regular;
  q(0) = arm_->upperLimits()(0) - 0.02;
  auto events = monitor.update({0.0, q, open_});
  bool limit = false;
  for (const AlarmEvent& e : events)
    limit = limit || (e.alarm.kind == AlarmKind::NearJointLimit && e.alarm.subject == "joint 1");
  EXPECT_TRUE(limit);
  // The wrist straight (joint 5 at zero) lines up joints 4 and 6: a singularity.
  q = regular;
  q(4) = 0.0;
  events = monitor.update({0.05, q, open_});
  bool singular = false, limit_cleared = false;
  for (const AlarmEvent& e : events) {
    singular = singular ||
               (e.type == AlarmEvent::Type::Raised && e.alarm.kind == AlarmKind::NearSingularity);
    limit_cleared = limit_cleared || (e.type == AlarmEvent::Type::Cleared &&
                                      e.alarm.kind == AlarmKind::NearJointLimit);
  }
  EXPECT_TRUE(singular);
  EXPECT_TRUE(limit_cleared);
  ASSERT_FALSE(monitor.active().empty());
  EXPECT_NE(monitor.active().back().message.find("joint(s) 4, 6"), std::string::npos)
      << monitor.active().back().message;
  events = monitor.update({0.07, regular, open_});
  for (const Alarm& a : monitor.active())
    EXPECT_NE(a.kind, AlarmKind::NearSingularity) << a.message;
  // Beyond the limit: alarmed, and the model does not follow.
  q = home_;
  q(1) = arm_->upperLimits()(1) + 0.1;
  events = monitor.update({0.10, q, open_});
  ASSERT_FALSE(monitor.active().empty());
  EXPECT_EQ(monitor.active().front().kind, AlarmKind::OutsideJointLimits);
}

TEST_F(MonitorTest, APartLeftOutOfTheRangeFindersViewIsRaised) {
  const PlanOp& approach = hand_->plan.ops[2];
  const double width = hand_->width;
  const Eigen::VectorXd q_grasp = approach.path.back();
  // Carried behind the arm's base, far from the V-area, and let go there.
  ASSERT_EQ(hand_->plan.ops[5].purpose, "depart");
  const Eigen::VectorXd q_lifted = hand_->plan.ops[5].path.back();
  Eigen::VectorXd q_away = q_lifted;
  q_away(0) += 2.5;
  q_away(0) = std::clamp(q_away(0), arm_->lowerLimits()(0), arm_->upperLimits()(0));
  Monitor monitor(hand_->scene, hand_->task);
  monitor.update({0.0, q_grasp, open_});
  monitor.update({0.05, q_grasp, width});
  ASSERT_TRUE(monitor.world().held().has_value());
  monitor.update({0.10, q_lifted, width});
  monitor.update({0.15, q_away, width});
  const auto events = monitor.update({0.20, q_away, open_});
  bool raised = false;
  for (const AlarmEvent& e : events) {
    raised = raised || (e.type == AlarmEvent::Type::Raised &&
                        e.alarm.kind == AlarmKind::PartOutOfView && e.alarm.subject == "A");
  }
  EXPECT_TRUE(raised);
}

TEST_F(MonitorTest, AMalformedLogIsRefusedNamingTheLine) {
  const std::string path = test::tempDir() + "/bad.jsonl";
  std::ofstream(path) << "{\"time\": 0, \"q\": [0,0,0,0,0,0], \"gripper\": 0.08}\n"
                      << "{\"time\": 0.05, \"q\": [0,0,0], \"gripper\": 0.08}\n";
  const test::CliResult r = test::runCli("monitor --scene '" + hand_->scene_path + "' --task '" +
                                         hand_->task_path + "' --teleop '" + path + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("line 2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("q"), std::string::npos) << r.err;
  std::ofstream(path) << "{\"time\": 1, \"q\": [0,0,0,0,0,0], \"gripper\": 0.08}\n"
                      << "{\"time\": 0.5, \"q\": [0,0,0,0,0,0], \"gripper\": 0.08}\n";
  EXPECT_THROW(readTeleopLog(path, 6), InputError);
  std::ofstream(path) << "{\"time\": 0, \"q\": [0,0,0,0,0,0], \"gripper\": 0.08, \"x\": 1}\n";
  EXPECT_THROW(readTeleopLog(path, 6), InputError);
}

}  // namespace
}  // namespace handey
