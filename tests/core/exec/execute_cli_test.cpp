// handey-cli execute: refused without --approve, runs the hand-made Figure-1 plan on the
// simulated robot with it and writes the resulting scene; a stale plan is refused.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/robotd_process.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

using nlohmann::json;

class ExecuteCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    hand_ = std::make_unique<HandPlan>(makeFigure1HandPlan());
    if (hand_->ok) {
      plan_path_ = tempDir() + "/figure1.plan.json";
      savePlan(hand_->plan, plan_path_);
    }
  }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override { ASSERT_TRUE(hand_->ok) << hand_->why; }

  static std::unique_ptr<HandPlan> hand_;
  static std::string plan_path_;
};

std::unique_ptr<HandPlan> ExecuteCli::hand_;
std::string ExecuteCli::plan_path_;

TEST_F(ExecuteCli, WithoutApprovalNothingRuns) {
  const std::string out = tempDir() + "/result.scene.json";
  const CliResult r = runCli("execute --scene '" + hand_->scene_path + "' --plan '" + plan_path_ +
                             "' --out '" + out + "'");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("not approved"), std::string::npos) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["status"], "refused");
  EXPECT_EQ(j["ops_executed"], 0);
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(ExecuteCli, AnApprovedPlanRunsAndWritesTheResultingScene) {
  const std::string out = tempDir() + "/result.scene.json";
  const CliResult r = runCli("execute --scene '" + hand_->scene_path + "' --plan '" + plan_path_ +
                             "' --approve --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["status"], "completed");
  EXPECT_EQ(j["ops_executed"], hand_->plan.ops.size());
  EXPECT_TRUE(j["held"].is_null());
  EXPECT_NEAR(j["time_s"].get<double>(), hand_->plan.metrics.duration_s, 1e-6);
  ASSERT_TRUE(j["parts"].contains("A"));
  const std::vector<double> xyz = j["parts"]["A"]["xyz"].get<std::vector<double>>();
  EXPECT_LT((Eigen::Vector3d(xyz[0], xyz[1], xyz[2]) - hand_->goal.translation()).norm(), 0.0005);

  // The written scene has A at its final place and the arm where the plan left it.
  const Scene after = loadScene(out);
  EXPECT_LT((after.body("A").pose.translation() - hand_->goal.translation()).norm(), 0.0005);
  EXPECT_LT(rotationDistance(after.body("A").pose, hand_->goal), 0.05 * M_PI / 180.0);
  ASSERT_EQ(after.state.q.size(), 6u);
  EXPECT_NEAR(after.state.q[0], hand_->plan.ops.back().path.back()[0], 1e-9);
  EXPECT_FALSE(after.held());

  // The plan is stale in the world it left.
  const CliResult again =
      runCli("execute --scene '" + out + "' --plan '" + plan_path_ + "' --approve");
  EXPECT_EQ(again.exit_code, 1) << again.err;
  EXPECT_NE(again.err.find("stale"), std::string::npos) << again.err;
  EXPECT_EQ(json::parse(again.out)["status"], "refused");
}

TEST_F(ExecuteCli, WithoutOutItOnlyPrints) {
  const std::string dir = tempDir();
  const CliResult r =
      runCli("execute --scene '" + hand_->scene_path + "' --plan '" + plan_path_ + "' --approve");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["status"], "completed");
  EXPECT_FALSE(json::parse(r.out).contains("scene_out"));
}

TEST_F(ExecuteCli, AMalformedPlanIsBadInput) {
  const std::string path = tempDir() + "/bad.plan.json";
  std::ofstream(path) << "{\"format\": \"handey-plan/1\", \"status\": ";
  const CliResult r =
      runCli("execute --scene '" + hand_->scene_path + "' --plan '" + path + "' --approve");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
}

TEST_F(ExecuteCli, RunsOnAControllerOverTheRobotLinkWithTheSharedToken) {
  const std::string token = "cli-test-token-1234-Zq8Wv2";
  Robotd robotd(token, {"--time-scale", "0"});
  ASSERT_GT(robotd.port(), 0) << "handey-robotd did not start";
  const std::string token_file = tempDir() + "/robot.token";
  writePrivateFile(token_file, token + "\n");
  const std::string base =
      "execute --scene '" + hand_->scene_path + "' --plan '" + plan_path_ +
      "' --approve --time-scale 0 --robot 127.0.0.1:" + std::to_string(robotd.port());
  const CliResult r = runCli(base + " --token-file '" + token_file + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["status"], "completed");
  EXPECT_NE(j["driver"].get<std::string>().find("robot link"), std::string::npos) << j["driver"];

  const std::string wrong = tempDir() + "/wrong.token";
  writePrivateFile(wrong, "not-the-token-but-long-enough-9\n");
  const CliResult refused = runCli(base + " --token-file '" + wrong + "'");
  EXPECT_EQ(refused.exit_code, 1) << refused.err;
  EXPECT_NE(refused.err.find("unauthorized"), std::string::npos) << refused.err;

  const CliResult bad =
      runCli(base.substr(0, base.rfind(':')) + ":port --token-file '" + token_file + "'");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--robot"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace handey::test
