// TeleopController (GUI side): a jog toward the table stops with the
// clearance shown; a joint jog moves the workcell's arm; with the Figure-1 task stated and
// monitoring on, closing the gripper on A with a grasp that blocks the assembly raises
// grasp_blocks_assembly and opening clears it, both in the timeline; a partial request's plan
// is taken by the PlanController for preview and approval.

#include "ui/controllers/teleop_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <QApplication>
#include <QSignalSpy>
#include <algorithm>
#include <cmath>

#include "core/planning/back_projection.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/blocking_grasps.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/workcell_controller.hpp"

namespace handey {
namespace {

void ensureApp() { test::qtApp(); }

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }
Task figure1Task() { return loadTask(test::modelPath("tasks/figure1.task.json")); }

Scene at(Scene scene, const Eigen::VectorXd& q, double opening = -1) {
  scene.state.q.assign(q.data(), q.data() + q.size());
  scene.state.gripper_opening = opening;
  return scene;
}

std::optional<Eigen::VectorXd> nearestIk(const IkSolver& ik, const Pose& tool,
                                         const Eigen::VectorXd& near) {
  std::optional<Eigen::VectorXd> best;
  for (const IkJoints& s : ik.solve(tool).solutions) {
    const Eigen::VectorXd v(s);
    if (!best || (v - near).norm() < (*best - near).norm()) best = v;
  }
  return best;
}

// The gripper pointing down with its grip point at `point` (as the core jog test places it).
Eigen::VectorXd pointingDown(const Scene& scene, const Eigen::Vector3d& point) {
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const IkSolverPtr ik = IkSolver::create(arm);
  Pose grip = Pose::Identity();
  grip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  grip.translation() = point;
  const Pose tool = grip * Gripper(scene.gripper).gripPointInTool().inverse();
  Eigen::VectorXd near(6);
  near << 0.23, 0.26, -3.14, 0.0, -0.26, -0.27;
  const auto q = nearestIk(*ik, tool, near);
  EXPECT_TRUE(q.has_value()) << "no IK at the test pose";
  return q ? *q : near;
}

TEST(TeleopController, AJogTowardTheTableStopsWithTheClearance) {
  ensureApp();
  const Scene scene = figure1();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(at(scene, pointingDown(scene, {0.45, -0.25, 0.08}))));
  QSignalSpy jogged(&teleop, &TeleopController::jogged);
  teleop.setFrame(JogFrame::World);
  teleop.setSpeed(1.0);
  ASSERT_TRUE(teleop.startCartesianJog(false, 2, -1));
  EXPECT_TRUE(teleop.isJogging());
  for (int i = 0; i < 200 && teleop.lastResult()->status != JogResult::Status::Stopped; ++i)
    teleop.stepOnce();
  teleop.stopJog();
  EXPECT_FALSE(teleop.isJogging());
  const JogResult& r = *teleop.lastResult();
  ASSERT_EQ(r.status, JogResult::Status::Stopped) << "never stopped";
  EXPECT_GE(r.clearance, 0.005 - 1e-5);
  EXPECT_LT(r.clearance, 0.006);
  EXPECT_EQ(r.nearest.second, "table");
  EXPECT_GT(jogged.size(), 2);
  const QString text = teleop.statusText();
  EXPECT_TRUE(text.startsWith("stopped")) << text.toStdString();
  EXPECT_TRUE(text.contains("clearance 5.")) << text.toStdString();
  EXPECT_TRUE(text.contains("table")) << text.toStdString();
}

TEST(TeleopController, AJointJogMovesTheWorkcellConfiguration) {
  ensureApp();
  WorkcellController workcell;
  ASSERT_TRUE(
      workcell.loadScene(QString::fromStdString(test::modelPath("scenes/figure1.scene.json"))));
  TeleopController teleop(&workcell);
  ASSERT_TRUE(teleop.setScene(workcell.scene()));
  EXPECT_EQ(teleop.dof(), 6);
  EXPECT_EQ(teleop.jointNames().size(), 6);
  const Eigen::VectorXd q0 = workcell.configuration();
  QSignalSpy changed(&workcell, &WorkcellController::configurationChanged);
  ASSERT_TRUE(teleop.startJointJog(0, 1));
  teleop.stepOnce();
  teleop.stepOnce();
  teleop.stopJog();
  EXPECT_EQ(changed.size(), 3) << "the press and two steps";
  const Eigen::VectorXd q1 = workcell.configuration();
  EXPECT_GT(q1[0], q0[0] + 1e-3) << "joint 1 turned positive";
  EXPECT_LT((q1.tail(5) - q0.tail(5)).cwiseAbs().maxCoeff(), 1e-12) << "the others did not";
  EXPECT_NEAR(teleop.clock(), 3 * TeleopController::kStepS, 1e-12);
  // With no command, a step does nothing.
  EXPECT_FALSE(teleop.stepOnce());
  EXPECT_EQ(workcell.configuration(), q1);
  // An unknown joint is refused with a message, nothing moves.
  QSignalSpy errors(&teleop, &TeleopController::errorOccurred);
  EXPECT_FALSE(teleop.startJointJog(6, 1));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.at(0).at(0).toString().contains("joint 7"));
  EXPECT_EQ(workcell.configuration(), q1);
}

TEST(TeleopController, AGraspThatBlocksTheAssemblyRaisesAtTheCloseAndClearsAtTheOpen) {
  ensureApp();
  const Scene scene = figure1();
  const Task task = figure1Task();
  const Pose goal = solveStep(scene, task, 0).pose_world;
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const IkSolverPtr ik = IkSolver::create(arm);
  const Eigen::VectorXd home = sceneConfiguration(scene, *arm);
  // A reachable grasp of A that a back-projected body of the assembly rules out.
  const Body& a = scene.body("A");
  const Pose mount_inverse = scene.gripper.mount_pose.inverse();
  std::optional<Eigen::VectorXd> q;
  for (const Grasp& g : test::graspsByAssembly(scene, "A", goal, *ik).blocking) {
    q = nearestIk(*ik, a.pose * g.gripperPose(g.theta, scene.gripper) * mount_inverse, home);
    if (q) break;
  }
  ASSERT_TRUE(q.has_value()) << "no reachable grasp of A that blocks the assembly";

  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(at(scene, *q)));
  teleop.setTask(task);
  teleop.setMonitoring(true);
  ASSERT_TRUE(teleop.monitorActive()) << teleop.monitorBlocker().toStdString();
  QSignalSpy raised(&teleop, &TeleopController::alarmRaised);
  QSignalSpy cleared(&teleop, &TeleopController::alarmCleared);
  const auto critical = [](const Alarm& x) {
    return x.kind == AlarmKind::GraspBlocksAssembly && x.severity == AlarmSeverity::Critical;
  };
  ASSERT_TRUE(teleop.closeGripper());
  ASSERT_TRUE(teleop.waitForMonitor()) << "the monitor evaluates on its worker thread";
  ASSERT_TRUE(teleop.world()->held().has_value());
  EXPECT_EQ(*teleop.world()->held(), "A");
  bool raised_critical = false;
  for (const auto& args : raised) raised_critical |= critical(args.at(0).value<Alarm>());
  EXPECT_TRUE(raised_critical) << "raised at the close";
  bool active = false;
  for (const Alarm& x : teleop.activeAlarms()) active |= critical(x);
  EXPECT_TRUE(active);

  ASSERT_TRUE(teleop.openGripper());
  ASSERT_TRUE(teleop.waitForMonitor());
  EXPECT_FALSE(teleop.world()->held().has_value());
  bool cleared_critical = false;
  for (const auto& args : cleared) cleared_critical |= critical(args.at(0).value<Alarm>());
  EXPECT_TRUE(cleared_critical) << "cleared at the release";
  for (const Alarm& x : teleop.activeAlarms()) EXPECT_FALSE(critical(x));
  // The timeline holds both, raised before cleared.
  int raised_at = -1, cleared_at = -1;
  const auto& timeline = teleop.timeline();
  for (int i = 0; i < static_cast<int>(timeline.size()); ++i) {
    if (!critical(timeline[static_cast<std::size_t>(i)].alarm)) continue;
    if (timeline[static_cast<std::size_t>(i)].type == AlarmEvent::Type::Raised && raised_at < 0)
      raised_at = i;
    if (timeline[static_cast<std::size_t>(i)].type == AlarmEvent::Type::Cleared) cleared_at = i;
  }
  ASSERT_GE(raised_at, 0);
  ASSERT_GT(cleared_at, raised_at);
  EXPECT_LT(timeline[static_cast<std::size_t>(raised_at)].time,
            timeline[static_cast<std::size_t>(cleared_at)].time);

  // Monitoring off: no monitor, nothing active.
  teleop.setMonitoring(false);
  EXPECT_FALSE(teleop.monitorActive());
  EXPECT_TRUE(teleop.activeAlarms().empty());
}

TEST(TeleopController, WithoutATaskTheMonitorIsOffAndSaysWhy) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  teleop.setMonitoring(true);
  EXPECT_TRUE(teleop.isMonitoring());
  EXPECT_FALSE(teleop.monitorActive());
  EXPECT_TRUE(teleop.monitorBlocker().contains("no task")) << teleop.monitorBlocker().toStdString();
  QSignalSpy errors(&teleop, &TeleopController::errorOccurred);
  EXPECT_FALSE(teleop.planToGoal().has_value());
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.at(0).at(0).toString().contains("no task"));
}

TEST(TeleopController, APartialRequestsPlanGoesToThePlanControllerForApproval) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  teleop.setTask(figure1Task());
  const std::optional<Plan> plan = teleop.planApproach("A", 0);
  ASSERT_TRUE(plan.has_value());
  ASSERT_EQ(plan->status, Plan::Status::Ok) << plan->failed_stage << ": " << plan->failure_reason;
  ASSERT_FALSE(plan->ops.empty());
  PlanController plans;
  QSignalSpy planned(&plans, &PlanController::planned);
  ASSERT_TRUE(plans.setPlan(*teleop.world(), *plan));
  ASSERT_EQ(planned.size(), 1);
  EXPECT_TRUE(planned.at(0).at(0).toBool());
  EXPECT_EQ(plans.state(), PlanController::State::Planned);
  EXPECT_TRUE(plans.hasPlan());
  EXPECT_FALSE(plans.isStale()) << "made in the world it was handed over with";
  EXPECT_GT(plans.duration(), 0.0);
  EXPECT_FALSE(plans.canExecute()) << "not before the operator approves";
  EXPECT_TRUE(plans.approve());
  EXPECT_TRUE(plans.canExecute()) << plans.executeBlocker().toStdString();
}

int topFaceOfB(const Scene& scene) {
  const Body& b = scene.body("B");
  int top = -1;
  for (std::size_t f = 0; f < b.geometry->faces().size(); ++f) {
    const Eigen::Vector3d n = b.pose.linear() * b.geometry->faces()[f].normal;
    if (n.z() > 0.999 &&
        (top < 0 || b.geometry->faces()[f].centroid.z() >
                        b.geometry->faces()[static_cast<std::size_t>(top)].centroid.z()))
      top = static_cast<int>(f);
  }
  return top;
}

TEST(TeleopController, AlignTurnsTheChosenToolLineOntoTheFaceNormal) {
  ensureApp();
  const Scene scene = figure1();
  const int top = topFaceOfB(scene);
  ASSERT_GE(top, 0);
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(scene));
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const Pose grip = Gripper(scene.gripper).gripPointInTool();
  const Body& b = scene.body("B");
  const Eigen::Vector3d n =
      b.pose.linear() * b.geometry->faces()[static_cast<std::size_t>(top)].normal;
  const auto lastQ = [](const Plan& plan) { return plan.ops.back().path.back(); };
  const auto angleToNormal = [&](const Plan& plan, const Eigen::Vector3d& direction_in_tool) {
    const Eigen::Vector3d d = arm->toolPose(lastQ(plan)).linear() * direction_in_tool.normalized();
    return std::acos(std::clamp(d.dot(-n), -1.0, 1.0)) * 180.0 / M_PI;
  };

  PartialRequest request;
  request.kind = PartialRequest::Kind::Align;
  request.part = "B";
  request.face = top;
  request.standoff = 0.06;
  const std::optional<Plan> approach = teleop.planPartial(request);
  ASSERT_TRUE(approach.has_value());
  ASSERT_EQ(approach->status, Plan::Status::Ok) << approach->failure_reason;
  EXPECT_LT(angleToNormal(*approach, grip.linear().col(2)), 0.1);

  // A drill held in the gripper, its axis 4 cm out along the closing direction, pointing down
  // the approach axis turned by 30 degrees: that line is what gets aligned.
  const Eigen::Vector3d drill_point = grip.translation() + 0.04 * grip.linear().col(1);
  const Eigen::Vector3d drill_dir =
      (Eigen::AngleAxisd(M_PI / 6, grip.linear().col(0)) * grip.linear().col(2)).normalized();
  request.tool_axis = PartialRequest::ToolAxis::Custom;
  request.tool_axis_text = QString("%1,%2,%3,%4,%5,%6")
                               .arg(drill_point.x(), 0, 'g', 17)
                               .arg(drill_point.y(), 0, 'g', 17)
                               .arg(drill_point.z(), 0, 'g', 17)
                               .arg(drill_dir.x(), 0, 'g', 17)
                               .arg(drill_dir.y(), 0, 'g', 17)
                               .arg(drill_dir.z(), 0, 'g', 17);
  const std::optional<Plan> drill = teleop.planPartial(request);
  ASSERT_TRUE(drill.has_value());
  if (drill->status == Plan::Status::Ok) {
    EXPECT_LT(angleToNormal(*drill, drill_dir), 0.1);
    EXPECT_GT(angleToNormal(*drill, grip.linear().col(2)), 10.0) << "not the approach axis";
  } else {
    EXPECT_FALSE(drill->failure_reason.empty());
  }

  // A line that is not six finite numbers, or has no direction, is refused naming the field.
  QSignalSpy errors(&teleop, &TeleopController::errorOccurred);
  for (const QString text : {QString("1,2,3"), QString("0,0,0,0,0,0"), QString("0,0,0,nan,0,1")}) {
    request.tool_axis_text = text;
    EXPECT_FALSE(teleop.planPartial(request).has_value()) << text.toStdString();
  }
  ASSERT_EQ(errors.size(), 3);
  for (const auto& e : errors)
    EXPECT_TRUE(e.at(0).toString().contains("tool axis")) << e.at(0).toString().toStdString();
}

TEST(TeleopController, APartialRequestIsPlannedInTheBackgroundAndHandedOverWithItsWorld) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  teleop.setTask(figure1Task());
  QSignalSpy planned(&teleop, &TeleopController::partialPlanned);
  QSignalSpy failed(&teleop, &TeleopController::partialFailed);
  QSignalSpy busy(&teleop, &TeleopController::partialBusyChanged);
  PartialRequest request;
  request.kind = PartialRequest::Kind::Approach;
  request.part = "A";
  request.grasp = 0;
  request.title = "Approach grasp 0 of A";
  ASSERT_TRUE(teleop.requestPartial(request));
  EXPECT_TRUE(teleop.isPlanningPartial()) << "returns at once, the planning runs on";
  EXPECT_FALSE(teleop.requestPartial(request)) << "one request at a time";
  ASSERT_EQ(failed.size(), 1);
  EXPECT_TRUE(failed.at(0).at(1).toString().contains("another request"));
  ASSERT_TRUE(planned.wait(60000));
  EXPECT_FALSE(teleop.isPlanningPartial());
  ASSERT_EQ(busy.size(), 2);
  EXPECT_TRUE(busy.at(0).at(0).toBool());
  EXPECT_FALSE(busy.at(1).at(0).toBool());
  EXPECT_EQ(planned.at(0).at(0).toString(), "Approach grasp 0 of A");
  // The same plan the synchronous call makes, in the world it was made in.
  const std::optional<Plan> direct = teleop.planApproach("A", 0);
  ASSERT_TRUE(direct.has_value());
  PlanController plans;
  ASSERT_TRUE(plans.setPlan(*teleop.world(), *direct));
  EXPECT_FALSE(plans.isStale());
  EXPECT_EQ(direct->ops.size(), plans.plan().ops.size());
}

TEST(TeleopController, APartialPlanIsDroppedWhenTheArmMovedWhileItWasPlanned) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  teleop.setTask(figure1Task());
  QSignalSpy planned(&teleop, &TeleopController::partialPlanned);
  QSignalSpy failed(&teleop, &TeleopController::partialFailed);
  PartialRequest request;
  request.kind = PartialRequest::Kind::Approach;
  request.part = "A";
  ASSERT_TRUE(teleop.requestPartial(request));
  ASSERT_TRUE(teleop.startJointJog(0, 1));  // one step at the press
  teleop.stopJog();
  ASSERT_TRUE(failed.wait(60000));
  EXPECT_TRUE(failed.at(0).at(1).toString().contains("moved"))
      << failed.at(0).at(1).toString().toStdString();
  EXPECT_EQ(planned.size(), 0);
}

TEST(TeleopController, ManyQuickStepsAreAllAccountedForAndTheMonitorCatchesUp) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  teleop.setTask(figure1Task());
  teleop.setMonitoring(true);
  ASSERT_TRUE(teleop.monitorActive()) << teleop.monitorBlocker().toStdString();
  ASSERT_TRUE(teleop.startJointJog(1, 1));
  for (int i = 0; i < 40; ++i) teleop.stepOnce();
  teleop.stopJog();
  // At most one evaluation per sample sent (the one at the start, the press, the 40 steps);
  // samples that only move the arm may be merged while the worker is busy.
  EXPECT_LE(teleop.pendingMonitorSamples(), 42);
  ASSERT_TRUE(teleop.waitForMonitor());
  EXPECT_EQ(teleop.pendingMonitorSamples(), 0);
  // Every event on the timeline is in time order, and whatever is active was raised.
  const auto& timeline = teleop.timeline();
  for (std::size_t i = 1; i < timeline.size(); ++i)
    EXPECT_LE(timeline[i - 1].time, timeline[i].time);
  for (const Alarm& alarm : teleop.activeAlarms()) {
    bool seen = false;
    for (const AlarmEvent& e : timeline)
      seen |= e.type == AlarmEvent::Type::Raised && e.alarm.kind == alarm.kind;
    EXPECT_TRUE(seen) << toString(alarm.kind);
  }
}

TEST(TeleopController, TheWorkstationsOwnAlarmStaysUntilClearedWhateverTheMonitorDoes) {
  ensureApp();
  TeleopController teleop;
  ASSERT_TRUE(teleop.setScene(figure1()));
  QSignalSpy raised(&teleop, &TeleopController::alarmRaised);
  Alarm lost;
  lost.kind = AlarmKind::RobotStateUnknown;
  lost.severity = AlarmSeverity::Critical;
  lost.subject = "robot";
  lost.message = "the link dropped";
  teleop.raiseAlarm(lost);
  ASSERT_EQ(raised.size(), 1);
  ASSERT_EQ(teleop.activeAlarms().size(), 1u);
  EXPECT_EQ(teleop.activeAlarms()[0].kind, AlarmKind::RobotStateUnknown);
  // Monitoring on and off (the monitor restarts) leaves it active.
  teleop.setTask(figure1Task());
  teleop.setMonitoring(true);
  ASSERT_TRUE(teleop.waitForMonitor());
  teleop.setMonitoring(false);
  bool still = false;
  for (const Alarm& a : teleop.activeAlarms()) still |= a.kind == AlarmKind::RobotStateUnknown;
  EXPECT_TRUE(still);
  teleop.clearAlarm(AlarmKind::RobotStateUnknown);
  EXPECT_TRUE(teleop.activeAlarms().empty());
  ASSERT_GE(teleop.timeline().size(), 2u);
  EXPECT_EQ(teleop.timeline().back().type, AlarmEvent::Type::Cleared);
  EXPECT_EQ(teleop.timeline().back().alarm.kind, AlarmKind::RobotStateUnknown);
}

}  // namespace
}  // namespace handey
