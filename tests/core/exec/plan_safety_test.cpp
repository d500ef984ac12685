// Plan safety: a plan reaches the arm only if it is the plan the operator
// approved, made for this scene, in the world as it is now. A plan edited after approval, a
// plan for another scene and a plan whose world changed since planning are each refused with
// the reason, on the simulated robot and over the robot link alike (a controller in process,
// and a separate handey-robotd), and nothing moves: the controller's arm stays where it was
// and no depth map is taken. The same through `handey-cli execute`.

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "core/exec/execute.hpp"
#include "core/exec/network_robot.hpp"
#include "core/exec/robot_link_server.hpp"
#include "core/exec/simulated_robot.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene_file.hpp"
#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::HandPlan;
constexpr const char* kToken = "plan-safety-token-4Kp9xQ2mW";

enum class DriverKind { Simulated, InProcessLink, Robotd };

std::string nameOf(DriverKind kind) {
  switch (kind) {
    case DriverKind::Simulated:
      return "Simulated";
    case DriverKind::InProcessLink:
      return "InProcessLink";
    case DriverKind::Robotd:
      return "Robotd";
  }
  return "?";
}

// One driver under test, with a way to ask the robot (not the operator's model) where it is.
class DriverUnderTest {
 public:
  DriverUnderTest(DriverKind kind, const Scene& scene) {
    switch (kind) {
      case DriverKind::Simulated:
        simulated_ = std::make_unique<SimulatedRobot>(scene);
        break;
      case DriverKind::InProcessLink: {
        controller_ = std::make_unique<SimulatedRobot>(scene);
        RobotServerOptions options;
        options.port = 0;
        options.token = kToken;
        options.time_scale = 0.0;
        server_ = std::make_unique<RobotServer>(*controller_, options);
        port_ = server_->port();
        thread_ = std::thread([this] { server_->serve(stop_); });
        break;
      }
      case DriverKind::Robotd:
        robotd_ =
            std::make_unique<test::Robotd>(kToken, std::vector<std::string>{"--time-scale", "0"});
        port_ = robotd_->port();
        break;
    }
    if (!simulated_ && port_ > 0) {
      NetworkRobotOptions options;
      options.port = port_;
      options.token = kToken;
      options.motion_time_scale = 0.0;
      network_ = std::make_unique<NetworkRobot>(options);
    }
  }
  ~DriverUnderTest() {
    network_.reset();
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  bool ready() const { return simulated_ || network_; }
  RobotDriver& driver() { return simulated_ ? static_cast<RobotDriver&>(*simulated_) : *network_; }
  /// Where the robot itself has its arm: the simulated robot's or the in-process controller's
  /// state, or handey-robotd's asked again over a new connection.
  Eigen::VectorXd robotJoints() {
    if (simulated_) return simulated_->currentJoints();
    if (controller_) return controller_->currentJoints();
    network_->reconnect();
    return network_->currentJoints();
  }

 private:
  std::unique_ptr<SimulatedRobot> simulated_;
  std::unique_ptr<SimulatedRobot> controller_;
  std::unique_ptr<RobotServer> server_;
  std::unique_ptr<test::Robotd> robotd_;
  std::unique_ptr<NetworkRobot> network_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  int port_ = 0;
};

class PlanSafety : public ::testing::TestWithParam<DriverKind> {
 protected:
  static void SetUpTestSuite() { hand_ = std::make_unique<HandPlan>(test::makeFigure1HandPlan()); }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override {
    ASSERT_TRUE(hand_->ok) << hand_->why;
    robot_ = std::make_unique<DriverUnderTest>(GetParam(), hand_->scene);
    ASSERT_TRUE(robot_->ready()) << "the controller did not start";
    start_ = robot_->robotJoints();
  }

  // Runs and checks the refusal: the reason contains `why`, nothing executed, the operator's
  // model unchanged, the robot's arm where it was.
  void expectRefused(const Plan& plan, const Approval& approval, Scene world,
                     const std::string& why) {
    const std::string before = sceneFingerprint(world);
    const ExecutionReport r = execute(plan, approval, world, robot_->driver());
    EXPECT_EQ(r.status, ExecutionReport::Status::Refused) << r.reason;
    EXPECT_NE(r.reason.find(why), std::string::npos) << r.reason;
    EXPECT_EQ(r.ops_executed, 0);
    EXPECT_EQ(r.depth_maps, 0);
    EXPECT_EQ(sceneFingerprint(world), before) << "the operator's model is untouched";
    EXPECT_TRUE(robot_->robotJoints().isApprox(start_, 1e-12)) << "the arm did not move";
  }

  static std::unique_ptr<HandPlan> hand_;
  std::unique_ptr<DriverUnderTest> robot_;
  Eigen::VectorXd start_;
};

std::unique_ptr<HandPlan> PlanSafety::hand_;

TEST_P(PlanSafety, APlanEditedAfterApprovalIsRefused) {
  const Approval approval = approve(hand_->plan);
  // Edits an operator or a file could make after approving: a waypoint, a time, a gripper
  // opening, an operation dropped.
  Plan moved = hand_->plan;
  moved.ops[1].path.back()[0] += 1e-4;
  expectRefused(moved, approval, hand_->scene, "approved for another plan");
  Plan slower = hand_->plan;
  slower.ops[1].times.back() += 0.5;
  expectRefused(slower, approval, hand_->scene, "approved for another plan");
  Plan dropped = hand_->plan;
  dropped.ops.erase(dropped.ops.begin() + 1);
  expectRefused(dropped, approval, hand_->scene, "approved for another plan");
  expectRefused(hand_->plan, Approval{}, hand_->scene, "not approved");
}

TEST_P(PlanSafety, APlanForAnotherSceneIsRefused) {
  // The same plan, approved as it is, executed in another workcell (another scene file).
  Scene other = loadScene(test::modelPath("scenes/figure1.scene.json"));
  other.name = "another cell";
  Pose b = other.body("B").pose;
  b.translation().y() += 0.05;
  other.setPose("B", b);
  expectRefused(hand_->plan, approve(hand_->plan), other, "stale");
}

TEST_P(PlanSafety, APlanWhoseWorldChangedSincePlanningIsRefused) {
  // The operator's world moved on: a part nudged, the arm jogged, a body added.
  Scene nudged = hand_->scene;
  Pose a = nudged.body("A").pose;
  a.translation().x() += 0.002;
  nudged.setPose("A", a);
  expectRefused(hand_->plan, approve(hand_->plan), nudged, "stale");

  Scene jogged = hand_->scene;
  const auto arm = loadSceneArm(jogged, false);
  Eigen::VectorXd q = sceneConfiguration(jogged, *arm);
  q[0] += 0.01;
  jogged.state.q.assign(q.data(), q.data() + q.size());
  expectRefused(hand_->plan, approve(hand_->plan), jogged, "stale");
}

TEST_P(PlanSafety, TheApprovedPlanInItsWorldDoesRun) {
  // The refusals above are not a driver that refuses everything.
  Scene world = hand_->scene;
  const ExecutionReport r = execute(hand_->plan, approve(hand_->plan), world, robot_->driver());
  EXPECT_EQ(r.status, ExecutionReport::Status::Completed) << r.reason;
  EXPECT_FALSE(robot_->robotJoints().isApprox(start_, 1e-6)) << "the arm moved";
}

INSTANTIATE_TEST_SUITE_P(Drivers, PlanSafety,
                         ::testing::Values(DriverKind::Simulated, DriverKind::InProcessLink,
                                           DriverKind::Robotd),
                         [](const auto& info) { return nameOf(info.param); });

// --- the same through the command line ---

class PlanSafetyCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    hand_ = std::make_unique<HandPlan>(test::makeFigure1HandPlan());
    dir_ = test::tempDir() + "/plan_safety_cli";
    std::filesystem::create_directories(dir_);
    if (hand_->ok) savePlan(hand_->plan, dir_ + "/figure1.plan.json");
    test::writePrivateFile(dir_ + "/token", std::string(kToken) + "\n");
  }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override { ASSERT_TRUE(hand_->ok) << hand_->why; }

  static std::string quoted(const std::string& s) { return "'" + s + "'"; }

  static std::unique_ptr<HandPlan> hand_;
  static std::string dir_;
};

std::unique_ptr<HandPlan> PlanSafetyCli::hand_;
std::string PlanSafetyCli::dir_;

TEST_F(PlanSafetyCli, APlanFileEditedAfterItsDigestWasApprovedIsRefusedOnBothDrivers) {
  const std::string plan_path = dir_ + "/figure1.plan.json";
  const test::CliResult validated = test::runCli("validate --scene " + quoted(hand_->scene_path) +
                                                 " --plan " + quoted(plan_path));
  ASSERT_EQ(validated.exit_code, 0) << validated.err;
  const std::string digest = nlohmann::json::parse(validated.out)["plan_digest"];
  ASSERT_EQ(digest, planDigest(hand_->plan));

  // The file is edited after the operator approved that digest.
  Plan edited = hand_->plan;
  edited.ops[1].times.back() += 0.25;
  const std::string edited_path = dir_ + "/edited.plan.json";
  savePlan(edited, edited_path);
  const std::string out = dir_ + "/result.scene.json";
  std::filesystem::remove(out);

  test::Robotd robotd(kToken, {"--time-scale", "0"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  for (const std::string& robot :
       {std::string(), " --robot 127.0.0.1:" + std::to_string(robotd.port()) +
                           " --time-scale 0 --token-file " + quoted(dir_ + "/token")}) {
    SCOPED_TRACE(robot.empty() ? "simulated" : "robot link");
    const test::CliResult r = test::runCli(
        "execute --scene " + quoted(hand_->scene_path) + " --plan " + quoted(edited_path) +
        " --approved-digest " + digest + " --out " + quoted(out) + robot);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("approved for another plan"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << "nothing ran, nothing written";
    // The unedited file with that digest runs.
    const test::CliResult ok =
        test::runCli("execute --scene " + quoted(hand_->scene_path) + " --plan " +
                     quoted(plan_path) + " --approved-digest " + digest + robot);
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
  }
}

TEST_F(PlanSafetyCli, APlanForAnotherSceneIsRefusedOnBothDrivers) {
  Scene other = hand_->scene;
  Pose b = other.body("B").pose;
  b.translation().x() += 0.01;
  other.setPose("B", b);
  const std::string other_path = dir_ + "/other.scene.json";
  saveScene(other, other_path);
  test::Robotd robotd(kToken, {"--time-scale", "0"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  for (const std::string& robot :
       {std::string(), " --robot 127.0.0.1:" + std::to_string(robotd.port()) +
                           " --time-scale 0 --token-file " + quoted(dir_ + "/token")}) {
    SCOPED_TRACE(robot.empty() ? "simulated" : "robot link");
    const test::CliResult r =
        test::runCli("execute --scene " + quoted(other_path) + " --plan " +
                     quoted(dir_ + "/figure1.plan.json") + " --approve" + robot);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("stale"), std::string::npos) << r.err;
  }
}

// handey-robotd's arm moved by another client since the plan was made: execute reads the
// controller first and refuses the whole plan, nothing run (the sense and the first open
// included), the arm where the other client left it.
TEST_F(PlanSafetyCli, AControllerWhoseArmIsNotWhereThePlanStartsRunsNothing) {
  test::Robotd robotd(kToken, {"--time-scale", "0"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  NetworkRobotOptions options;
  options.port = robotd.port();
  options.token = kToken;
  options.motion_time_scale = 0.0;
  Eigen::VectorXd moved;
  {
    NetworkRobot other(options);
    const Eigen::VectorXd q = other.currentJoints();
    moved = q;
    moved[0] += 0.05;
    other.moveJoints({q, moved}, {0.0, 1.0});
  }
  const test::CliResult r =
      test::runCli("execute --scene " + quoted(hand_->scene_path) + " --plan " +
                   quoted(dir_ + "/figure1.plan.json") +
                   " --approve --robot 127.0.0.1:" + std::to_string(robotd.port()) +
                   " --time-scale 0 --token-file " + quoted(dir_ + "/token"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("not where the plan starts"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("\"ops_executed\": 0"), std::string::npos) << r.out;
  NetworkRobot check(options);
  EXPECT_TRUE(check.currentJoints().isApprox(moved, 1e-9)) << "the arm did not move";
}

TEST_F(PlanSafetyCli, BothApprovalFormsAtOnceAreBadInput) {
  const test::CliResult r =
      test::runCli("execute --scene " + quoted(hand_->scene_path) + " --plan " +
                   quoted(dir_ + "/figure1.plan.json") + " --approve --approved-digest abc");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--approved-digest"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace handey
