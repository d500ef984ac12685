// The robot link: the line protocol's strict parser, the controller side
// (RobotServer) and the workstation side (NetworkRobot) over real TCP on loopback, in process
// and against a separate handey-robotd; a wrong token, malformed lines and a controller killed
// mid-motion are each handled as the issue states.

#include "core/exec/robot_link.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

#include "core/common/error.hpp"
#include "core/exec/execute.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_link_server.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/exec/tcp_line.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene_file.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using namespace std::chrono_literals;
constexpr const char* kToken = "s3cret-token-for-tests";

std::string messageOf(const std::string& line) {
  try {
    parseLinkRequest(line);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(RobotLinkProtocol, RequestsRoundTrip) {
  LinkRequest move;
  move.id = 42;
  move.token = kToken;
  move.command = LinkRequest::Command::MoveJoints;
  move.path = {Eigen::VectorXd::Zero(6), Eigen::VectorXd::Constant(6, 0.25)};
  move.times = {0.0, 1.5};
  const LinkRequest back = parseLinkRequest(formatLinkRequest(move));
  EXPECT_EQ(back.id, 42);
  EXPECT_EQ(back.token, kToken);
  EXPECT_EQ(back.command, LinkRequest::Command::MoveJoints);
  ASSERT_EQ(back.path.size(), 2u);
  EXPECT_TRUE(back.path[1].isApprox(move.path[1]));
  EXPECT_EQ(back.times, move.times);

  LinkRequest grip;
  grip.token = kToken;
  grip.command = LinkRequest::Command::Gripper;
  grip.opening = 0.035;
  EXPECT_DOUBLE_EQ(parseLinkRequest(formatLinkRequest(grip)).opening, 0.035);

  grip.opening = std::nan("");
  EXPECT_THROW(formatLinkRequest(grip), InputError) << "NaN never goes on the wire";
}

TEST(RobotLinkProtocol, ADepthMapTravelsToATenthOfAMillimetre) {
  CameraModel camera;
  camera.width = 8;
  camera.height = 5;
  camera.pose = Pose::Identity();
  camera.pose.translation() = Eigen::Vector3d(0.1, -0.2, 1.5);
  DepthMap map(camera);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u)
      map.at(u, v) = (u + v) % 4 == 0 ? 0.0f : 0.5f + 0.0123f * u + 0.1f * v;
  }
  LinkReply reply;
  reply.id = 7;
  reply.ok = true;
  reply.q = Eigen::VectorXd::Constant(6, 0.5);
  reply.opening = 0.08;
  reply.depth = map;
  const LinkReply back = parseLinkReply(formatLinkReply(reply));
  ASSERT_TRUE(back.depth.has_value());
  EXPECT_EQ(back.depth->width(), 8);
  EXPECT_TRUE(back.depth->camera().pose.isApprox(camera.pose));
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      EXPECT_NEAR(back.depth->at(u, v), map.at(u, v), 0.5e-4) << u << "," << v;
    }
  }
  EXPECT_FALSE(back.depth->valid(0, 0)) << "no return stays no return";
}

TEST(RobotLinkProtocol, MalformedRequestsAreRefusedNamingTheField) {
  const std::string t = std::string("\"token\": \"") + kToken + "\"";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not json", "line 1"},
      {"{" + t + ", \"cmd\": \"fly\"}", "unknown command 'fly'"},
      {"{\"cmd\": \"state\"}", "token"},
      {"{" + t + ", \"cmd\": \"state\", \"speed\": 3}", "speed"},
      {"{" + t + ", \"cmd\": \"gripper\"}", "opening"},
      {"{" + t + ", \"cmd\": \"gripper\", \"opening\": -0.01}", "opening"},
      {"{" + t + ", \"cmd\": \"gripper\", \"opening\": NaN}", "line 1"},
      {"{" + t + ", \"cmd\": \"move_joints\", \"path\": [[0,0,0,0,0,0],[0,0,0]], \"times\": [0,1]}",
       "path[1]"},
      {"{" + t + ", \"cmd\": \"move_joints\", \"path\": [[0,0,0,0,0,0]], \"times\": [0,1]}",
       "times"},
      {"{" + t + ", \"cmd\": \"move_joints\", \"path\": [[0,0],[1,1]], \"times\": [1,0]}",
       "non-decreasing"},
      {"{" + t + ", \"cmd\": \"move_joints\", \"path\": [], \"times\": []}", "waypoints"},
      {"{" + t + ", \"cmd\": \"state\", \"opening\": 1}", "opening"},
      {"{" + t + ", \"cmd\": \"state\", \"id\": 1.5}", "id"},
      {"{" + t + ", \"cmd\": 3}", "cmd"},
      {std::string(kRobotLinkMaxRequestBytes + 1, ' '), "limit"},
  };
  for (const auto& [line, expected] : cases) {
    const std::string message = messageOf(line);
    EXPECT_NE(message.find(expected), std::string::npos)
        << line.substr(0, 120) << " -> '" << message << "'";
  }
}

TEST(RobotLinkProtocol, OnlyLoopbackAddressesCountAsThisMachine) {
  EXPECT_TRUE(isLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(isLoopbackHost("127.1.2.3"));
  EXPECT_TRUE(isLoopbackHost("localhost"));
  EXPECT_TRUE(isLoopbackHost("::1"));
  EXPECT_FALSE(isLoopbackHost("0.0.0.0"));
  EXPECT_FALSE(isLoopbackHost("10.0.0.5"));
  EXPECT_FALSE(isLoopbackHost("127.0.0.1.example.com"));
  // Numeric: no part beyond 255, four parts, nothing a resolver could turn into an address.
  EXPECT_FALSE(isLoopbackHost("127.0.0.999"));
  EXPECT_FALSE(isLoopbackHost("127.0.0"));
  EXPECT_FALSE(isLoopbackHost("127.0.0.1 "));
  EXPECT_FALSE(isLoopbackHost("::2"));
  EXPECT_TRUE(isLoopbackHost("127.255.255.254"));
  EXPECT_TRUE(isLoopbackHost("0:0:0:0:0:0:0:1"));
}

// ---- over TCP, in process --------------------------------------------------------------

class RobotLinkTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    hand_ = std::make_unique<test::HandPlan>(test::makeFigure1HandPlan());
  }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override { ASSERT_TRUE(hand_->ok) << hand_->why; }
  void TearDown() override { stopServer(); }

  void startServer(double time_scale = 0.0) {
    sim_ = std::make_unique<SimulatedRobot>(hand_->scene);
    RobotServerOptions options;
    options.port = 0;
    options.token = kToken;
    options.time_scale = time_scale;
    server_ = std::make_unique<RobotServer>(*sim_, options);
    stop_ = false;
    thread_ = std::thread([this] { server_->serve(stop_); });
  }
  void stopServer() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  NetworkRobotOptions clientOptions() const {
    NetworkRobotOptions options;
    options.port = server_->port();
    options.token = kToken;
    options.motion_time_scale = 0.0;
    return options;
  }

  static std::unique_ptr<test::HandPlan> hand_;
  std::unique_ptr<SimulatedRobot> sim_;
  std::unique_ptr<RobotServer> server_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::unique_ptr<test::HandPlan> RobotLinkTest::hand_;

TEST_F(RobotLinkTest, TheNetworkDriverExecutesTheFigure1PlanOnTheController) {
  startServer();
  NetworkRobot robot(clientOptions());
  EXPECT_TRUE(robot.stateKnown());
  EXPECT_NE(robot.name().find(sim_->name()), std::string::npos) << robot.name();
  Scene world = hand_->scene;
  const ExecutionReport r = execute(hand_->plan, approve(hand_->plan), world, robot);
  ASSERT_EQ(r.status, ExecutionReport::Status::Completed) << r.reason;
  EXPECT_EQ(r.depth_maps, 1);
  // Both world models, the workstation's and the controller's, end with A at its goal.
  EXPECT_LT((world.body("A").pose.translation() - hand_->goal.translation()).norm(), 1e-6);
  EXPECT_LT((sim_->world().body("A").pose.translation() - hand_->goal.translation()).norm(), 5e-4);
  EXPECT_TRUE(robot.currentJoints().isApprox(sim_->currentJoints()));
}

TEST_F(RobotLinkTest, AWrongTokenIsRefusedAndNothingMoves) {
  startServer();
  NetworkRobotOptions options = clientOptions();
  options.token = "not-the-token-but-long-enough-9";
  try {
    NetworkRobot robot(options);
    ADD_FAILURE() << "a wrong token connected";
  } catch (const DriverError& e) {
    EXPECT_NE(std::string(e.what()).find("unauthorized"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sim_->clock(), 0.0);
  // The controller keeps serving: the right token still connects.
  NetworkRobot robot(clientOptions());
  EXPECT_TRUE(robot.stateKnown());
}

TEST_F(RobotLinkTest, MalformedLinesGetAnErrorReplyAndTheSessionGoesOn) {
  startServer();
  TcpLine raw = TcpLine::connect("127.0.0.1", server_->port(), 2s);
  raw.writeLine("{\"cmd\": \"move_joints\", garbage");
  auto reply = raw.readLine(kRobotLinkMaxReplyBytes, 5s);
  ASSERT_TRUE(reply);
  LinkReply parsed = parseLinkReply(*reply);
  EXPECT_FALSE(parsed.ok);
  EXPECT_NE(parsed.error.find("malformed"), std::string::npos) << parsed.error;

  raw.writeLine(std::string("{\"id\": 9, \"token\": \"") + kToken +
                "\", \"cmd\": \"move_joints\", \"path\": [[9,9,9,9,9,9]], \"times\": [0]}");
  reply = raw.readLine(kRobotLinkMaxReplyBytes, 5s);
  ASSERT_TRUE(reply);
  parsed = parseLinkReply(*reply);
  EXPECT_FALSE(parsed.ok) << "a path that does not start where the arm is must be refused";
  EXPECT_EQ(parsed.id, 9);

  raw.writeLine(std::string("{\"id\": 10, \"token\": \"") + kToken + "\", \"cmd\": \"state\"}");
  reply = raw.readLine(kRobotLinkMaxReplyBytes, 5s);
  ASSERT_TRUE(reply);
  parsed = parseLinkReply(*reply);
  EXPECT_TRUE(parsed.ok) << parsed.error;
  EXPECT_EQ(parsed.q.size(), 6);
  EXPECT_EQ(sim_->clock(), 0.0);
}

TEST_F(RobotLinkTest, ALineBeyondTheLimitClosesTheConnection) {
  startServer();
  TcpLine raw = TcpLine::connect("127.0.0.1", server_->port(), 2s);
  raw.writeLine(std::string(kRobotLinkMaxRequestBytes + 10, 'x'));
  const auto reply = raw.readLine(kRobotLinkMaxReplyBytes, 5s);
  ASSERT_TRUE(reply);
  EXPECT_NE(parseLinkReply(*reply).error.find("limit"), std::string::npos) << *reply;
  EXPECT_THROW(raw.readLine(kRobotLinkMaxReplyBytes, 5s), LinkError) << "closed after it";
}

TEST_F(RobotLinkTest, RemoteAddressesAndShortTokensNeedToBeAskedFor) {
  SimulatedRobot sim(hand_->scene);
  RobotServerOptions options;
  options.port = 0;
  options.token = "short";
  EXPECT_THROW(RobotServer(sim, options), InputError);
  options.token = kToken;
  options.host = "0.0.0.0";
  EXPECT_THROW(RobotServer(sim, options), InputError);
  NetworkRobotOptions client;
  client.host = "192.0.2.1";
  client.token = kToken;
  EXPECT_THROW(NetworkRobot{client}, InputError);
}

TEST_F(RobotLinkTest, NoControllerIsADriverErrorNotACrash) {
  startServer();
  const int port = server_->port();
  stopServer();
  server_.reset();  // the port is closed now
  NetworkRobotOptions options;
  options.port = port;
  options.token = kToken;
  options.connect_timeout = 500ms;
  EXPECT_THROW(NetworkRobot{options}, DriverError);
}

// ---- against a separate handey-robotd ---------------------------------------------------

TEST_F(RobotLinkTest, TheDriverExecutesAPlanAgainstHandeyRobotd) {
  test::Robotd robotd(kToken, {"--time-scale", "0"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  NetworkRobotOptions options;
  options.port = robotd.port();
  options.token = kToken;
  options.motion_time_scale = 0.0;
  NetworkRobot robot(options);
  Scene world = hand_->scene;
  const ExecutionReport r = execute(hand_->plan, approve(hand_->plan), world, robot);
  ASSERT_EQ(r.status, ExecutionReport::Status::Completed) << r.reason;
  EXPECT_EQ(r.ops_executed, static_cast<int>(hand_->plan.ops.size()));
  EXPECT_LT((world.body("A").pose.translation() - hand_->goal.translation()).norm(), 1e-6);
  EXPECT_TRUE(robot.currentJoints().isApprox(hand_->plan.ops.back().path.back(), 1e-9));
}

TEST_F(RobotLinkTest, AControllerKilledMidMotionLeavesTheStateUnknownAndThePlanStopped) {
  // Moves take their real time, so the kill lands inside the first gross motion.
  test::Robotd robotd(kToken, {"--time-scale", "1"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  ASSERT_GT(hand_->plan.ops[1].times.back(), 0.8) << "the first move must last long enough";
  NetworkRobotOptions options;
  options.port = robotd.port();
  options.token = kToken;
  NetworkRobot robot(options);
  Scene world = hand_->scene;
  const Approval approval = approve(hand_->plan);
  std::promise<void> sensed;
  ExecuteOptions exec;
  exec.progress = [&](int index, int, const PlanOp& op) {
    if (index == 0) {
      EXPECT_EQ(op.kind, PlanOp::Kind::Sense);
      sensed.set_value();
    }
  };
  auto running = std::async(std::launch::async,
                            [&] { return execute(hand_->plan, approval, world, robot, exec); });
  sensed.get_future().wait();
  std::this_thread::sleep_for(300ms);
  robotd.kill(SIGKILL);
  const ExecutionReport r = running.get();
  EXPECT_EQ(r.status, ExecutionReport::Status::Failed);
  EXPECT_EQ(r.ops_executed, 1);
  EXPECT_NE(r.reason.find("lost"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("unknown"), std::string::npos) << r.reason;
  EXPECT_FALSE(robot.stateKnown());
  // Not resumed: the same approval on the same driver is refused, and nothing is sent.
  const ExecutionReport again = execute(hand_->plan, approval, world, robot);
  EXPECT_EQ(again.status, ExecutionReport::Status::Refused);
  EXPECT_NE(again.reason.find("unknown"), std::string::npos) << again.reason;
  EXPECT_THROW(robot.setGripper(0.05), DriverError);
}

// Through the command line: execute --out after the link dropped writes the scene with the
// robot's state unknown, and planning from that scene is refused, naming state.known, until the
// state is read from the controller again.
TEST_F(RobotLinkTest, AfterALostLinkTheWrittenSceneSaysTheStateIsUnknownAndIsNotPlannedFrom) {
  const std::string dir = test::tempDir() + "/lost_link_cli";
  std::filesystem::create_directories(dir);
  const std::string plan_path = dir + "/figure1.plan.json";
  savePlan(hand_->plan, plan_path);
  test::writePrivateFile(dir + "/token", std::string(kToken) + "\n");
  const std::string out = dir + "/after.scene.json";
  std::filesystem::remove(out);
  // Moves take five times their robot time: the first gross motion (over 0.8 s) lasts over
  // 4 s, and the kill lands inside it however slowly the command starts.
  test::Robotd robotd(kToken, {"--time-scale", "5"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  auto running = std::async(std::launch::async, [&] {
    return test::runCli("execute --scene '" + hand_->scene_path + "' --plan '" + plan_path +
                        "' --approve --robot 127.0.0.1:" + std::to_string(robotd.port()) +
                        " --time-scale 5 --token-file '" + dir + "/token' --out '" + out + "'");
  });
  std::this_thread::sleep_for(2000ms);
  robotd.kill(SIGKILL);
  const test::CliResult r = running.get();
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.out.find("\"state_known\": false"), std::string::npos) << r.out;
  ASSERT_TRUE(std::filesystem::exists(out)) << r.err;
  const Scene after = loadScene(out);
  EXPECT_FALSE(after.state.known);
  const test::CliResult plan =
      test::runCli("plan --scene '" + out + "' --task '" + hand_->task_path + "'");
  EXPECT_EQ(plan.exit_code, 2) << plan.err;
  EXPECT_NE(plan.err.find("state.known"), std::string::npos) << plan.err;
  EXPECT_NE(plan.err.find("unknown"), std::string::npos) << plan.err;
}

// The token file must be the owner's alone; and no token reaches the controller's log, even one
// a malformed request carries where a value is expected (echoed in the error).
TEST_F(RobotLinkTest, ATokenFileOthersCanReadIsRefusedAndNoTokenIsLogged) {
  const std::string path = test::tempDir() + "/shared.token";
  { std::ofstream(path) << kToken << "\n"; }
  std::filesystem::permissions(
      path,
      std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
          std::filesystem::perms::group_read | std::filesystem::perms::others_read,
      std::filesystem::perm_options::replace);
  test::expectError([&] { readLinkToken(path); }, path, "--token-file", "mode 0644");
  test::writePrivateFile(path, std::string(kToken) + "\n");
  EXPECT_EQ(readLinkToken(path), kToken);

  sim_ = std::make_unique<SimulatedRobot>(hand_->scene);
  RobotServerOptions options;
  options.port = 0;
  options.token = kToken;
  options.time_scale = 0.0;
  std::vector<std::string> lines;
  std::mutex mutex;
  options.log = [&](const std::string& line) {
    std::lock_guard<std::mutex> lock(mutex);
    lines.push_back(line);
  };
  server_ = std::make_unique<RobotServer>(*sim_, options);
  thread_ = std::thread([this] { server_->serve(stop_); });
  TcpLine raw = TcpLine::connect("127.0.0.1", server_->port(), 2s);
  raw.writeLine(std::string("{\"id\": 1, \"token\": \"") + kToken +
                "\", \"cmd\": \"gripper\", \"opening\": \"" + kToken + "\"}");
  ASSERT_TRUE(raw.readLine(kRobotLinkMaxReplyBytes, 5s));
  raw.writeLine(std::string("{\"id\": 2, \"token\": [\"") + kToken + "\"], \"cmd\": \"state\"}");
  ASSERT_TRUE(raw.readLine(kRobotLinkMaxReplyBytes, 5s));
  raw.close();
  stopServer();
  ASSERT_FALSE(lines.empty());
  for (const std::string& line : lines) {
    EXPECT_EQ(line.find(kToken), std::string::npos) << line;
  }
}

}  // namespace
}  // namespace handey
