// Jogging the connected robot: the robot link's servo exchange
// against a real handey-robotd on loopback. A held jog moves the controller's arm; when the
// stream stops, or the client is killed, or it asks, the controller stops the arm by itself
// within its servo timeout and its deceleration; a jog toward the table stops before contact
// on the controller. Times are bounded (a few seconds each); the stopping times printed are
// measurements, the bounds asserted are far above them.

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <chrono>
#include <cstdio>
#include <future>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "core/collision/collision_world.hpp"
#include "core/common/error.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_link.hpp"
#include "core/robot/ik.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
constexpr const char* kToken = "jog-test-token-Q4m8Zr2Lx7Wv";

NetworkRobotOptions clientOptions(int port) {
  NetworkRobotOptions o;
  o.port = port;
  o.token = kToken;
  return o;
}

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Polls the controller's state until its servo speeds are zero; the seconds it took.
double waitForStop(NetworkRobot& robot, double limit_s) {
  const auto t0 = Clock::now();
  while (since(t0) < limit_s) {
    robot.refreshState();
    if (robot.reportedVelocity().size() > 0 &&
        robot.reportedVelocity().cwiseAbs().maxCoeff() == 0.0) {
      return since(t0);
    }
    std::this_thread::sleep_for(2ms);
  }
  return -1.0;
}

// Streams `qdot` at 50 Hz for `seconds`.
void jog(NetworkRobot& robot, const Eigen::VectorXd& qdot, double seconds) {
  const auto t0 = Clock::now();
  while (since(t0) < seconds) {
    robot.servoJoints(qdot);
    std::this_thread::sleep_for(20ms);
  }
}

// A configuration, free in the modelled cell, with the gripper pointing down and its frame at
// `at` (world); empty when no IK branch is free.
Eigen::VectorXd gripperDownAt(const Scene& scene, const ArmModelPtr& arm, const Eigen::Vector3d& at,
                              double opening) {
  Pose grip = Pose::Identity();
  grip.linear().col(0) = Eigen::Vector3d(-1, 0, 0);
  grip.linear().col(1) = Eigen::Vector3d(0, 1, 0);
  grip.linear().col(2) = Eigen::Vector3d(0, 0, -1);
  grip.translation() = at;
  const IkSolutions ik = IkSolver::create(arm)->solve(grip * scene.gripper.mount_pose.inverse());
  EXPECT_EQ(ik.status, IkSolutions::Status::Ok) << ik.reason;
  const CollisionWorld modelled = makeCollisionWorld(scene);
  for (const IkJoints& q : ik.solutions) {
    if (!modelled.check(q, opening).collision) return q;
  }
  return {};
}

TEST(RobotJog, AHeldJogMovesTheArmAndItStopsByItselfWhenTheStreamStops) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  NetworkRobot robot(clientOptions(robotd.port()));
  const Eigen::VectorXd start = robot.currentJoints();
  Eigen::VectorXd qdot = Eigen::VectorXd::Zero(start.size());
  qdot[0] = 0.3;  // the waist, 0.3 rad/s
  jog(robot, qdot, 0.5);
  const Eigen::VectorXd at_last = robot.currentJoints();
  EXPECT_GT(at_last[0] - start[0], 0.08) << "the arm did not follow the jog";
  EXPECT_NEAR(robot.reportedVelocity()[0], 0.3, 1e-9);
  // No more commands: the controller stops after its servo timeout (0.1 s) and braking
  // (0.3 rad/s at 4 rad/s^2: 75 ms).
  const auto t0 = Clock::now();
  const double stopped = waitForStop(robot, 5.0);
  ASSERT_GE(stopped, 0.0) << "the arm did not stop";
  std::printf("[ measured ] stopped %.3f s after the last servo command (timeout 0.1 s)\n",
              since(t0));
  EXPECT_NE(robot.servoNote().find("no servo command within 0.1 s"), std::string::npos)
      << robot.servoNote();
  // It went on for the timeout and the braking, no longer: 0.3 x (0.1 + 0.0375) rad, and a poll.
  EXPECT_LT(robot.currentJoints()[0] - at_last[0], 0.3 * (0.1 + 0.0375) + 0.02);
  // A move may follow once it has stopped.
  EXPECT_NO_THROW(robot.moveJoints({robot.currentJoints(), start}, {0.0, 1.0}));
}

TEST(RobotJog, AKilledClientOrAStopRequestStopsTheArm) {
  test::Robotd robotd(kToken, {"--time-scale", "0", "--servo-timeout", "5"}, true);
  ASSERT_GT(robotd.port(), 0);
  auto jogger = std::make_unique<NetworkRobot>(clientOptions(robotd.port()));
  Eigen::VectorXd qdot = Eigen::VectorXd::Zero(jogger->currentJoints().size());
  qdot[0] = -0.2;
  jogger->servoJoints(qdot);
  // The servo timeout is 5 s here: only the lost connection can stop it sooner.
  std::this_thread::sleep_for(100ms);
  const auto t0 = Clock::now();
  jogger.reset();  // the client is gone (its socket closed, as when it is killed)
  std::this_thread::sleep_for(20ms);
  NetworkRobot watcher(clientOptions(robotd.port()));
  const double stopped = waitForStop(watcher, 5.0);
  ASSERT_GE(stopped, 0.0);
  std::printf("[ measured ] stopped %.3f s after the jogging client went away\n", since(t0));
  EXPECT_LT(since(t0), 2.0) << "hang guard";
  EXPECT_NE(watcher.servoNote().find("the client jogging the arm is gone"), std::string::npos)
      << watcher.servoNote();
  // An explicit stop, with the timeout far away.
  watcher.servoJoints(qdot);
  std::this_thread::sleep_for(60ms);
  watcher.stopServo();
  ASSERT_GE(waitForStop(watcher, 5.0), 0.0);
  EXPECT_EQ(watcher.servoNote(), "stopped on request");
}

TEST(RobotJog, AJogTowardTheTableStopsBeforeContactOnTheController) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  NetworkRobot robot(clientOptions(robotd.port()));
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const ArmModelPtr arm = loadSceneArm(scene, false);
  // Above a free spot of the table, the gripper pointing down (moved there at once: the
  // controller's time scale is 0), then straight down at 5 cm/s through the Jacobian until
  // the controller stops it.
  const Eigen::VectorXd above =
      gripperDownAt(scene, arm, Eigen::Vector3d(0.42, -0.15, 0.2), robot.currentOpening());
  ASSERT_GT(above.size(), 0) << "no collision-free branch above the table";
  robot.moveJoints({robot.currentJoints(), above}, {0.0, 1.0});
  const Eigen::VectorXd q0 = robot.currentJoints();
  const auto t0 = Clock::now();
  std::string note;
  while (since(t0) < 15.0) {
    Eigen::VectorXd twist = Eigen::VectorXd::Zero(6);
    twist[2] = -0.05;
    const Eigen::MatrixXd j = arm->jacobian(robot.currentJoints());
    const Eigen::VectorXd qdot = j.completeOrthogonalDecomposition().solve(twist);
    robot.servoJoints(qdot);
    note = robot.servoNote();
    if (note.find("contact") != std::string::npos &&
        robot.reportedVelocity().cwiseAbs().maxCoeff() == 0.0) {
      break;
    }
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_NE(note.find("before contact"), std::string::npos) << "no contact stop: " << note;
  // Where the controller stopped it, the arm and the gripper are clear of everything, the
  // clutter as solid as it is.
  const CollisionWorld world = makeCollisionWorld(withClutterAsObstacles(scene));
  CollisionQuery query;
  query.want_clearance = true;
  const CollisionReport r =
      world.check(robot.currentJoints(), robot.currentOpening(), std::nullopt, query);
  EXPECT_FALSE(r.collision) << r.closest_pair.first << " / " << r.closest_pair.second;
  EXPECT_GT(r.clearance, 0.0);
  std::printf("[ measured ] stopped %.1f mm from %s / %s (%s)\n", 1000.0 * r.clearance,
              r.closest_pair.first.c_str(), r.closest_pair.second.c_str(), note.c_str());
  EXPECT_EQ(r.closest_pair.second, "table") << "it stopped for something else";
  EXPECT_LT(arm->toolPose(robot.currentJoints()).translation().z(),
            arm->toolPose(q0).translation().z() - 0.05)
      << "the arm did not come down";
}

TEST(RobotJog, ServoCommandsAreCheckedLikeEveryRequest) {
  const std::string t = std::string("\"token\": \"") + kToken + "\"";
  for (const auto& [line, field] : std::vector<std::pair<std::string, std::string>>{
           {"{" + t + ", \"cmd\": \"servo\"}", "qdot"},
           {"{" + t + ", \"cmd\": \"servo\", \"qdot\": [0, 0, 0, 0, 0, 11]}", "qdot"},
           {"{" + t + ", \"cmd\": \"servo\", \"qdot\": []}", "qdot"},
           {"{" + t + ", \"cmd\": \"stop\", \"qdot\": [0]}", "qdot"},
           {"{" + t + ", \"cmd\": \"servo\", \"qdot\": [0,0,0,0,0,0], \"opening\": 1}", "opening"},
       }) {
    SCOPED_TRACE(line);
    try {
      parseLinkRequest(line);
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
  LinkRequest servo;
  servo.command = LinkRequest::Command::Servo;
  servo.token = kToken;
  servo.qdot = Eigen::VectorXd::Constant(6, 0.25);
  EXPECT_TRUE(parseLinkRequest(formatLinkRequest(servo)).qdot.isApprox(servo.qdot));
  // A controller of another arm size refuses a servo of the wrong length with the reason.
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  NetworkRobot robot(clientOptions(robotd.port()));
  try {
    robot.servoJoints(Eigen::VectorXd::Zero(5));
    ADD_FAILURE() << "a 5-joint servo was accepted by a 6-joint arm";
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("holds 5 speeds, the arm has 6 joints"), std::string::npos)
        << e.what();
  }
}

// The same headless: handey-cli jog --robot streams the look-ahead's steps to the controller.
TEST(RobotJog, TheCommandLineJogsTheControllersArmAndItStops) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  const std::string token = test::tempDir() + "/jog.token";
  test::writePrivateFile(token, std::string(kToken) + "\n");
  const test::CliResult r =
      test::runCli("jog --scene '" + test::modelPath("scenes/figure1.scene.json") +
                       "' --joint 1 --speed 0.3 --duration 0.4 --dt 0.02 --robot 127.0.0.1:" +
                       std::to_string(robotd.port()) + " --token-file '" + token + "'",
                   60);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  EXPECT_EQ(out["status"], "completed");
  EXPECT_EQ(out["steps"].size(), 20u);
  ASSERT_FALSE(out["stopped_after_s"].is_null()) << "the controller's arm did not stop";
  std::printf("[ measured ] stopped %.3f s after the command line's stop\n",
              out["stopped_after_s"].get<double>());
  // The controller's arm moved: joint 1 turned about 0.3 of its limit speed for 0.4 s.
  NetworkRobot robot(clientOptions(robotd.port()));
  EXPECT_GT(robot.currentJoints()[0], 0.05);
  EXPECT_NEAR(robot.currentJoints()[0], out["final_reported_q"][0].get<double>(), 1e-9);
  // Without a controller to reach: refused, exit 1, nothing else.
  const test::CliResult none = test::runCli(
      "jog --scene '" + test::modelPath("scenes/figure1.scene.json") +
          "' --joint 1 --duration 0.1 --robot 127.0.0.1:9 --token-file '" + token + "'",
      60);
  EXPECT_EQ(none.exit_code, 1) << none.err;
}

// After a jog, a partial request planned from where the controller reports the arm is
// accepted by it and runs; the same plan against the scene file's world is stale.
TEST(RobotJog, APartialPlanAfterJoggingStartsWhereTheArmIsAndExecutes) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  const std::string dir = test::tempDir();
  const std::string token = dir + "/partial.token";
  test::writePrivateFile(token, std::string(kToken) + "\n");
  const std::string robot =
      " --robot 127.0.0.1:" + std::to_string(robotd.port()) + " --token-file '" + token + "'";
  const std::string scene = test::modelPath("scenes/figure1.scene.json");
  {
    NetworkRobot jogger(clientOptions(robotd.port()));
    Eigen::VectorXd qdot = Eigen::VectorXd::Zero(jogger.currentJoints().size());
    qdot[0] = -0.25;
    jog(jogger, qdot, 0.4);
    jogger.stopServo();
    ASSERT_GE(waitForStop(jogger, 5.0), 0.0);
  }
  const std::string plan = dir + "/after_jog.plan.json", world = dir + "/after_jog.scene.json";
  const test::CliResult partial =
      test::runCli("partial --scene '" + scene + "' --approach A --grasp 0 --out '" + plan +
                       "' --scene-out '" + world + "'" + robot,
                   60);
  ASSERT_EQ(partial.exit_code, 0) << partial.err;
  const Scene planned_in = loadScene(world);
  EXPECT_LT(planned_in.state.q[0], -0.05) << "the plan does not start where the jog left the arm";
  const test::CliResult run = test::runCli(
      "execute --scene '" + world + "' --plan '" + plan + "' --approve --time-scale 0" + robot, 60);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(nlohmann::json::parse(run.out)["status"], "completed") << run.out;
  const test::CliResult stale = test::runCli(
      "execute --scene '" + scene + "' --plan '" + plan + "' --approve --time-scale 0" + robot, 60);
  EXPECT_EQ(stale.exit_code, 1);
  EXPECT_NE(stale.err.find("stale"), std::string::npos) << stale.err;
}

// The monitor watches the arm that really moves: the controller's reported states, while
// another client jogs it toward a joint limit; a controller that stops answering raises
// robot_state_unknown.
TEST(RobotJog, TheMonitorRaisesAlarmsFromTheControllersStates) {
  auto robotd =
      std::make_unique<test::Robotd>(kToken, std::vector<std::string>{"--time-scale", "0"}, true);
  ASSERT_GT(robotd->port(), 0);
  const std::string token = test::tempDir() + "/monitor.token";
  test::writePrivateFile(token, std::string(kToken) + "\n");
  auto watch = std::async(std::launch::async, [&] {
    return test::runCli("monitor --scene '" + test::modelPath("scenes/figure1.scene.json") +
                            "' --task '" + test::modelPath("tasks/figure1.task.json") +
                            "' --robot 127.0.0.1:" + std::to_string(robotd->port()) +
                            " --token-file '" + token + "' --duration 20 --rate 50",
                        60);
  });
  std::this_thread::sleep_for(300ms);
  {
    NetworkRobot jogger(clientOptions(robotd->port()));  // the monitor does not hold the arm
    Eigen::VectorXd qdot = Eigen::VectorXd::Zero(jogger.currentJoints().size());
    qdot[4] = 2.0;  // the wrist's joint 5, limit 1.745 rad: reached in under a second
    jog(jogger, qdot, 1.2);
    jogger.stopServo();
  }
  std::this_thread::sleep_for(200ms);
  robotd->kill(SIGKILL);  // the controller dies: no more states
  const test::CliResult r = watch.get();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  bool near_limit = false, unknown = false;
  double median = -1;
  int samples = 0;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    const nlohmann::json j = nlohmann::json::parse(line);
    if (j["event"] == "raised" && j["alarm"] == "near_joint_limit") near_limit = true;
    if (j["event"] == "raised" && j["alarm"] == "robot_state_unknown") unknown = true;
    if (j["event"] == "summary") {
      median = j["latency_ms_median"].get<double>();
      samples = j["samples"].get<int>();
    }
  }
  EXPECT_TRUE(near_limit) << r.out;
  EXPECT_TRUE(unknown) << "the monitor went on without states: " << r.out;
  EXPECT_GT(samples, 40) << "fewer than 20 states a second";
  std::printf("[ measured ] %d states, state to alarm %.2f ms median\n", samples, median);
}

// No step goes to the controller that the look-ahead would have stopped: streamed straight
// down onto the table, every period sends exactly the look-ahead's step from where the
// controller last reported the arm (zero once it stops), and each step it allowed keeps the
// stop distance from everything it models.
TEST(RobotJog, NoStepIsSentThatTheLookAheadWouldHaveStopped) {
  test::Robotd robotd(kToken, {"--time-scale", "0"}, true);
  ASSERT_GT(robotd.port(), 0);
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  const ArmModelPtr arm = loadSceneArm(scene, false);
  const Eigen::VectorXd above =
      gripperDownAt(scene, arm, Eigen::Vector3d(0.42, -0.15, 0.12), scene.gripper.opening_max);
  ASSERT_GT(above.size(), 0);
  {
    NetworkRobot mover(clientOptions(robotd.port()));
    mover.moveJoints({mover.currentJoints(), above}, {0.0, 1.0});
  }
  const std::string token = test::tempDir() + "/lookahead.token";
  test::writePrivateFile(token, std::string(kToken) + "\n");
  const double dt = 0.02;
  const test::CliResult r = test::runCli(
      "jog --scene '" + test::modelPath("scenes/figure1.scene.json") +
          "' --twist 0,0,-0.05,0,0,0 --frame world --duration 2 --dt 0.02 --robot 127.0.0.1:" +
          std::to_string(robotd.port()) + " --token-file '" + token + "'",
      60);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  const auto vec = [](const nlohmann::json& j) {
    Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
    for (size_t k = 0; k < j.size(); ++k) v[static_cast<Eigen::Index>(k)] = j[k].get<double>();
    return v;
  };
  Eigen::VectorXd from = above;
  int stopped = 0;
  for (const nlohmann::json& step : out["steps"]) {
    const Eigen::VectorXd sent = vec(step["sent_qdot"]);
    const Eigen::VectorXd look = vec(step["q"]);
    if (step["status"] == "stopped" && sent.cwiseAbs().maxCoeff() == 0.0) {
      ++stopped;
    } else {
      EXPECT_LT((sent * dt - (look - from)).cwiseAbs().maxCoeff(), 1e-9)
          << "a step other than the look-ahead's was sent";
      EXPECT_GE(step["clearance"].get<double>(), out["stop_distance"].get<double>() - 1e-6)
          << "the look-ahead allowed a step inside the stop distance";
    }
    from = vec(step["reported_q"]);
  }
  EXPECT_GT(stopped, 0) << "the jog never reached the table";
}

}  // namespace
}  // namespace handey
