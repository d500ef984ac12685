// handey-cli grasps and its bad input.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using Json = nlohmann::json;

std::string figure1() { return test::modelPath("scenes/figure1.scene.json"); }

// A copy of the Figure-1 scene beside copies of its parts and robot (the scene's relative
// paths keep working), changed by `edit`.
template <typename Edit>
std::string editedScene(const std::string& name, Edit edit) {
  const std::filesystem::path dir = std::filesystem::path(test::tempDir()) / ("cell_" + name);
  std::filesystem::create_directories(dir / "scenes");
  for (const char* sub : {"parts", "robots"}) {
    std::filesystem::copy(test::modelPath(sub), dir / sub,
                          std::filesystem::copy_options::recursive |
                              std::filesystem::copy_options::overwrite_existing);
  }
  Json scene = Json::parse(std::ifstream(figure1()));
  edit(scene, dir);
  const std::string path = (dir / "scenes" / (name + ".scene.json")).string();
  std::ofstream(path) << scene.dump(1);
  return path;
}

TEST(GraspsCli, EveryCandidateWithItsReason) {
  const test::CliResult r = test::runCli("grasps --scene " + figure1() + " --part A");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_EQ(j.at("status"), "ok");
  EXPECT_GT(j.at("valid_count").get<int>(), 0);
  EXPECT_EQ(j.at("grasps").size(), j.at("candidates").get<size_t>());
  int valid = 0;
  double last_z = -2.0;
  bool weaker = false;         // past the grasps with the full finger pad
  const double finger = 0.02;  // the bundled gripper's finger width
  for (const Json& g : j.at("grasps")) {
    const bool ok = g.at("valid");
    EXPECT_EQ(ok, g.at("reason").get<std::string>().empty()) << g.dump();
    if (!ok) continue;
    ++valid;
    EXPECT_FALSE(g.at("range").empty());
    EXPECT_TRUE(g.contains("gripper_pose_world"));
    // Sorted: the full pads first, each kind the most downward approach first.
    const bool weak =
        g.at("pad_width").get<double>() < finger - 1e-5 || g.at("shallow").get<bool>();
    EXPECT_FALSE(weaker && !weak) << g.dump();
    if (weak && !weaker) last_z = -2.0;
    weaker = weaker || weak;
    const double z = g.at("approach_world")[2];
    EXPECT_GE(z, last_z - 1e-9);
    last_z = z;
  }
  EXPECT_EQ(valid, j.at("valid_count").get<int>());
  EXPECT_TRUE(j.at("back_projected").empty());
}

TEST(GraspsCli, TaskBackProjectsBAndRejectsWhatBlocksTheAssembly) {
  const Json plain = Json::parse(test::runCli("grasps --scene " + figure1() + " --part A").out);
  const test::CliResult r = test::runCli("grasps --scene " + figure1() + " --part A --task " +
                                         test::modelPath("tasks/figure1.task.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  bool has_b = false;
  for (const Json& n : j.at("back_projected")) has_b |= n == "B (assembled)";
  EXPECT_TRUE(has_b) << j.at("back_projected").dump();
  int blocked = 0;
  for (const Json& g : j.at("grasps")) {
    if (g.at("reason") != "blocks the assembly") continue;
    ++blocked;
    EXPECT_EQ(g.at("detail"), "B (assembled)");
  }
  EXPECT_GT(blocked, 0);
  EXPECT_EQ(j.at("valid_count").get<int>() + blocked, plain.at("valid_count").get<int>());
}

TEST(GraspsCli, DepthMapGivesTheApproachOfTheFirstValidGrasps) {
  const std::string dir = test::tempDir();
  ASSERT_EQ(test::runCli("render-depth --scene " + figure1() + " --out " + dir + "/g.png" +
                         " --camera " + dir + "/g.json")
                .exit_code,
            0);
  const test::CliResult r = test::runCli("grasps --scene " + figure1() + " --part A --depth " +
                                         dir + "/g.png --camera " + dir + "/g.json --approaches 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  int with_path = 0, ok = 0;
  for (const Json& g : j.at("grasps")) {
    if (!g.contains("approach_path")) continue;
    ++with_path;
    const Json& a = g.at("approach_path");
    if (!a.at("ok").get<bool>()) {
      // E.g. a grasp low on A's side: its finger tips 2 mm above the table, inside the
      // approach's 3 mm clearance from the table's depth points.
      EXPECT_FALSE(a.at("reason").get<std::string>().empty());
      continue;
    }
    ++ok;
    EXPECT_GE(a.at("path").size(), 2u);
    EXPECT_GE(a.at("min_clearance").get<double>(), 0.003);
  }
  EXPECT_EQ(with_path, 3) << r.err;
  EXPECT_GE(ok, 2);
}

TEST(GraspsCli, TaskAndDepthMapTogetherAddTheAssemblyToTheApproachObstacles) {
  const std::string dir = test::tempDir();
  ASSERT_EQ(test::runCli("render-depth --scene " + figure1() + " --out " + dir + "/t.png" +
                         " --camera " + dir + "/t.json")
                .exit_code,
            0);
  const test::CliResult r = test::runCli("grasps --scene " + figure1() + " --part A --task " +
                                         test::modelPath("tasks/figure1.task.json") + " --depth " +
                                         dir + "/t.png --camera " + dir + "/t.json --approaches 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_GT(j.at("approach_obstacle_points").at("assembly").get<int>(), 1000);
  EXPECT_GT(j.at("approach_obstacle_points").at("depth").get<int>(), 100000);
  int with_path = 0;
  for (const Json& g : j.at("grasps")) with_path += g.contains("approach_path") ? 1 : 0;
  EXPECT_EQ(with_path, 2);
}

TEST(GraspsCli, APartOutOfReachHasNoGraspAndSaysNoIk) {
  const std::string scene = editedScene("far", [](Json& s, const std::filesystem::path&) {
    for (Json& b : s.at("bodies"))
      if (b.at("name") == "A") b["pose"]["xyz"] = Json::array({3.0, 0.0, 0.0});
  });
  const test::CliResult r = test::runCli("grasps --scene " + scene + " --part A");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const Json j = Json::parse(r.out);
  EXPECT_EQ(j.at("status"), "no_grasp");
  int no_ik = 0;
  for (const Json& g : j.at("grasps")) no_ik += g.at("reason") == "no IK" ? 1 : 0;
  EXPECT_GT(no_ik, 0);
}

TEST(GraspsCli, AnOpenPartExitsTwo) {
  const std::string scene = editedScene("open", [](Json& s, const std::filesystem::path& dir) {
    std::ofstream stl(dir / "parts" / "open.stl");
    stl << "solid open\n";
    const char* tris[3][3] = {{"0 0 0", "0.05 0 0", "0 0.05 0"},
                              {"0 0 0", "0.05 0 0", "0 0 0.05"},
                              {"0 0 0", "0 0.05 0", "0 0 0.05"}};
    for (const auto& t : tris) {
      stl << "facet normal 0 0 0\nouter loop\n";
      for (const char* v : t) stl << "vertex " << v << "\n";
      stl << "endloop\nendfacet\n";
    }
    stl << "endsolid open\n";
    for (Json& b : s.at("bodies"))
      if (b.at("name") == "A") b["shape"]["mesh"] = "../parts/open.stl";
  });
  const test::CliResult r = test::runCli("grasps --scene " + scene + " --part A");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not closed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("open.stl"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty() || r.out.find("grasps") == std::string::npos);
}

TEST(GraspsCli, AGripperThatDoesNotOpenExitsTwo) {
  const std::string scene = editedScene("shut", [](Json& s, const std::filesystem::path&) {
    s["gripper"]["opening"] = Json::array({0.0, 0.0});
  });
  const test::CliResult r = test::runCli("grasps --scene " + scene + " --part A");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("opening"), std::string::npos) << r.err;
}

TEST(GraspsCli, ADepthMapThatMissesThePartExitsTwo) {
  const std::string dir = test::tempDir();
  ASSERT_EQ(test::runCli("render-depth --scene " + figure1() + " --out " + dir + "/m.png" +
                         " --camera " + dir + "/m.json")
                .exit_code,
            0);
  // The same map said to be taken 5 m to the side.
  Json camera = Json::parse(std::ifstream(dir + "/m.json"));
  camera["cam_t_w2c"][0] = camera["cam_t_w2c"][0].get<double>() + 5000.0;
  std::ofstream(dir + "/m.json") << camera.dump();
  const test::CliResult r = test::runCli("grasps --scene " + figure1() + " --part A --depth " +
                                         dir + "/m.png --camera " + dir + "/m.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("does not cover"), std::string::npos) << r.err;
}

TEST(GraspsCli, UnknownPartAndStepWithoutTaskExitTwo) {
  EXPECT_EQ(test::runCli("grasps --scene " + figure1() + " --part nothing").exit_code, 2);
  EXPECT_EQ(test::runCli("grasps --scene " + figure1() + " --part A --step 1").exit_code, 2);
  EXPECT_EQ(test::runCli("grasps --scene " + figure1() + " --part A --approaches -1").exit_code, 2);
}

}  // namespace
}  // namespace handey
