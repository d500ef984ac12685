// The workstation's robot link (GUI side): RobotConnectionController bound
// to a PlanController and a TeleopController as the main window binds them, against separate
// handey-robotd processes. A bad address or token file is refused naming the field; a wrong
// token leaves the simulated robot; the Figure-1 plan executes on the controller; a controller
// killed mid-motion leaves the robot state unknown with a critical alarm, the approval
// withdrawn and Execute refused; reconnecting clears the alarm and takes the arm's reported
// state into the world, so the old plan is stale and a new one must be approved.

#include <gtest/gtest.h>
#include <signal.h>

#include <QApplication>
#include <QElapsedTimer>
#include <QLabel>
#include <QSignalSpy>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/robot/gripper.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"
#include "tests/ui/support/qt_app.hpp"
#include "ui/controllers/plan_controller.hpp"
#include "ui/controllers/robot_connection_controller.hpp"
#include "ui/controllers/teleop_controller.hpp"
#include "ui/widgets/alarm_panel.hpp"

namespace handey {
namespace {

constexpr char kToken[] = "robot-connection-test-token";

void ensureApp() { test::qtApp(); }

class RobotConnection : public ::testing::Test {
 protected:
  void SetUp() override {
    ensureApp();
    dir_ = std::filesystem::temp_directory_path() /
           ("handey_robot_connection_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    token_file_ = write("token", std::string(kToken) + "\n");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // The owner's alone (0600), as a token file must be.
  QString write(const std::string& name, const std::string& text) {
    return QString::fromStdString(test::writePrivateFile((dir_ / name).string(), text));
  }
  static QString address(int port) { return QString("127.0.0.1:%1").arg(port); }

  std::filesystem::path dir_;
  QString token_file_;
};

bool hasAlarm(const TeleopController& teleop, AlarmKind kind) {
  for (const Alarm& a : teleop.activeAlarms())
    if (a.kind == kind && a.severity == AlarmSeverity::Critical) return true;
  return false;
}

TEST_F(RobotConnection, ABadAddressOrTokenFileIsRefusedNamingTheField) {
  RobotConnectionController robot;
  QSignalSpy errors(&robot, &RobotConnectionController::errorOccurred);
  EXPECT_FALSE(robot.connectTo("no-port-here", token_file_));
  ASSERT_EQ(errors.size(), 1);
  EXPECT_TRUE(errors.at(0).at(0).toString().contains("address"))
      << errors.at(0).at(0).toString().toStdString();
  EXPECT_FALSE(robot.connectTo("127.0.0.1:70000", token_file_));
  ASSERT_EQ(errors.size(), 2);
  EXPECT_TRUE(errors.at(1).at(0).toString().contains("65535"));
  EXPECT_FALSE(robot.connectTo("127.0.0.1:30100", write("empty", "\n")));
  ASSERT_EQ(errors.size(), 3);
  EXPECT_TRUE(errors.at(2).at(0).toString().contains("token file"));
  EXPECT_EQ(robot.state(), RobotConnectionController::State::Simulated);
  EXPECT_EQ(robot.driver(), nullptr);
  EXPECT_FALSE(robot.reconnect()) << "nothing to reconnect to";
}

TEST_F(RobotConnection, AWrongTokenIsRefusedAndTheSimulatedRobotStays) {
  test::Robotd robotd(kToken, {"--time-scale", "0"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  RobotConnectionController robot;
  QSignalSpy errors(&robot, &RobotConnectionController::errorOccurred);
  QSignalSpy connected(&robot, &RobotConnectionController::connected);
  ASSERT_TRUE(
      robot.connectTo(address(robotd.port()), write("wrong", "not-the-token-at-all-Xy72\n")));
  EXPECT_EQ(robot.state(), RobotConnectionController::State::Connecting);
  ASSERT_TRUE(errors.wait(10000));
  EXPECT_TRUE(errors.at(0).at(0).toString().contains("unauthorized"))
      << errors.at(0).at(0).toString().toStdString();
  EXPECT_EQ(connected.size(), 0);
  EXPECT_EQ(robot.state(), RobotConnectionController::State::Simulated);
}

TEST_F(RobotConnection, APlanRunsOnTheControllerAndALostLinkNeedsAReconnectAndANewApproval) {
  // Moves take their real time, so a kill after the first operation lands inside the first
  // gross motion.
  auto robotd =
      std::make_unique<test::Robotd>(kToken, std::vector<std::string>{"--time-scale", "1"});
  const int port = robotd->port();
  ASSERT_GT(port, 0) << "handey-robotd did not start";
  const Scene world = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const Task task = loadTask(test::modelPath("tasks/figure1.task.json"));

  RobotConnectionController robot;
  PlanController plans;
  TeleopController teleop;
  bindRobotConnection(robot, plans, &teleop, nullptr);
  plans.setWorld(world);
  ASSERT_TRUE(teleop.setScene(world));
  QSignalSpy connected(&robot, &RobotConnectionController::connected);
  ASSERT_TRUE(robot.connectTo(address(port), token_file_));
  EXPECT_FALSE(plans.executeBlocker().isEmpty()) << "nothing runs while connecting";
  ASSERT_TRUE(connected.wait(10000));
  ASSERT_EQ(robot.state(), RobotConnectionController::State::Connected);
  EXPECT_NE(robot.driver(), nullptr);
  EXPECT_TRUE(plans.robotDescription().contains("robot controller at 127.0.0.1"))
      << plans.robotDescription().toStdString();
  EXPECT_FALSE(plans.adoptRobotState(connected.at(0).at(0).value<Eigen::VectorXd>(),
                                     connected.at(0).at(1).toDouble()))
      << "the controller starts where the world's arm is";

  QSignalSpy planned(&plans, &PlanController::planned);
  ASSERT_TRUE(plans.plan(world, task));
  ASSERT_TRUE(planned.wait(120000));
  ASSERT_TRUE(planned.at(0).at(0).toBool());
  ASSERT_TRUE(plans.approve());
  ASSERT_TRUE(plans.canExecute()) << plans.executeBlocker().toStdString();

  // The controller dies in the middle of the first move.
  QObject::connect(&plans, &PlanController::executionProgress, &plans, [&robotd](int index, int) {
    if (index == 0) robotd->kill(SIGKILL);
  });
  QSignalSpy executed(&plans, &PlanController::executed);
  QSignalSpy lost(&plans, &PlanController::robotStateLost);
  EXPECT_TRUE(plans.execute());
  EXPECT_FALSE(robot.connectTo(address(port), token_file_)) << "no connecting while executing";
  ASSERT_TRUE(executed.wait(30000));
  const auto report = executed.at(0).at(0).value<ExecutionReport>();
  EXPECT_EQ(report.status, ExecutionReport::Status::Failed) << report.reason;
  EXPECT_LT(report.ops_executed, static_cast<int>(plans.plan().ops.size()));
  ASSERT_EQ(lost.size(), 1);
  EXPECT_EQ(robot.state(), RobotConnectionController::State::Lost);
  EXPECT_TRUE(hasAlarm(teleop, AlarmKind::RobotStateUnknown)) << "the alarm is raised";
  EXPECT_FALSE(plans.isApproved()) << "the approval is withdrawn";
  EXPECT_TRUE(plans.executeBlocker().contains("unknown")) << plans.executeBlocker().toStdString();
  EXPECT_FALSE(plans.execute()) << "nothing runs on a robot whose state is unknown";
  ASSERT_NE(plans.world(), nullptr);
  EXPECT_FALSE(plans.world()->state.known) << "the world's arm is where the link last said";

  // The controller is back on the same port, its arm elsewhere than the world believes (it
  // moved before dying, or someone moved it): reconnect.
  robotd.reset();
  Scene moved = world;
  const ArmModelPtr arm = loadSceneArm(world, false);
  Eigen::VectorXd q_moved = sceneConfiguration(world, *arm);
  q_moved[0] += 0.3;
  moved.state.q.assign(q_moved.data(), q_moved.data() + q_moved.size());
  const std::string moved_path = (dir_ / "moved.scene.json").string();
  saveScene(moved, moved_path);
  test::Robotd again(kToken,
                     {"--port", std::to_string(port), "--time-scale", "0", "--scene", moved_path});
  ASSERT_EQ(again.port(), port) << "handey-robotd did not start on the same port";
  connected.clear();
  ASSERT_TRUE(robot.reconnect());
  ASSERT_TRUE(connected.wait(10000));
  EXPECT_EQ(robot.state(), RobotConnectionController::State::Connected);
  EXPECT_FALSE(hasAlarm(teleop, AlarmKind::RobotStateUnknown)) << "cleared by the reconnection";
  // The world now has the arm where the controller says it is; the old plan cannot run.
  ASSERT_NE(plans.world(), nullptr);
  const Eigen::VectorXd reported = connected.at(0).at(0).value<Eigen::VectorXd>();
  EXPECT_TRUE(reported.isApprox(q_moved, 1e-9));
  EXPECT_TRUE(sceneConfiguration(*plans.world(), *arm).isApprox(q_moved, 1e-9))
      << "the world takes the arm where the controller has it";
  EXPECT_TRUE(plans.world()->state.known) << "read from the controller again";
  EXPECT_TRUE(plans.isStale());
  EXPECT_FALSE(plans.canExecute());
  EXPECT_FALSE(plans.isApproved());

  // Back to the simulated robot.
  EXPECT_TRUE(robot.useSimulated());
  EXPECT_EQ(plans.robotDescription(), "simulated robot");
}

// Connected, the teleoperation's jogs drive the controller: a held joint
// jog moves the arm the controller reports, the model follows it, and releasing the key stops
// the arm on the controller.
TEST_F(RobotConnection, AHeldJogDrivesTheControllersArmAndReleasingItStopsTheArm) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  const Scene world = loadScene(test::modelPath("scenes/figure1.scene.json"));
  RobotConnectionController robot;
  PlanController plans;
  TeleopController teleop;
  bindRobotConnection(robot, plans, &teleop, nullptr);
  plans.setWorld(world);
  ASSERT_TRUE(teleop.setScene(world));
  EXPECT_FALSE(teleop.jogsRobot());
  QSignalSpy connected(&robot, &RobotConnectionController::connected);
  ASSERT_TRUE(robot.connectTo(address(robotd.port()), token_file_));
  ASSERT_TRUE(connected.wait(10000));
  ASSERT_TRUE(teleop.jogsRobot());
  ASSERT_TRUE(teleop.lastResult().has_value());
  const double start = teleop.lastResult()->q[0];
  teleop.setSpeed(0.2);
  ASSERT_TRUE(teleop.startJointJog(0, +1));
  QElapsedTimer clock;
  clock.start();
  while (clock.elapsed() < 500) QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  teleop.stopJog();
  // What the controller reports, read by a second connection that only watches.
  NetworkRobotOptions watch = robot.linkOptions();
  watch.observer = true;
  NetworkRobot observer(watch);
  clock.restart();
  while (clock.elapsed() < 3000) {
    observer.refreshState();
    if (observer.reportedVelocity().size() > 0 &&
        observer.reportedVelocity().cwiseAbs().maxCoeff() == 0.0)
      break;
    QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  }
  EXPECT_EQ(observer.reportedVelocity().cwiseAbs().maxCoeff(), 0.0) << "the arm did not stop";
  EXPECT_EQ(observer.servoNote(), "stopped on request");
  const double moved = observer.currentJoints()[0] - start;
  EXPECT_GT(moved, 0.05) << "the controller's arm did not follow the jog";
  // The model is where the controller last reported the arm during the jog.
  EXPECT_NEAR(teleop.lastResult()->q[0], observer.currentJoints()[0], 0.05);
  // A Cartesian jog of the controller: the tool point along the world's x (at home the arm
  // stands straight up, where it cannot come straight down).
  const ArmModelPtr arm = loadSceneArm(world, false);
  observer.refreshState();
  const Pose grip_in_tool = Gripper(world.gripper).gripPointInTool();
  const auto gripX = [&] {
    return (arm->toolPose(observer.currentJoints()) * grip_in_tool).translation().x();
  };
  const double x0 = gripX();
  teleop.setFrame(JogFrame::World);
  teleop.setSpeed(1.0);  // 0.1 m/s, slowed to a fifth near the wrist singularity of home
  ASSERT_TRUE(teleop.startCartesianJog(false, 0, +1));
  clock.restart();
  while (clock.elapsed() < 400) QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  teleop.stopJog();
  clock.restart();
  while (clock.elapsed() < 3000) {
    observer.refreshState();
    if (observer.reportedVelocity().cwiseAbs().maxCoeff() == 0.0) break;
    QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  }
  EXPECT_GT(gripX(), x0 + 0.003) << "the controller's grip point did not move along x";
  // The gripper too: the panel's open and close reach the controller.
  ASSERT_TRUE(teleop.closeGripper());
  observer.refreshState();
  EXPECT_NEAR(observer.currentOpening(), teleop.world()->gripper.opening_min, 1e-6);
  ASSERT_TRUE(teleop.openGripper());
  observer.refreshState();
  EXPECT_NEAR(observer.currentOpening(), teleop.world()->gripper.opening_max, 1e-6);
  robot.useSimulated();
  EXPECT_FALSE(teleop.jogsRobot());
}

// With monitoring on, the workstation watches the connected controller:
// its reported states feed the monitor at 50 Hz (the latency from a state to the verdict is
// measured), alarms come from the arm the controller moves, and a controller that stops
// reporting raises robot_state_unknown at once.
TEST_F(RobotConnection, MonitoringWatchesTheControllersStatesAndALostControllerRaisesTheAlarm) {
  auto robotd =
      std::make_unique<test::Robotd>(kToken, std::vector<std::string>{"--time-scale", "0"}, true);
  ASSERT_GT(robotd->port(), 0) << "handey-robotd did not start";
  const Scene world = loadScene(test::modelPath("scenes/figure1.scene.json"));
  RobotConnectionController robot;
  PlanController plans;
  TeleopController teleop;
  bindRobotConnection(robot, plans, &teleop, nullptr);
  plans.setWorld(world);
  ASSERT_TRUE(teleop.setScene(world));
  teleop.setTask(loadTask(test::modelPath("tasks/figure1.task.json")));
  teleop.setMonitoring(true);
  ASSERT_TRUE(teleop.monitorActive()) << teleop.monitorBlocker().toStdString();
  QSignalSpy connected(&robot, &RobotConnectionController::connected);
  ASSERT_TRUE(robot.connectTo(address(robotd->port()), token_file_));
  ASSERT_TRUE(connected.wait(10000));
  ASSERT_TRUE(teleop.isWatchingRobot());
  const auto run = [](int ms) {
    QElapsedTimer clock;
    clock.start();
    while (clock.elapsed() < ms) QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  };
  run(600);
  EXPECT_GT(teleop.watchedStates(), 10) << "fewer than 20 states a second";
  // The wrist driven into its limit on the controller: the alarm from its reported states.
  teleop.setSpeed(1.0);
  ASSERT_TRUE(teleop.startJointJog(4, +1));
  EXPECT_FALSE(teleop.isWatchingRobot()) << "the jog itself reports the arm";
  run(1200);
  teleop.stopJog();
  EXPECT_TRUE(teleop.isWatchingRobot());
  ASSERT_TRUE(teleop.waitForMonitor());
  bool near_limit = false;
  for (const AlarmEvent& e : teleop.timeline()) {
    near_limit = near_limit ||
                 (e.type == AlarmEvent::Type::Raised && e.alarm.kind == AlarmKind::NearJointLimit);
  }
  EXPECT_TRUE(near_limit);
  std::printf("[ measured ] %d watched states; state to verdict %.2f ms median\n",
              teleop.watchedStates(), teleop.monitorLatencyMs());
  EXPECT_GE(teleop.monitorLatencyMs(), 0.0);
  // The alarm panel shows it.
  AlarmPanel panel(teleop);
  run(100);
  auto* latency = panel.findChild<QLabel*>("MonitorLatency");
  ASSERT_NE(latency, nullptr);
  EXPECT_TRUE(latency->text().startsWith("State to verdict")) << latency->text().toStdString();
  EXPECT_TRUE(latency->text().contains("watching the controller at 50 Hz"))
      << latency->text().toStdString();
  // The controller dies: the next state does not come.
  robotd->kill(SIGKILL);
  QElapsedTimer clock;
  clock.start();
  while (!hasAlarm(teleop, AlarmKind::RobotStateUnknown) && clock.elapsed() < 5000) {
    QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  }
  std::printf("[ measured ] robot_state_unknown %lld ms after the controller died\n",
              static_cast<long long>(clock.elapsed()));
  EXPECT_TRUE(hasAlarm(teleop, AlarmKind::RobotStateUnknown));
  EXPECT_FALSE(teleop.isWatchingRobot());
}

// After jogging the connected robot, a partial request is planned from where its arm came to
// rest and runs on it through the plan controller, as the mode panel hands it over.
TEST_F(RobotConnection, APartialPlanAfterJoggingTheRobotRunsOnIt) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  const Scene world = loadScene(test::modelPath("scenes/figure1.scene.json"));
  RobotConnectionController robot;
  PlanController plans;
  TeleopController teleop;
  bindRobotConnection(robot, plans, &teleop, nullptr);
  plans.setWorld(world);
  ASSERT_TRUE(teleop.setScene(world));
  QSignalSpy connected(&robot, &RobotConnectionController::connected);
  ASSERT_TRUE(robot.connectTo(address(robotd.port()), token_file_));
  ASSERT_TRUE(connected.wait(10000));
  QSignalSpy settled(&teleop, &TeleopController::robotSettled);
  teleop.setSpeed(0.2);
  ASSERT_TRUE(teleop.startJointJog(0, -1));
  QElapsedTimer clock;
  clock.start();
  while (clock.elapsed() < 400) QCoreApplication::processEvents(QEventLoop::AllEvents, 5);
  teleop.stopJog();
  ASSERT_TRUE(settled.wait(5000)) << "the model did not take where the arm stopped";
  const std::optional<Plan> plan = teleop.planApproach("A", 0);
  ASSERT_TRUE(plan.has_value());
  ASSERT_EQ(plan->status, Plan::Status::Ok) << plan->failure_reason;
  ASSERT_TRUE(plans.setPlan(*teleop.world(), *plan));
  ASSERT_TRUE(plans.approve());
  ASSERT_TRUE(plans.canExecute()) << plans.executeBlocker().toStdString();
  QSignalSpy executed(&plans, &PlanController::executed);
  ASSERT_TRUE(plans.execute());
  ASSERT_TRUE(executed.wait(30000));
  const ExecutionReport report = executed.last().at(0).value<ExecutionReport>();
  EXPECT_EQ(report.status, ExecutionReport::Status::Completed) << report.reason;
  EXPECT_EQ(report.ops_executed, static_cast<int>(plan->ops.size()));
}

}  // namespace
}  // namespace handey
