// Input that cannot hang, crash or lie: a FIFO given for any input file is
// refused at once (every file is opened without waiting and read only if regular), --out onto
// anything but a regular file or a new path is refused and leaves it as it was, and XML nested
// deeper than kMaxXmlDepth (a URDF or an SRDF) is refused before it is parsed.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/common/error.hpp"
#include "core/exec/robot_link.hpp"
#include "core/robot/arm_model.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

// The command line under `timeout`: a hang is a failure with exit code 124, not a stuck test.
test::CliResult runBounded(const std::string& args) { return test::runCli(args, 60); }

class HostileInput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::tempDir() + "/hostile_input";
    fs::create_directories(dir_);
    fifo_ = dir_ + "/fifo";
    fs::remove(fifo_);
    ASSERT_EQ(::mkfifo(fifo_.c_str(), 0600), 0);
  }
  std::string dir_, fifo_;
};

TEST_F(HostileInput, AFifoGivenForAnyInputFileIsRefusedAtOnce) {
  const std::string scene = "'" + test::modelPath("scenes/figure1.scene.json") + "'";
  const std::string task = "'" + test::modelPath("tasks/figure1.task.json") + "'";
  const std::string f = "'" + fifo_ + "'";
  for (const std::string& args : {
           "info --scene " + f,
           "solve --scene " + scene + " --task " + f,
           "validate --scene " + scene + " --plan " + f,
           "execute --scene " + scene + " --plan " + f + " --approve",
           "locate --scene " + scene + " --part A --depth " + f + " --camera " + f,
           "plan --scene " + scene + " --task " + task + " --depth " + f + " --camera " + f,
           "calibrate-range --input " + f,
           "calibrate-sensor --scene " + scene + " --input " + f,
           "bench plan --suite " + f,
           "faces --mesh " + f,
       }) {
    SCOPED_TRACE(args);
    const test::CliResult r = runBounded(args);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("is not a regular file"), std::string::npos) << r.err;
  }
}

TEST_F(HostileInput, OutOntoAFifoOrADeviceIsRefusedAndLeftAsItWas) {
  const std::string scene = "'" + test::modelPath("scenes/figure1.scene.json") + "'";
  const test::CliResult r = runBounded("info --scene " + scene + " --out '" + fifo_ + "'");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("only a regular file or a new path is written"), std::string::npos) << r.err;
  struct stat st {};
  ASSERT_EQ(::stat(fifo_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the FIFO is still a FIFO";
  // A character device (read-only here: nothing is written to it whatever happens).
  const test::CliResult dev = runBounded("info --scene " + scene + " --out /dev/zero");
  EXPECT_EQ(dev.exit_code, 2) << dev.err;
  ASSERT_EQ(::stat("/dev/zero", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  // A new path and a regular file are written.
  EXPECT_EQ(runBounded("info --scene " + scene + " --out '" + dir_ + "/info.json'").exit_code, 0);
  EXPECT_EQ(runBounded("info --scene " + scene + " --out '" + dir_ + "/info.json'").exit_code, 0);
}

std::string nested(int depth) {
  std::string s = "<?xml version=\"1.0\"?>\n<robot name=\"r\">";
  for (int k = 1; k < depth; ++k) s += "<a>";
  for (int k = 1; k < depth; ++k) s += "</a>";
  return s + "</robot>\n";
}

TEST(XmlDepth, NestingBeyondTheLimitIsRefusedBeforeParsing) {
  EXPECT_NO_THROW(checkXmlDepth("x.urdf", nested(kMaxXmlDepth), kMaxXmlDepth));
  test::expectError([] { checkXmlDepth("x.urdf", nested(kMaxXmlDepth + 1), kMaxXmlDepth); },
                    "x.urdf", "line 2", "nested more than 100 deep");
  // Self-closing elements, comments, CDATA, declarations and quoted '<' or '>' do not nest.
  const std::string flat =
      "<?xml version=\"1.0\"?>\n<!DOCTYPE robot>\n<robot name=\"a<b>c\">\n"
      "<!-- <a><a><a> -->\n<![CDATA[<a><a><a>]]>\n<link name='x>y'/><link/>\n</robot>\n";
  EXPECT_NO_THROW(checkXmlDepth("flat.urdf", flat, 2));
  test::expectError([] { checkXmlDepth("two.urdf", "<r>\n<a>\n<b/></a></r>", 1); }, "two.urdf",
                    "line 2", "nested more than 1 deep");
}

TEST_F(HostileInput, ADeepUrdfOrSrdfIsRefusedNotAStackOverflow) {
  // 50,000 nested elements (350 KB): TinyXML under urdfdom would recurse as deep.
  const std::string deep = dir_ + "/deep.xml";
  std::ofstream(deep) << nested(50000);
  nlohmann::json scene;
  std::ifstream(test::modelPath("scenes/figure1.scene.json")) >> scene;
  const std::string models = test::modelPath("");
  for (auto& body : scene["bodies"]) {
    if (body["shape"].contains("mesh")) {
      body["shape"]["mesh"] =
          models + "/parts/" +
          fs::path(body["shape"]["mesh"].get<std::string>()).filename().string();
    }
  }
  nlohmann::json with_urdf = scene;
  with_urdf["robot"]["urdf"] = deep;
  std::ofstream(dir_ + "/deep_urdf.scene.json") << with_urdf.dump(2);
  const test::CliResult fk = runBounded("fk --scene '" + dir_ + "/deep_urdf.scene.json'");
  EXPECT_EQ(fk.exit_code, 2) << fk.err;
  EXPECT_NE(fk.err.find("nested more than"), std::string::npos) << fk.err;

  nlohmann::json with_srdf = scene;
  with_srdf["robot"]["urdf"] = models + "/robots/puma560/puma560.urdf";
  with_srdf["robot"]["srdf"] = deep;
  std::ofstream(dir_ + "/deep_srdf.scene.json") << with_srdf.dump(2);
  const test::CliResult collide = runBounded("collide --scene '" + dir_ + "/deep_srdf.scene.json'");
  EXPECT_EQ(collide.exit_code, 2) << collide.err;
  EXPECT_NE(collide.err.find("nested more than"), std::string::npos) << collide.err;
}

// Output to a full disk is lost: the command says so and exits 2, not 0.
TEST_F(HostileInput, AResultThatCannotBeWrittenToStandardOutputIsNotAnExitZero) {
  const std::string command = std::string("timeout 60 '") + HANDEY_CLI_PATH + "' info --scene '" +
                              test::modelPath("scenes/figure1.scene.json") + "' >/dev/full 2>'" +
                              dir_ + "/stderr' </dev/null";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream in(dir_ + "/stderr");
  std::ostringstream err;
  err << in.rdbuf();
  EXPECT_NE(err.str().find("cannot write the result to standard output"), std::string::npos)
      << err.str();
}

// A move of 1e12 s is refused by the link, not answered at once or waited for.
TEST(RobotLinkLimits, AMoveLongerThanTheLimitIsRefusedNamingTheTime) {
  const std::string line =
      R"({"id": 1, "token": "t", "cmd": "move_joints", "path": [[0,0,0,0,0,0],[0,0,0,0,0,0.1]],)"
      R"( "times": [0, 1e12]})";
  test::expectError([&] { parseLinkRequest(line); }, "robot link", "times[1]",
                    "a move lasts at most 3600 s");
}

// Within the limits, plan and solve stay under 2 GB and 60 s (README "Reliability"); beyond
// them the input is refused naming the field, before the work that would not end.
TEST_F(HostileInput, ATaskStepOfMoreRelationsThanTheLimitIsRefusedNamingTheField) {
  nlohmann::json task = nlohmann::json::parse(R"({"format": "handey-task/1", "steps": [
      {"place": "A", "on": "B", "relations": []}]})");
  for (size_t k = 0; k <= kMaxStepRelations; ++k) {
    task["steps"][0]["relations"].push_back(
        {{"type", "against"}, {"a", {{"face", 0}}}, {"b", {{"face", 0}}}});
  }
  const std::string path = dir_ + "/many_relations.task.json";
  std::ofstream(path) << task.dump();
  const test::CliResult r = runBounded(
      "solve --scene '" + test::modelPath("scenes/figure1.scene.json") + "' --task '" + path + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(
      r.err.find(path + ": steps[0].relations: has 1001 relations, more than the limit of 1000"),
      std::string::npos)
      << r.err;
  // A task made in memory meets the same limit in the solver.
  Task in_memory = loadTask(test::modelPath("tasks/figure1.task.json"));
  while (in_memory.steps[0].relations.size() <= kMaxStepRelations) {
    in_memory.steps[0].relations.push_back(in_memory.steps[0].relations.front());
  }
  const Scene scene = loadScene(test::modelPath("scenes/figure1.scene.json"));
  EXPECT_THROW(solveStep(scene, in_memory, 0), InputError);
}

TEST_F(HostileInput, BodiesWhoseMeshesHoldMoreTrianglesThanTheSceneLimitAreRefused) {
  // One mesh of 400,000 triangles (under the per-mesh limit) used by two bodies, beside the
  // cell's own meshes (80 triangles): 800,080.
  const std::string mesh = dir_ + "/plate_400k.stl";
  {
    std::ofstream out(mesh, std::ios::binary);
    const std::string header(80, '\0');
    out.write(header.data(), 80);
    const std::uint32_t n = 400000;
    out.write(reinterpret_cast<const char*>(&n), 4);
    const int side = 448;  // 2 * 448 * 448 >= 400000
    std::uint32_t written = 0;
    for (int i = 0; i < side && written < n; ++i) {
      for (int j = 0; j < side && written < n; ++j) {
        const float s = 0.2f / side, x = i * s, y = j * s;
        const float tris[2][9] = {{x, y, 0, x + s, y, 0, x + s, y + s, 0},
                                  {x, y, 0, x + s, y + s, 0, x, y + s, 0}};
        for (int t = 0; t < 2 && written < n; ++t, ++written) {
          const float normal[3] = {0, 0, 1};
          out.write(reinterpret_cast<const char*>(normal), 12);
          out.write(reinterpret_cast<const char*>(tris[t]), 36);
          out.write("\0\0", 2);
        }
      }
    }
  }
  std::ifstream figure1(test::modelPath("scenes/figure1.scene.json"));
  nlohmann::json scene = nlohmann::json::parse(figure1);
  for (auto& body : scene["bodies"]) {
    if (body["shape"].contains("mesh")) {
      body["shape"]["mesh"] = test::modelPath("scenes/" + body["shape"]["mesh"].get<std::string>());
    }
  }
  scene["robot"]["urdf"] = test::modelPath("scenes/" + scene["robot"]["urdf"].get<std::string>());
  if (scene["robot"].contains("srdf")) {
    scene["robot"]["srdf"] = test::modelPath("scenes/" + scene["robot"]["srdf"].get<std::string>());
  }
  for (const char* name : {"big_1", "big_2"}) {
    scene["bodies"].push_back({{"name", name},
                               {"role", "obstacle"},
                               {"shape", {{"mesh", mesh}}},
                               {"pose", {{"xyz", {-0.5, 0.5, 0.0}}, {"rpy", {0, 0, 0}}}}});
  }
  const std::string path = dir_ + "/heavy.scene.json";
  std::ofstream(path) << scene.dump();
  const test::CliResult r = runBounded("info --scene '" + path + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bodies[12].shape: the bodies' meshes hold 800080 triangles up to this "
                       "one, more than the limit of 750000 for a scene"),
            std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace handey
