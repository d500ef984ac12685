// handey-cli validate on a hand-made Figure-1 plan: exit 0 when it passes, 1 with the problems
// (a stale plan among them), 2 for a plan file that cannot be read.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "tests/core/task/figure1_hand_plan.hpp"
#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

using nlohmann::json;

class ValidateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { hand_ = std::make_unique<HandPlan>(makeFigure1HandPlan()); }
  static void TearDownTestSuite() { hand_.reset(); }
  void SetUp() override { ASSERT_TRUE(hand_->ok) << hand_->why; }

  static std::string save(const Plan& plan) {
    const std::string path = tempDir() + "/figure1.plan.json";
    savePlan(plan, path);
    return path;
  }
  static CliResult validate(const std::string& plan_path, const std::string& scene = "") {
    return runCli("validate --scene '" + (scene.empty() ? hand_->scene_path : scene) +
                  "' --plan '" + plan_path + "'");
  }

  static std::unique_ptr<HandPlan> hand_;
};

std::unique_ptr<HandPlan> ValidateCli::hand_;

TEST_F(ValidateCli, AValidPlanPasses) {
  const CliResult r = validate(save(hand_->plan));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_TRUE(j["problems"].empty());
  EXPECT_EQ(j["moves_checked"], 6);
  EXPECT_GT(j["segments_checked"].get<int>(), 0);
  EXPECT_GT(j["min_clearance"].get<double>(), 0.0);
  EXPECT_EQ(j["task"], hand_->task_path);
}

TEST_F(ValidateCli, ABrokenPlanExitsOneWithTheProblem) {
  Plan plan = hand_->plan;
  plan.ops[2].path.front()[0] += 0.05;
  const CliResult r = validate(save(plan));
  ASSERT_EQ(r.exit_code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_FALSE(j["ok"].get<bool>());
  ASSERT_FALSE(j["problems"].empty());
  EXPECT_NE(j["problems"][0].get<std::string>().find("op 2 (move, approach): does not start"),
            std::string::npos)
      << j["problems"].dump();
  EXPECT_NE(r.err.find("does not start where the arm is"), std::string::npos) << r.err;
}

TEST_F(ValidateCli, APlanForAnotherSceneIsStale) {
  // The same workcell with B 1 cm further along x.
  std::ifstream in(hand_->scene_path);
  json scene = json::parse(in);
  for (json& body : scene["bodies"]) {
    if (body["name"] == "B") body["pose"]["xyz"][0] = body["pose"]["xyz"][0].get<double>() + 0.01;
  }
  // Paths in the scene are relative to its folder: write the copy beside it... in a temp
  // folder, with the paths made absolute.
  scene["robot"]["urdf"] = modelPath("robots/puma560/puma560.urdf");
  for (json& body : scene["bodies"]) {
    if (body["shape"].contains("mesh")) {
      body["shape"]["mesh"] = modelPath(
          "parts/" +
          std::filesystem::path(body["shape"]["mesh"].get<std::string>()).filename().string());
    }
  }
  const std::string moved = tempDir() + "/moved.scene.json";
  std::ofstream(moved) << scene.dump(2);
  const CliResult r = validate(save(hand_->plan), moved);
  ASSERT_EQ(r.exit_code, 1) << r.err;
  const json j = json::parse(r.out);
  ASSERT_FALSE(j["problems"].empty());
  EXPECT_EQ(j["problems"][0].get<std::string>().rfind("stale:", 0), 0u) << j["problems"].dump();
}

TEST_F(ValidateCli, ATruncatedPlanFileIsBadInput) {
  const std::string path = save(hand_->plan);
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(path, std::ios::trunc) << text.substr(0, text.size() / 2);
  const CliResult r = validate(path);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST_F(ValidateCli, TheTaskIsFoundBesideThePlan) {
  const std::string dir = tempDir();
  std::filesystem::copy_file(hand_->task_path, dir + "/figure1.task.json");
  Plan plan = hand_->plan;
  plan.task = "figure1.task.json";
  const std::string path = dir + "/figure1.plan.json";
  savePlan(plan, path);
  const CliResult r = validate(path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["task"], dir + "/figure1.task.json");

  plan.task = "nowhere.task.json";
  savePlan(plan, path);
  const CliResult missing = validate(path);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("nowhere.task.json"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace handey::test
