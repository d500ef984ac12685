// The scene file "handey-scene/1": load, save, round trip, and one test per kind of bad input.

#include "core/world/scene_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "tests/support/test_support.hpp"

namespace fs = std::filesystem;

namespace handey {
namespace {

void writeText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path);
  out << text;
}

// A closed axis-aligned box as ASCII STL, outward normals, counter-clockwise facets.
void writeAsciiStlBox(const fs::path& path, const Eigen::Vector3d& size) {
  const Eigen::Vector3d h = size / 2;
  std::string text = "solid box\n";
  auto corner = [&](int i) {
    return Eigen::Vector3d((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                           (i & 4) ? h.z() : -h.z());
  };
  // Each face as 4 corner indices, counter-clockwise seen from outside.
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    const Eigen::Vector3d n =
        (corner(f[1]) - corner(f[0])).cross(corner(f[2]) - corner(f[0])).normalized();
    for (const auto& tri : {std::array<int, 3>{f[0], f[1], f[2]}, {f[0], f[2], f[3]}}) {
      text += "facet normal " + std::to_string(n.x()) + " " + std::to_string(n.y()) + " " +
              std::to_string(n.z()) + "\n outer loop\n";
      for (int v : tri) {
        const Eigen::Vector3d p = corner(v);
        text += "  vertex " + std::to_string(p.x()) + " " + std::to_string(p.y()) + " " +
                std::to_string(p.z()) + "\n";
      }
      text += " endloop\nendfacet\n";
    }
  }
  text += "endsolid box\n";
  writeText(path, text);
}

// A valid scene with box bodies only (no mesh) and a placeholder URDF beside it.
Json minimalScene() {
  return parseJsonStrict(R"({
    "format": "handey-scene/1",
    "name": "minimal",
    "robot": {"urdf": "arm.urdf", "base_pose": {"xyz": [0, 0, 0], "rpy": [0, 0, 0]},
              "tool_link": "tool0", "home": [0, -1.57, 1.57, 0, 0, 0]},
    "gripper": {"mount_pose": {"xyz": [0, 0, 0], "rpy": [0, 0, 0]}, "opening": [0, 0.08],
                "finger": {"size": [0.02, 0.01, 0.05]}, "cross_piece": {"size": [0.03, 0.12, 0.02]},
                "force_sensor": {"size": [0.06, 0.06, 0.03]}},
    "range_finder": {"pose": {"xyz": [0, 0, 2], "rpy": [3.141592653589793, 0, 0]},
                     "width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5,
                     "min_range": 0.3, "max_range": 3.0, "noise_sigma": 0.001},
    "v_area": {"min": [0.2, -0.3, 0.0], "max": [0.6, 0.3, 0.4]},
    "regrasp_area": {"min": [-0.6, 0.2, 0.0], "max": [-0.2, 0.6, 0.3]},
    "bodies": [
      {"name": "table", "role": "obstacle", "shape": {"box": [1.2, 0.8, 0.05]},
       "pose": {"xyz": [0.4, 0, -0.025], "rpy": [0, 0, 0]}},
      {"name": "block", "role": "part", "shape": {"box": [0.05, 0.05, 0.05]},
       "pose": {"xyz": [0.4, 0, 0.025], "quat_xyzw": [0, 0, 0, 1]}},
      {"name": "cup", "role": "clutter", "shape": {"box": [0.08, 0.08, 0.1]},
       "pose": {"xyz": [0.6, 0.2, 0.05], "rpy": [0, 0, 0]}, "color": [0.9, 0.1, 0.1]}
    ]
  })",
                         "minimal");
}

// Writes `scene` (plus arm.urdf) into a fresh folder; returns the scene file's path.
std::string writeScene(const Json& scene, const std::string& text_override = "") {
  const fs::path dir = test::tempDir();
  writeText(dir / "arm.urdf", "<robot name=\"arm\"/>\n");
  const fs::path path = dir / "cell.scene.json";
  writeText(path, text_override.empty() ? formatJson(scene) : text_override);
  return path.string();
}

// Loads the file and expects an InputError naming it, the field, and `text`.
void expectLoadError(const std::string& path, const std::string& field, const std::string& text) {
  try {
    loadScene(path);
    ADD_FAILURE() << "loaded without error; expected '" << text << "' at " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path) << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(text), std::string::npos)
        << "message '" << what << "' lacks '" << text << "'";
  }
}

TEST(SceneFile, LoadsTheMinimalScene) {
  const std::string path = writeScene(minimalScene());
  const Scene s = loadScene(path);
  EXPECT_EQ(s.name, "minimal");
  EXPECT_EQ(s.robot.urdf, "arm.urdf");
  EXPECT_EQ(s.robot.urdf_resolved, (fs::path(path).parent_path() / "arm.urdf").string());
  EXPECT_EQ(s.robot.home.size(), 6u);
  EXPECT_DOUBLE_EQ(s.gripper.grip_depth, 0.025) << "default: half the finger length";
  EXPECT_EQ(s.range_finder.width, 64);
  ASSERT_EQ(s.bodies().size(), 3u);
  EXPECT_EQ(s.body("block").role, BodyRole::Part);
  EXPECT_EQ(s.body("cup").role, BodyRole::Clutter);
  ASSERT_TRUE(s.body("cup").color.has_value());
  EXPECT_FALSE(s.body("table").color.has_value());
  ASSERT_TRUE(s.body("table").geometry);
  EXPECT_NEAR(s.body("table").geometry->volume(), 1.2 * 0.8 * 0.05, 1e-12);
  EXPECT_TRUE(s.range_finder.pose.linear().col(2).isApprox(-Eigen::Vector3d::UnitZ(), 1e-12))
      << "camera looks down";
  EXPECT_FALSE(s.held().has_value());
  EXPECT_TRUE(s.state.q.empty());
}

TEST(SceneFile, RoundTripInAnotherFolderRewritesPaths) {
  // Source layout: cell/scene.json, cell/meshes/block.stl, robots/arm/arm.urdf (a package).
  const fs::path root = test::tempDir();
  writeAsciiStlBox(root / "cell" / "meshes" / "block.stl", Eigen::Vector3d(0.04, 0.06, 0.08));
  writeText(root / "robots" / "arm" / "arm.urdf", "<robot name=\"arm\"/>\n");
  writeText(root / "robots" / "arm" / "arm.srdf", "<robot name=\"arm\"/>\n");
  Json j = minimalScene();
  j["robot"]["packages"] = {{"arm", "../robots/arm"}};
  j["robot"]["urdf"] = "package://arm/arm.urdf";
  j["robot"]["srdf"] = "../robots/arm/arm.srdf";
  j["robot"]["base_pose"] =
      parseJsonStrict(R"({"xyz": [0.1, 0.2, 0.3], "rpy": [0.1, 0.2, 0.3]})", "x");
  j["gripper"]["grip_depth"] = 0.02;
  j["bodies"].push_back(parseJsonStrict(R"({"name": "gear", "role": "part",
      "shape": {"mesh": "meshes/block.stl", "scale": 2},
      "pose": {"xyz": [0.3, -0.1, 0.04], "rpy": [0.1, -0.2, 2.5]}})",
                                        "x"));
  j["frames"] = parseJsonStrict(R"([
      {"name": "bin", "pose": {"xyz": [-0.5, 0.5, 0], "rpy": [0, 0, 1]}},
      {"name": "gear_top", "parent": "gear", "pose": {"xyz": [0, 0, 0.04], "rpy": [0, 0, 0]}}])",
                                "x");
  j["state"] = parseJsonStrict(R"({"q": [0.1, -1.2, 1.3, 0.4, 0.5, 0.6], "gripper_opening": 0.05,
      "held": {"part": "block",
               "pose_in_tool": {"xyz": [0, 0, 0.1], "rpy": [3.141592653589793, 0, 0]}}})",
                               "x");
  const fs::path source = root / "cell" / "cell.scene.json";
  writeText(source, formatJson(j));

  const Scene first = loadScene(source.string());
  ASSERT_EQ(first.bodies().size(), 4u);
  const Body& gear = first.body("gear");
  EXPECT_EQ(gear.shape.mesh, "meshes/block.stl");
  EXPECT_EQ(gear.shape.mesh_resolved, (root / "cell" / "meshes" / "block.stl").string());
  ASSERT_TRUE(gear.geometry);
  EXPECT_NEAR(gear.geometry->volume(), 0.08 * 0.12 * 0.16, 1e-9) << "scale 2 applied";
  EXPECT_EQ(first.robot.packages.at("arm"), (root / "robots" / "arm").string());
  EXPECT_EQ(first.robot.urdf_resolved, (root / "robots" / "arm" / "arm.urdf").string());
  ASSERT_EQ(first.held(), std::optional<std::string>("block"));
  EXPECT_TRUE((first.toolPose() * first.heldInTool())
                  .matrix()
                  .isApprox(first.body("block").pose.matrix(), 1e-12));

  // Saved two levels deeper in another branch: every relative path must be rewritten.
  const fs::path target = root / "elsewhere" / "deep" / "copy.scene.json";
  fs::create_directories(target.parent_path());
  saveScene(first, target.string());
  for (const auto& entry : fs::directory_iterator(target.parent_path())) {
    EXPECT_EQ(entry.path().filename(), "copy.scene.json") << "temporary file left behind";
  }
  const Json written = readJsonFile(target.string());
  EXPECT_EQ(written["bodies"][3]["shape"]["mesh"], "../../cell/meshes/block.stl");
  EXPECT_EQ(written["robot"]["packages"]["arm"], "../../robots/arm");
  EXPECT_EQ(written["robot"]["urdf"], "package://arm/arm.urdf");
  EXPECT_EQ(written["robot"]["srdf"], "../../robots/arm/arm.srdf");

  const Scene second = loadScene(target.string());
  std::string why;
  EXPECT_TRUE(approxEqual(first, second, 1e-12, &why)) << why;
  // Saving again gives the same text: the writer is deterministic and loses nothing.
  EXPECT_EQ(sceneToJson(second, target.parent_path().string()),
            sceneToJson(first, target.parent_path().string()));

  // The comparison is not vacuous: a small change is noticed.
  Scene third = second;
  third.setPose("gear", first.body("gear").pose * Eigen::Translation3d(0, 0, 1e-6));
  EXPECT_FALSE(approxEqual(first, third, 1e-12, &why));
}

TEST(SceneFile, MalformedJsonNamesTheLine) {
  const std::string text = formatJson(minimalScene());
  // Drop the comma after the "name" member (line 3).
  std::string broken = text;
  const auto at = broken.find("\"minimal\",");
  ASSERT_NE(at, std::string::npos);
  broken.erase(at + 9, 1);
  const std::string path = writeScene(Json(), broken);
  expectLoadError(path, "name", "malformed JSON at line 4");
}

TEST(SceneFile, UnknownKeyAtTopLevel) {
  Json j = minimalScene();
  j["bodys"] = Json::array();
  expectLoadError(writeScene(j), "bodys", "unknown key 'bodys' (allowed: format, name, robot");
}

TEST(SceneFile, UnknownKeyNested) {
  Json j = minimalScene();
  j["bodies"][2]["colour"] = j["bodies"][2]["color"];
  expectLoadError(writeScene(j), "bodies[2].colour",
                  "unknown key 'colour' (allowed: name, role, shape, pose, color)");
  Json k = minimalScene();
  k["gripper"]["finger"]["length"] = 0.05;
  expectLoadError(writeScene(k), "gripper.finger.length", "unknown key 'length'");
}

TEST(SceneFile, MissingMeshFile) {
  Json j = minimalScene();
  j["bodies"][1]["shape"] = {{"mesh", "meshes/nothere.stl"}};
  const std::string path = writeScene(j);
  expectLoadError(path, "bodies[1].shape.mesh", "mesh file not found");
  expectLoadError(path, "bodies[1].shape.mesh", "meshes/nothere.stl");
}

TEST(SceneFile, UnreadableMeshFile) {
  Json j = minimalScene();
  j["bodies"][1]["shape"] = {{"mesh", "junk.stl"}};
  const std::string path = writeScene(j);
  writeText(fs::path(path).parent_path() / "junk.stl", "this is not a mesh\n");
  expectLoadError(path, "bodies[1].shape.mesh", "cannot load mesh");
}

TEST(SceneFile, InfiniteNumberInAPose) {
  Json j = minimalScene();
  std::string text = formatJson(j);
  const std::string block_xyz = "[0.4, 0, 0.025]";
  const auto at = text.find(block_xyz);
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, block_xyz.size(), "[0.4, 1e999, 0.025]");
  expectLoadError(writeScene(Json(), text), "bodies[1].pose.xyz[1]", "1e999");
}

TEST(SceneFile, NanStringInAPose) {
  Json j = minimalScene();
  j["bodies"][0]["pose"]["rpy"][2] = "NaN";
  expectLoadError(writeScene(j), "bodies[0].pose.rpy[2]", "expected a number, got string \"NaN\"");
}

TEST(SceneFile, DuplicateBodyName) {
  Json j = minimalScene();
  j["bodies"][2]["name"] = "table";
  expectLoadError(writeScene(j), "bodies[2].name", "duplicate body name 'table' (also bodies[0])");
}

TEST(SceneFile, UnknownRole) {
  Json j = minimalScene();
  j["bodies"][1]["role"] = "fixture";
  expectLoadError(writeScene(j), "bodies[1].role",
                  "unknown role \"fixture\" (allowed: obstacle, part, clutter)");
}

TEST(SceneFile, WrongFormatString) {
  Json j = minimalScene();
  j["format"] = "handey-scene/2";
  expectLoadError(writeScene(j), "format", "unsupported format \"handey-scene/2\"");
  Json k = minimalScene();
  k.erase("format");
  expectLoadError(writeScene(k), "format", "missing required key 'format'");
}

TEST(SceneFile, WrongArrayLength) {
  Json j = minimalScene();
  j["robot"]["home"] = {0, 0, 0, 0, 0};
  expectLoadError(writeScene(j), "robot.home", "expected an array of 6 numbers, got 5");
  Json k = minimalScene();
  k["v_area"]["min"] = {0, 0};
  expectLoadError(writeScene(k), "v_area.min", "3 numbers, got 2");
  Json m = minimalScene();
  m["state"] = {{"q", {0, 0, 0, 0, 0, 0, 0}}};
  expectLoadError(writeScene(m), "state.q", "6 numbers, got 7");
}

TEST(SceneFile, MissingRequiredKey) {
  Json j = minimalScene();
  j["bodies"][0].erase("pose");
  expectLoadError(writeScene(j), "bodies[0].pose", "missing required key 'pose'");
  Json k = minimalScene();
  k.erase("range_finder");
  expectLoadError(writeScene(k), "range_finder", "missing required key");
}

TEST(SceneFile, ValueChecks) {
  struct Case {
    std::function<void(Json&)> edit;
    std::string field;
    std::string text;
  };
  const std::vector<Case> cases = {
      {[](Json& j) { j["v_area"]["min"][2] = 1.0; }, "v_area", "exceeds max"},
      {[](Json& j) {
         j["gripper"]["opening"] = {0.05, 0.02};
       },
       "gripper.opening", "0 <= min <= max"},
      {[](Json& j) {
         j["gripper"]["opening"] = {0, 0};
       },
       "gripper.opening", "max > 0"},
      {[](Json& j) { j["gripper"]["finger"]["size"][1] = 0; }, "gripper.finger.size[1]",
       "must be > 0"},
      {[](Json& j) { j["gripper"]["grip_depth"] = 0.2; }, "gripper.grip_depth",
       "exceeds the finger length"},
      {[](Json& j) { j["range_finder"]["width"] = 0; }, "range_finder.width", "must be > 0"},
      {[](Json& j) { j["range_finder"]["height"] = 48.5; }, "range_finder.height",
       "expected an integer"},
      {[](Json& j) { j["range_finder"]["max_range"] = 0.2; }, "range_finder.max_range",
       "must exceed min_range"},
      {[](Json& j) { j["range_finder"]["min_range"] = 0; }, "range_finder.min_range",
       "must be > 0"},
      {[](Json& j) { j["range_finder"]["noise_sigma"] = -0.1; }, "range_finder.noise_sigma",
       "must be >= 0"},
      {[](Json& j) { j["bodies"][0]["shape"]["box"][0] = -1; }, "bodies[0].shape.box[0]",
       "must be > 0"},
      {[](Json& j) { j["bodies"][0]["shape"]["mesh"] = "a.stl"; }, "bodies[0].shape",
       "exactly one of 'mesh'"},
      {[](Json& j) { j["bodies"][0]["shape"]["scale"] = 2; }, "bodies[0].shape.scale",
       "applies to a mesh"},
      {[](Json& j) {
         j["bodies"][2]["color"] = {1.5, 0, 0};
       },
       "bodies[2].color", "[0, 1]"},
      {[](Json& j) {
         j["bodies"][1]["pose"]["quat_xyzw"] = {0, 0, 0, 0};
       },
       "bodies[1].pose.quat_xyzw", "zero length"},
      {[](Json& j) { j["bodies"][1]["name"] = ""; }, "bodies[1].name", "must not be empty"},
      {[](Json& j) { j["robot"]["urdf"] = "missing.urdf"; }, "robot.urdf", "URDF file not found"},
      {[](Json& j) { j["robot"]["urdf"] = "package://ghost/arm.urdf"; }, "robot.urdf",
       "unknown package 'ghost'"},
      {[](Json& j) {
         j["robot"]["packages"] = {{"arm", "no/such/folder"}};
       },
       "robot.packages.arm", "package folder not found"},
      {[](Json& j) {
         j["state"] = {
             {"held",
              {{"part", "table"}, {"pose_in_tool", {{"xyz", {0, 0, 0}}, {"rpy", {0, 0, 0}}}}}}};
       },
       "state.held.part", "only a part can be held"},
      {[](Json& j) {
         j["state"] = {
             {"held",
              {{"part", "ghost"}, {"pose_in_tool", {{"xyz", {0, 0, 0}}, {"rpy", {0, 0, 0}}}}}}};
       },
       "state.held.part", "unknown body 'ghost'"},
      {[](Json& j) {
         j["state"] = {{"gripper_opening", 0.5}};
       },
       "state.gripper_opening", "outside the gripper's range"},
      {[](Json& j) {
         j["frames"] = {{{"name", "f"},
                         {"parent", "ghost"},
                         {"pose", {{"xyz", {0, 0, 0}}, {"rpy", {0, 0, 0}}}}}};
       },
       "frames[0].parent", "unknown parent 'ghost'"},
      {[](Json& j) {
         j["frames"] = {{{"name", "table"}, {"pose", {{"xyz", {0, 0, 0}}, {"rpy", {0, 0, 0}}}}}};
       },
       "frames[0].name", "already the name"},
      {[](Json& j) { j["bodies"] = Json::object(); }, "bodies", "expected an array"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.field);
    Json j = minimalScene();
    c.edit(j);
    expectLoadError(writeScene(j), c.field, c.text);
  }
}

TEST(SceneFile, FileThatDoesNotExist) {
  const std::string path = test::tempDir() + "/absent.scene.json";
  try {
    loadScene(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
  }
}

TEST(SceneFile, SaveRejectsNonFiniteWithoutTouchingTheFile) {
  const std::string path = writeScene(minimalScene());
  Scene s = loadScene(path);
  const std::string before = readFile(path);
  s.range_finder.fx = std::nan("");
  EXPECT_THROW(saveScene(s, path), InputError);
  EXPECT_EQ(readFile(path), before);
}

TEST(SceneFile, BundledFigure1Workcell) {
  const std::string path = test::modelPath("scenes/figure1.scene.json");
  if (!fs::exists(path)) GTEST_SKIP() << path << " is not written yet";
  const Scene s = loadScene(path);
  std::set<BodyRole> roles;
  for (const Body& b : s.bodies()) {
    roles.insert(b.role);
    EXPECT_TRUE(b.geometry) << b.name;
  }
  EXPECT_EQ(roles.count(BodyRole::Obstacle), 1u) << "figure 1 has obstacles";
  EXPECT_EQ(roles.count(BodyRole::Part), 1u) << "figure 1 has parts";
  EXPECT_EQ(roles.count(BodyRole::Clutter), 1u) << "figure 1 has clutter";
  EXPECT_TRUE(fs::exists(s.robot.urdf_resolved));
  // The bundled scene survives a save/load round trip in another folder.
  const std::string copy = test::tempDir() + "/figure1.scene.json";
  saveScene(s, copy);
  std::string why;
  EXPECT_TRUE(approxEqual(s, loadScene(copy), 1e-12, &why)) << why;
}

}  // namespace
}  // namespace handey
