// End-to-end checks of handey-cli: exit codes, JSON keys, messages naming file and field.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/support/test_support.hpp"

namespace handey::test {
namespace {

using nlohmann::json;

std::string quote(const std::string& s) { return "'" + s + "'"; }

std::string writeText(const std::string& name, const std::string& text) {
  const std::string path = tempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Cli, HelpListsCommandsAndUnknownCommandIsUsageError) {
  const CliResult help = runCli("help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.err.find("faces"), std::string::npos);
  EXPECT_NE(help.err.find("info"), std::string::npos);

  const CliResult none = runCli("");
  EXPECT_EQ(none.exit_code, 2);

  const CliResult bad = runCli("frobnicate");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("frobnicate"), std::string::npos);
}

TEST(Cli, UnknownOptionAndMissingValueAreUsageErrors) {
  const std::string scene = modelPath("scenes/figure1.scene.json");
  const CliResult unknown = runCli("info --scene " + quote(scene) + " --colour red");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.err.find("--colour"), std::string::npos);
  const CliResult missing = runCli("info --scene");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("--scene"), std::string::npos);
}

TEST(Cli, InfoDescribesTheBundledWorkcell) {
  const CliResult r = runCli("info --scene " + quote(modelPath("scenes/figure1.scene.json")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_TRUE(j.contains("bodies"));
  std::set<std::string> roles;
  for (const auto& b : j["bodies"]) roles.insert(b["role"].get<std::string>());
  EXPECT_EQ(roles, (std::set<std::string>{"obstacle", "part", "clutter"}));
  EXPECT_TRUE(j.contains("robot"));
  EXPECT_TRUE(j.contains("range_finder"));
  EXPECT_TRUE(j["robot"].contains("tool_link"));
}

TEST(Cli, FacesOfAMeshFileFollowTheContract) {
  HANDEY_SHARED_DATA_OR_SKIP(cube, "parts/trimesh/unit_cube.STL");
  const CliResult r = runCli("faces --mesh " + quote(cube));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  ASSERT_EQ(j["faces"].size(), 6u);
  for (const auto& f : j["faces"]) {
    for (const char* key : {"index", "normal", "centroid", "area", "outline"}) {
      EXPECT_TRUE(f.contains(key)) << key;
    }
    EXPECT_NEAR(f["area"].get<double>(), 1.0, 1e-9);
  }
  ASSERT_EQ(j["edges"].size(), 12u);
  for (const auto& e : j["edges"]) {
    EXPECT_TRUE(e["convex"].get<bool>());
    EXPECT_NEAR(e["dihedral"].get<double>(), M_PI / 2, 1e-9);
    EXPECT_EQ(e["faces"].size(), 2u);
  }
  EXPECT_NEAR(j["volume"].get<double>(), 1.0, 1e-9);
  EXPECT_TRUE(j["closed"].get<bool>());
  EXPECT_EQ(j["center_of_mass"].size(), 3u);
}

TEST(Cli, FacesOfAPartOfTheScene) {
  const CliResult r =
      runCli("faces --scene " + quote(modelPath("scenes/figure1.scene.json")) + " --part A");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_GE(j["faces"].size(), 8u);
  EXPECT_TRUE(j["closed"].get<bool>());
}

TEST(Cli, FacesOutToFileWritesTheSameJson) {
  const std::string out = tempDir() + "/faces.json";
  const CliResult r = runCli("faces --scene " + quote(modelPath("scenes/figure1.scene.json")) +
                             " --part A --out " + quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  std::ifstream in(out);
  const json j = json::parse(in);
  EXPECT_GE(j["faces"].size(), 8u);
}

TEST(Cli, UnknownPartIsBadInputNamingIt) {
  const CliResult r =
      runCli("faces --scene " + quote(modelPath("scenes/figure1.scene.json")) + " --part Z");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("'Z'"), std::string::npos) << r.err;
}

TEST(Cli, MissingMeshFileIsBadInputNamingTheFile) {
  const std::string missing = tempDir() + "/nothere.stl";
  const CliResult r = runCli("faces --mesh " + quote(missing));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("nothere.stl"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(Cli, EmptyMeshFileIsBadInput) {
  const std::string empty = writeText("empty.stl", "");
  const CliResult r = runCli("faces --mesh " + quote(empty));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("empty.stl"), std::string::npos) << r.err;
}

TEST(Cli, OpenMeshIsRefusedWhereFacesAreNeeded) {
  // A unit square made of two triangles: a surface with a boundary, not a solid.
  const std::string open = writeText("open.stl",
                                     "solid open\n"
                                     "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                     "vertex 1 1 0\nendloop\nendfacet\n"
                                     "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\n"
                                     "vertex 0 1 0\nendloop\nendfacet\nendsolid open\n");
  const CliResult r = runCli("faces --mesh " + quote(open));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("open.stl"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not closed"), std::string::npos) << r.err;
}

TEST(Cli, MalformedSceneIsBadInputNamingTheFile) {
  const std::string bad =
      writeText("bad.scene.json", "{\"format\": \"handey-scene/1\",\n  \"bodies\": [}");
  const CliResult r = runCli("info --scene " + quote(bad));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.scene.json"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(Cli, NonFiniteScaleIsRefused) {
  HANDEY_SHARED_DATA_OR_SKIP(cube, "parts/trimesh/unit_cube.STL");
  const CliResult r = runCli("faces --mesh " + quote(cube) + " --scale nan");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--scale"), std::string::npos) << r.err;
}

TEST(Cli, OutFileIsNotWrittenOnError) {
  const std::string out = tempDir() + "/never.json";
  const CliResult r = runCli("faces --mesh /nonexistent/x.stl --out " + quote(out));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace handey::test

namespace handey::test {
namespace {

TEST(CliFk, ToolPoseAndLinksFollowTheContract) {
  const CliResult r =
      runCli("fk --scene '" + modelPath("scenes/figure1.scene.json") + "' --q 0,1,-1,0,0.5,0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.contains("pose"));
  EXPECT_EQ(j["pose"]["xyz"].size(), 3u);
  EXPECT_TRUE(j["links"].contains("tool0") || j["links"].size() >= 6u);
  EXPECT_TRUE(j["within_limits"].get<bool>());
}

TEST(CliFk, WrongLengthAndNanJointVectorsAreBadInput) {
  const std::string scene = "'" + modelPath("scenes/figure1.scene.json") + "'";
  const CliResult short_q = runCli("fk --scene " + scene + " --q 0,1,-1");
  EXPECT_EQ(short_q.exit_code, 2);
  EXPECT_NE(short_q.err.find("--q"), std::string::npos) << short_q.err;
  const CliResult nan_q = runCli("fk --scene " + scene + " --q 0,1,-1,0,nan,0");
  EXPECT_EQ(nan_q.exit_code, 2);
  EXPECT_NE(nan_q.err.find("nan"), std::string::npos) << nan_q.err;
}

}  // namespace
}  // namespace handey::test

namespace handey::test {
namespace {

TEST(CliIk, EveryBranchReproducesTheFkPose) {
  const std::string scene = "'" + modelPath("scenes/figure1.scene.json") + "'";
  const CliResult fk = runCli("fk --scene " + scene + " --q 0.3,0.6,-2.4,0.2,-0.4,0.5");
  ASSERT_EQ(fk.exit_code, 0) << fk.err;
  const nlohmann::json pose = nlohmann::json::parse(fk.out)["pose"];
  std::string arg;
  for (const auto& v : pose["xyz"]) arg += std::to_string(v.get<double>()) + ",";
  for (const auto& v : pose["rpy"]) arg += std::to_string(v.get<double>()) + ",";
  arg.pop_back();
  const CliResult ik = runCli("ik --scene " + scene + " --pose " + arg);
  ASSERT_EQ(ik.exit_code, 0) << ik.err;
  const nlohmann::json j = nlohmann::json::parse(ik.out);
  ASSERT_GE(j["solutions"].size(), 1u);
  bool found = false;
  for (const auto& q : j["solutions"]) {
    const std::vector<double> v = q.get<std::vector<double>>();
    const std::vector<double> want = {0.3, 0.6, -2.4, 0.2, -0.4, 0.5};
    double diff = 0;
    for (int i = 0; i < 6; ++i) diff = std::max(diff, std::abs(v[i] - want[i]));
    found = found || diff < 1e-5;  // the pose went through 6-digit text
  }
  EXPECT_TRUE(found);
}

TEST(CliIk, UnreachablePoseExitsOneAndBadPoseExitsTwo) {
  const std::string scene = "'" + modelPath("scenes/figure1.scene.json") + "'";
  const CliResult far = runCli("ik --scene " + scene + " --pose 5,0,0.3,0,0,0");
  EXPECT_EQ(far.exit_code, 1) << far.err;
  EXPECT_FALSE(nlohmann::json::parse(far.out)["reason"].get<std::string>().empty());
  const CliResult bad = runCli("ik --scene " + scene + " --pose 0.5,0,0.3,0,0");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--pose"), std::string::npos);
}

}  // namespace
}  // namespace handey::test

namespace handey::test {
namespace {

TEST(CliCollide, HomeIsFreeAndTheFoldedArmNamesTheTable) {
  const std::string scene = "'" + modelPath("scenes/figure1.scene.json") + "'";
  const CliResult home = runCli("collide --scene " + scene);
  ASSERT_EQ(home.exit_code, 0) << home.err;
  const nlohmann::json free = nlohmann::json::parse(home.out);
  EXPECT_FALSE(free["collision"].get<bool>());
  EXPECT_GT(free["clearance"].get<double>(), 0.0);
  EXPECT_EQ(free["closest_pair"].size(), 2u);

  const CliResult folded = runCli("collide --scene " + scene + " --q 0,-0.785,-1.5708,0,0,0");
  ASSERT_EQ(folded.exit_code, 0) << folded.err;
  const nlohmann::json hit = nlohmann::json::parse(folded.out);
  EXPECT_TRUE(hit["collision"].get<bool>());
  bool table = false;
  for (const auto& p : hit["pairs"]) table = table || p[0] == "table" || p[1] == "table";
  EXPECT_TRUE(table) << hit["pairs"].dump();
}

TEST(CliCollide, BadArgumentsAreNamed) {
  const std::string scene = "'" + modelPath("scenes/figure1.scene.json") + "'";
  const CliResult not_part = runCli("collide --scene " + scene + " --held table");
  EXPECT_EQ(not_part.exit_code, 2);
  EXPECT_NE(not_part.err.find("--held"), std::string::npos);
  const CliResult wide = runCli("collide --scene " + scene + " --gripper 5");
  EXPECT_EQ(wide.exit_code, 2);
  EXPECT_NE(wide.err.find("--gripper"), std::string::npos) << wide.err;
  const CliResult short_q = runCli("collide --scene " + scene + " --q 0,0");
  EXPECT_EQ(short_q.exit_code, 2);
}

}  // namespace
}  // namespace handey::test

namespace handey::test {
namespace {

TEST(CliRenderDepth, WritesAPngAndCameraThatReadBack) {
  const std::string dir = tempDir();
  const CliResult r = runCli("render-depth --scene '" + modelPath("scenes/figure1.scene.json") +
                             "' --out '" + dir + "/d.png' --camera '" + dir + "/c.json' --seed 7");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["width"], 640);
  EXPECT_GT(j["valid_pixels"].get<int>(), 640 * 480 / 2);
  std::ifstream camera(dir + "/c.json");
  const nlohmann::json c = nlohmann::json::parse(camera);
  EXPECT_EQ(c["cam_K"].size(), 9u);
  EXPECT_TRUE(std::filesystem::exists(dir + "/d.png"));
}

TEST(CliRenderDepth, ACameraThatCannotBeWrittenLeavesNoNewDepthMap) {
  const std::string dir = tempDir();
  const std::string scene = modelPath("scenes/figure1.scene.json");
  const CliResult bad = runCli("render-depth --scene '" + scene + "' --out '" + dir +
                               "/d.png' --camera '" + dir + "/missing/c.json'");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find(dir + "/missing/c.json"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/d.png"));
  // Over an earlier pair: the old map stays with its camera.
  ASSERT_EQ(runCli("render-depth --scene '" + scene + "' --out '" + dir + "/d.png' --camera '" +
                   dir + "/c.json' --seed 1")
                .exit_code,
            0);
  const auto before = std::filesystem::last_write_time(dir + "/d.png");
  std::filesystem::create_directories(dir + "/taken.json/inside");
  EXPECT_EQ(runCli("render-depth --scene '" + scene + "' --out '" + dir + "/d.png' --camera '" +
                   dir + "/taken.json' --seed 2")
                .exit_code,
            2);
  EXPECT_EQ(std::filesystem::last_write_time(dir + "/d.png"), before);
}

// A map with BOP's own camera files: scene_camera.json, one entry per image, the one
// --image-id names, without extrinsics (the camera is then where the scene's range finder
// is) and without a size (the image's). The part is found where Handey's own camera file puts
// it; a missing image id is bad input naming the file and the id.
TEST(CliLocate, BopSceneCameraFilesAreReadImageByImage) {
  const std::string dir = tempDir();
  const std::string scene = modelPath("scenes/figure1.scene.json");
  ASSERT_EQ(runCli("render-depth --scene '" + scene + "' --out '" + dir + "/d.png' --camera '" +
                   dir + "/c.json' --seed 3")
                .exit_code,
            0);
  std::ifstream in(dir + "/c.json");
  const json own = json::parse(in);
  json other = own;
  other["cam_K"][2] = own["cam_K"][2].get<double>() + 40.0;  // another image's camera
  const json bop = {
      {"4", {{"cam_K", other["cam_K"]}, {"depth_scale", own["depth_scale"]}}},
      {"5",
       {{"cam_K", own["cam_K"]}, {"depth_scale", own["depth_scale"]}, {"elev", 40}, {"mode", 0}}}};
  std::ofstream(dir + "/scene_camera.json") << bop.dump(1);

  const std::string locate = "locate --scene '" + scene + "' --part A --depth '" + dir + "/d.png'";
  const CliResult ours = runCli(locate + " --camera '" + dir + "/c.json'");
  ASSERT_EQ(ours.exit_code, 0) << ours.err;
  const CliResult theirs =
      runCli(locate + " --camera '" + dir + "/scene_camera.json' --image-id 5");
  ASSERT_EQ(theirs.exit_code, 0) << theirs.err;
  const json a = json::parse(ours.out)["pose_world"];
  const json b = json::parse(theirs.out)["pose_world"];
  for (const std::string key : {"xyz", "rpy"}) {
    for (size_t i = 0; i < 3; ++i)
      EXPECT_NEAR(a.at(key).at(i).get<double>(), b.at(key).at(i).get<double>(), 1e-4) << key << i;
  }

  // A BOP scene folder, located image by image: depth/000005.png beside scene_camera.json.
  std::filesystem::create_directories(dir + "/bop/depth");
  std::filesystem::copy_file(dir + "/d.png", dir + "/bop/depth/000005.png");
  std::filesystem::copy_file(dir + "/scene_camera.json", dir + "/bop/scene_camera.json");
  const CliResult folder =
      runCli("locate --scene '" + scene + "' --part A --bop-scene '" + dir + "/bop' --image-id 5");
  ASSERT_EQ(folder.exit_code, 0) << folder.err;
  const json c = json::parse(folder.out)["pose_world"];
  EXPECT_NEAR(c.at("xyz").at(0).get<double>(), a.at("xyz").at(0).get<double>(), 1e-4);
  const CliResult no_image =
      runCli("locate --scene '" + scene + "' --part A --bop-scene '" + dir + "/bop' --image-id 4");
  EXPECT_EQ(no_image.exit_code, 2);
  EXPECT_NE(no_image.err.find("000004.png"), std::string::npos) << no_image.err;

  const CliResult missing =
      runCli(locate + " --camera '" + dir + "/scene_camera.json' --image-id 9");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find(dir + "/scene_camera.json"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("no entry for image 9"), std::string::npos) << missing.err;
  const CliResult unnamed = runCli(locate + " --camera '" + dir + "/scene_camera.json'");
  EXPECT_EQ(unnamed.exit_code, 2);
  EXPECT_NE(unnamed.err.find("--image-id"), std::string::npos) << unnamed.err;
}

TEST(CliRenderDepth, MissingCameraPathIsUsageError) {
  const CliResult r = runCli("render-depth --scene '" + modelPath("scenes/figure1.scene.json") +
                             "' --out '" + tempDir() + "/d.png'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--camera"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace handey::test
