// The MotionBenchMaker import and the motion benchmark runner on small handmade problems (a
// box-link arm named like the UR5, MoveIt YAML written here): bad input names the file and
// the field; the runner counts successes, invalid paths and late answers; the archive is
// extracted once into the cache; the Figure-1 workcell queries are free and seeded.

#include "bench/mbm_import.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "bench/motion_bench.hpp"
#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "core/robot/ik.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

void writeText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path);
  out << text;
}

std::string joint(const std::string& name, const std::string& parent, const std::string& child,
                  const std::string& xyz, const std::string& axis) {
  return "  <joint name=\"" + name + "\" type=\"revolute\"><parent link=\"" + parent +
         "\"/><child link=\"" + child + "\"/><origin xyz=\"" + xyz + "\"/><axis xyz=\"" + axis +
         "\"/><limit lower=\"-3.14159265\" upper=\"3.14159265\" effort=\"1\" velocity=\"1\"/>"
         "</joint>\n";
}

std::string link(const std::string& name, const std::string& xyz, const std::string& size) {
  return "  <link name=\"" + name + "\"><collision><origin xyz=\"" + xyz +
         "\"/><geometry><box size=\"" + size + "\"/></geometry></collision></link>\n";
}

// An arm with the UR5's joint names and box links: at q = 0 it reaches along +x at z = 0.2,
// about 0.8 m out.
std::string miniUrdf() {
  return "<robot name=\"mini\">\n  <link name=\"offset_link\"/>\n"
         "  <joint name=\"offset_joint\" type=\"fixed\"><parent link=\"offset_link\"/>"
         "<child link=\"base_link\"/><origin xyz=\"0 0 0\"/></joint>\n" +
         link("base_link", "0 0 0.05", "0.1 0.1 0.1") +
         joint("shoulder_pan_joint", "base_link", "shoulder_link", "0 0 0.1", "0 0 1") +
         link("shoulder_link", "0 0 0.05", "0.06 0.06 0.1") +
         joint("shoulder_lift_joint", "shoulder_link", "upper_arm_link", "0 0 0.1", "0 1 0") +
         link("upper_arm_link", "0.2 0 0", "0.4 0.05 0.05") +
         joint("elbow_joint", "upper_arm_link", "forearm_link", "0.4 0 0", "0 1 0") +
         link("forearm_link", "0.15 0 0", "0.3 0.04 0.04") +
         joint("wrist_1_joint", "forearm_link", "wrist_1_link", "0.33 0 0", "0 1 0") +
         link("wrist_1_link", "0 0 0", "0.02 0.02 0.02") +
         joint("wrist_2_joint", "wrist_1_link", "wrist_2_link", "0.04 0 0", "0 0 1") +
         link("wrist_2_link", "0 0 0", "0.02 0.02 0.02") +
         joint("wrist_3_joint", "wrist_2_link", "wrist_3_link", "0.04 0 0", "1 0 0") +
         link("wrist_3_link", "0 0 0", "0.02 0.02 0.02") +
         "  <link name=\"tool0\"/>\n  <joint name=\"tool_fixed\" type=\"fixed\"><parent "
         "link=\"wrist_3_link\"/><child link=\"tool0\"/><origin xyz=\"0.02 0 0\"/></joint>\n"
         "</robot>\n";
}

const char* kAcm = R"(allowed_collision_matrix:
  entry_names: [base_link, shoulder_link, upper_arm_link]
  entry_values:
    - [false, true, true]
    - [true, false, false]
    - [true, false, false]
)";

// Behind the arm and beside it: the sweep of the first joint from 0 to 1 rad misses both.
std::string freeScene() {
  return std::string(R"(name: ""
robot_state:
  joint_state:
    name: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint,
      wrist_2_joint, wrist_3_joint]
    position: [0, 0, 0, 0, 0, 0]
robot_model_name: mini
fixed_frame_transforms:
  - child_frame_id: world
    transform:
      translation: [0, 0, 0]
      rotation: [0, 0, 0, 1]
)") + kAcm +
         R"(world:
  collision_objects:
    - id: wall
      primitives:
        - type: box
          dimensions: [0.1, 0.2, 0.3]
      primitive_poses:
        - position: [-0.5, 0, 0.2]
          orientation: [0, 0, 0.7071067811865476, 0.7071067811865476]
    - id: can
      pose:
        position: [0, -0.25, 0]
        orientation: [0, 0, 0, 1]
      primitives:
        - type: cylinder
          dimensions: [0.2, 0.05]
      primitive_poses:
        - position: [0, -0.25, 0.2]
          orientation: [0, 0, 0, 1]
)";
}

// A post at 0.55 m in the direction 0.5 rad: the straight sweep from 0 to 1 rad hits it.
std::string blockedScene() {
  return std::string("name: \"\"\n") + kAcm + R"(world:
  collision_objects:
    - id: post
      primitives:
        - type: box
          dimensions: [0.05, 0.05, 0.4]
      primitive_poses:
        - position: [0.48270, 0.26368, 0.2]
          orientation: [0, 0, 0, 1]
)";
}

// Joints listed in another order than the arm's, with a gripper joint the arm does not have.
const char* kRequest = R"(workspace_parameters:
  min_corner: [-1, -1, -1]
  max_corner: [1, 1, 1]
start_state:
  joint_state:
    name: [finger_joint, wrist_3_joint, wrist_2_joint, wrist_1_joint, elbow_joint,
      shoulder_lift_joint, shoulder_pan_joint]
    position: [0.7, 0.3, 0.2, 0.1, 0, 0, 0]
goal_constraints:
  - joint_constraints:
      - joint_name: wrist_3_joint
        position: 0.3
      - joint_name: shoulder_pan_joint
        position: 1.0
      - joint_name: shoulder_lift_joint
        position: 0
      - joint_name: elbow_joint
        position: 0
      - joint_name: wrist_1_joint
        position: 0.1
      - joint_name: wrist_2_joint
        position: 0.2
planner_id: RRTConnectkConfigDefault
group_name: manipulator
allowed_planning_time: 60
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) throw std::runtime_error("no '" + from + "' in the template");
  return text.replace(at, from.size(), to);
}

// An mbm_ur5-like folder: the robot, and problems/mini/{scene,request}000{1,2}.yaml.
struct MiniMbm {
  std::string dir;
  MiniMbm() : dir(test::tempDir()) {
    writeText(fs::path(dir) / "ur5.urdf", miniUrdf());
    writeText(fs::path(dir) / "problems/mini/scene0001.yaml", freeScene());
    writeText(fs::path(dir) / "problems/mini/request0001.yaml", kRequest);
    writeText(fs::path(dir) / "problems/mini/scene0002.yaml", blockedScene());
    writeText(fs::path(dir) / "problems/mini/request0002.yaml", kRequest);
  }
  // One problem with the given texts, in a folder of its own.
  MbmProblemRef custom(const std::string& scene, const std::string& request) const {
    static int counter = 0;
    const fs::path folder = fs::path(dir) / ("custom" + std::to_string(counter++));
    MbmProblemRef ref;
    ref.scenario = "custom";
    ref.index = 1;
    ref.scene_path = (folder / "scene0001.yaml").string();
    ref.request_path = (folder / "request0001.yaml").string();
    writeText(ref.scene_path, scene);
    writeText(ref.request_path, request);
    return ref;
  }
};

Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  int i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

MotionResult straightLine(const CollisionWorld& world, const MotionRequest& request) {
  MotionResult r;
  r.planner = "straight";
  SegmentQuery query;
  query.resolution = request.resolution;
  if (world.checkSegment(request.start, request.goal, request.opening, request.held, query)
          .collision) {
    r.status = MotionStatus::NoPath;
    r.stage.reason = "the straight segment collides";
    return r;
  }
  r.status = MotionStatus::Solved;
  r.path = {request.start, request.goal};
  return r;
}

// Claims the straight segment whatever it meets.
MotionResult liar(const CollisionWorld&, const MotionRequest& request) {
  MotionResult r;
  r.status = MotionStatus::Solved;
  r.planner = "liar";
  r.path = {request.start, request.goal};
  return r;
}

TEST(MbmImport, ListsAndReadsHandmadeProblems) {
  const MiniMbm mbm;
  const std::vector<MbmProblemRef> refs = listMbmProblems(mbm.dir);
  ASSERT_EQ(refs.size(), 2u);
  EXPECT_EQ(refs[0].scenario, "mini");
  EXPECT_EQ(refs[0].index, 1);
  EXPECT_EQ(refs[1].index, 2);

  const MbmProblem p = loadMbmProblem(refs[0], mbm.dir);
  // By joint name: the file lists them backwards, with a gripper joint first.
  EXPECT_TRUE(p.start.isApprox(vec({0, 0, 0, 0.1, 0.2, 0.3}), 1e-15)) << p.start.transpose();
  EXPECT_TRUE(p.goal.isApprox(vec({1.0, 0, 0, 0.1, 0.2, 0.3}), 1e-15)) << p.goal.transpose();
  ASSERT_EQ(p.primitives.size(), 2u);

  const Body& wall = p.scene.body("wall");
  EXPECT_EQ(wall.shape.kind, Shape::Kind::Box);
  EXPECT_TRUE(wall.shape.box.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  EXPECT_TRUE(wall.pose.translation().isApprox(Eigen::Vector3d(-0.5, 0, 0.2)));
  // [x, y, z, w] = a quarter turn about z: the body's x axis is the world's y.
  EXPECT_TRUE((wall.pose.linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));

  // Object pose x primitive pose: (0, -0.25, 0) + (0, -0.25, 0.2).
  const Body& can = p.scene.body("can");
  EXPECT_EQ(can.shape.kind, Shape::Kind::Mesh);
  EXPECT_TRUE(can.pose.translation().isApprox(Eigen::Vector3d(0, -0.5, 0.2)));
  EXPECT_NEAR(can.geometry->bounds().sizes().z(), 0.2, 1e-12);
  EXPECT_EQ(p.primitives[1].type, MbmPrimitive::Type::Cylinder);
  EXPECT_TRUE(p.primitives[1].size.isApprox(Eigen::Vector3d(0.1, 0.1, 0.2)));

  EXPECT_FALSE(p.options.with_gripper);
  const CollisionWorld world = makeMbmWorld(p);
  // The matrix allows base_link against upper_arm_link; nothing allows shoulder_link with
  // upper_arm_link beyond adjacency, and forearm_link with base_link stays checked.
  EXPECT_TRUE(world.isDisabled("base_link", "upper_arm_link"));
  EXPECT_FALSE(world.isDisabled("base_link", "forearm_link"));
  EXPECT_FALSE(world.check(p.start, -1.0).collision);
  EXPECT_FALSE(world.check(p.goal, -1.0).collision);
  // The arm turned to -pi/2 reaches through the can (0.05 m radius at 0.5 m).
  const CollisionReport r = world.check(vec({-1.5707963267948966, 0, 0, 0, 0, 0}), -1.0);
  ASSERT_TRUE(r.collision);
  ASSERT_FALSE(r.pairs.empty());
  EXPECT_EQ(r.pairs[0].second, "can");
}

TEST(MbmImport, CylinderPrismIsConservative) {
  // A point 0.0495 m from the axis, midway between two prism corners, is inside the prism:
  // the flat sides sit on the cylinder, the corners stick out.
  const MiniMbm mbm;
  const MbmProblem p = loadMbmProblem(listMbmProblems(mbm.dir)[0], mbm.dir);
  const Body& can = p.scene.body("can");
  const double half_step = 3.14159265358979323846 / kMbmCylinderSides;
  for (int k = 0; k < 4 * kMbmCylinderSides; ++k) {
    const double a = k * half_step / 2.0;
    EXPECT_TRUE(
        can.geometry->contains(Eigen::Vector3d(0.0499 * std::cos(a), 0.0499 * std::sin(a), 0.0)))
        << a;
  }
  EXPECT_FALSE(can.geometry->contains(Eigen::Vector3d(0.052, 0.0, 0.0)));
}

TEST(MbmImport, BadInputNamesFileAndField) {
  const MiniMbm mbm;
  const std::string scene = freeScene();

  MbmProblemRef ref = mbm.custom("world: [unclosed\n  - x", kRequest);
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.scene_path, "", "malformed YAML");

  ref = mbm.custom(scene, replaced(kRequest, "start_state:", "begin_state:"));
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.request_path, "start_state",
                    "missing");

  ref = mbm.custom(replaced(scene, "type: cylinder", "type: torus"), kRequest);
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.scene_path,
                    "world.collision_objects[1].primitives[0].type", "unknown primitive type");

  ref =
      mbm.custom(replaced(scene, "position: [-0.5, 0, 0.2]", "position: [.nan, 0, 0.2]"), kRequest);
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.scene_path,
                    "world.collision_objects[0].primitive_poses[0].position[0]", "not finite");

  ref = mbm.custom(scene, replaced(kRequest, "position: [0.7, 0.3,", "position: [0.7, .nan,"));
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.request_path,
                    "start_state.joint_state.position[1]", "not finite");

  ref = mbm.custom(replaced(scene, "dimensions: [0.2, 0.05]", "dimensions: [0.2, 0.05, 0.1]"),
                   kRequest);
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.scene_path,
                    "world.collision_objects[1].primitives[0].dimensions", "expected 2 numbers");

  ref = mbm.custom(scene, replaced(kRequest, "joint_name: elbow_joint", "joint_name: knee_joint"));
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.request_path,
                    "goal_constraints[0].joint_constraints[3].joint_name",
                    "'knee_joint' is not a joint of the arm");

  ref = mbm.custom(
      scene, replaced(kRequest, "      - joint_name: wrist_3_joint\n        position: 0.3\n", ""));
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.request_path,
                    "goal_constraints[0].joint_constraints",
                    "no constraint for joint 'wrist_3_joint'");

  ref = mbm.custom(replaced(scene, "    - [true, false, false]\nworld", "world"), kRequest);
  test::expectError([&] { loadMbmProblem(ref, mbm.dir); }, ref.scene_path,
                    "allowed_collision_matrix.entry_values", "expected 3 rows");
}

TEST(MbmImport, ProblemsFolderMissing) {
  const std::string empty = test::tempDir();
  test::expectError([&] { listMbmProblems(empty); }, empty, "problems",
                    "neither a problems/ folder nor problems.tar.bz2");
}

TEST(MbmImport, ArchiveIsExtractedOnceIntoTheCache) {
  const MiniMbm mbm;
  const fs::path packed = test::tempDir();
  fs::copy_file(fs::path(mbm.dir) / "ur5.urdf", packed / "ur5.urdf");
  const std::string command =
      "tar cjf '" + (packed / "problems.tar.bz2").string() + "' -C '" + mbm.dir + "' problems";
  ASSERT_EQ(std::system(command.c_str()), 0);

  const std::string cache = test::tempDir();
  const char* old = std::getenv("XDG_CACHE_HOME");
  const std::string saved = old ? old : "";
  ::setenv("XDG_CACHE_HOME", cache.c_str(), 1);
  const std::vector<MbmProblemRef> refs = listMbmProblems(packed.string());
  const std::string folder = mbmProblemsFolder(packed.string());
  if (old) {
    ::setenv("XDG_CACHE_HOME", saved.c_str(), 1);
  } else {
    ::unsetenv("XDG_CACHE_HOME");
  }
  ASSERT_EQ(refs.size(), 2u);
  EXPECT_EQ(refs[0].scene_path.rfind(cache, 0), 0u) << refs[0].scene_path;
  EXPECT_FALSE(fs::exists(packed / "problems"));  // nothing is written beside the archive
  // A second listing uses the same extraction, and no temporary folder is left behind.
  EXPECT_EQ(fs::path(refs[0].scene_path).parent_path().parent_path(), fs::path(folder));
  int entries = 0;
  for (const auto& e : fs::directory_iterator(fs::path(cache) / "handey")) {
    ++entries;
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
  EXPECT_EQ(entries, 1);
  const MbmProblem p = loadMbmProblem(refs[1], packed.string());
  EXPECT_EQ(p.primitives.size(), 1u);
}

TEST(MbmImport, BrokenArchiveIsAnInputError) {
  const fs::path packed = test::tempDir();
  writeText(packed / "problems.tar.bz2", "not a bzip2 archive");
  const std::string cache = test::tempDir();
  const char* old = std::getenv("XDG_CACHE_HOME");
  const std::string saved = old ? old : "";
  ::setenv("XDG_CACHE_HOME", cache.c_str(), 1);
  bool threw = false;
  try {
    listMbmProblems(packed.string());
  } catch (const InputError& e) {
    threw = true;
    EXPECT_NE(std::string(e.what()).find("tar failed"), std::string::npos) << e.what();
  }
  if (old) {
    ::setenv("XDG_CACHE_HOME", saved.c_str(), 1);
  } else {
    ::unsetenv("XDG_CACHE_HOME");
  }
  EXPECT_TRUE(threw);
}

TEST(MotionBench, StraightLineRunnerCounts) {
  const MiniMbm mbm;
  const MotionBenchReport report =
      runMbmBench(mbm.dir, {{"straight", straightLine}, {"liar", liar}});
  ASSERT_EQ(report.planners.size(), 2u);
  ASSERT_EQ(report.trials.size(), 4u);
  const MotionStats& straight = report.planners[0].overall;
  EXPECT_EQ(report.planners[0].planner, "straight");
  EXPECT_EQ(straight.problems, 2);
  EXPECT_EQ(straight.successes, 1);  // problem 1; the post blocks problem 2
  EXPECT_DOUBLE_EQ(straight.success_rate, 0.5);
  EXPECT_EQ(straight.invalid_paths, 0);
  EXPECT_NEAR(straight.median_path_length, 1.0, 1e-12);  // only the first joint moves, 1 rad
  EXPECT_EQ(report.trials[2].status, MotionStatus::NoPath);

  // The liar's path through the post is caught by the runner's re-check.
  const MotionStats& lying = report.planners[1].overall;
  EXPECT_EQ(lying.successes, 1);
  EXPECT_EQ(lying.invalid_paths, 1);
  const MotionTrial& caught = report.trials[3];
  EXPECT_EQ(caught.planner, "liar");
  EXPECT_EQ(caught.index, 2);
  EXPECT_TRUE(caught.invalid_path);
  EXPECT_FALSE(caught.success);
  EXPECT_NE(caught.reason.find("post"), std::string::npos) << caught.reason;

  ASSERT_EQ(report.planners[0].by_scenario.size(), 1u);
  EXPECT_EQ(report.planners[0].by_scenario[0].first, "mini");
  EXPECT_TRUE(report.colliding_ends.empty());
  // The two problems have different bodies: two worlds.
  EXPECT_EQ(report.worlds_built, 2);

  const Json json = parseJsonStrict(motionBenchJson(report, true), "report");
  EXPECT_EQ(json["planners"][1]["overall"]["invalid_paths"], 1);
  EXPECT_EQ(json["planners"][0]["by_scenario"]["mini"]["successes"], 1);
  EXPECT_EQ(json["trials"].size(), 4u);
  EXPECT_EQ(json["references"][0]["median_total_us"], 111.5);
  const std::string table = motionBenchTable(report);
  EXPECT_NE(table.find("50.0% (1/2)"), std::string::npos) << table;
}

TEST(MotionBench, ValidationRejectsWrongEndsAndLimits) {
  const MiniMbm mbm;
  const MbmProblem p = loadMbmProblem(listMbmProblems(mbm.dir)[0], mbm.dir);
  const CollisionWorld world = makeMbmWorld(p);
  const MotionRequest request = p.request();
  EXPECT_EQ(validateMotionPath(world, request, {p.start, p.goal}, 0.002), "");
  EXPECT_NE(validateMotionPath(world, request, {}, 0.002), "");
  EXPECT_NE(validateMotionPath(world, request, {p.start}, 0.002).find("end at the goal"),
            std::string::npos);
  EXPECT_NE(validateMotionPath(world, request, {p.goal, p.goal}, 0.002).find("begin"),
            std::string::npos);
  Eigen::VectorXd beyond = p.start;
  beyond[1] = 4.0;
  EXPECT_NE(validateMotionPath(world, request, {p.start, beyond, p.goal}, 0.002).find("limits"),
            std::string::npos);
  EXPECT_NE(validateMotionPath(world, request, {p.start, Eigen::VectorXd::Zero(3), p.goal}, 0.002)
                .find("3 values"),
            std::string::npos);
}

TEST(MotionBench, ThrowingAndLatePlannersFail) {
  const MiniMbm mbm;
  const MbmProblem p = loadMbmProblem(listMbmProblems(mbm.dir)[0], mbm.dir);
  const CollisionWorld world = makeMbmWorld(p);
  MotionRequest request = p.request(0.001);
  const NamedPlanner thrower{"thrower",
                             [](const CollisionWorld&, const MotionRequest&) -> MotionResult {
                               throw std::runtime_error("out of cheese");
                             }};
  const NamedPlanner sleeper{"sleeper", [](const CollisionWorld& w, const MotionRequest& r) {
                               std::this_thread::sleep_for(std::chrono::milliseconds(20));
                               return straightLine(w, r);
                             }};
  const std::vector<MotionTrial> trials =
      runMotionProblem("mini", 1, world, request, {thrower, sleeper}, MotionBenchOptions());
  ASSERT_EQ(trials.size(), 2u);
  EXPECT_FALSE(trials[0].success);
  EXPECT_NE(trials[0].reason.find("out of cheese"), std::string::npos);
  EXPECT_EQ(trials[1].status, MotionStatus::Solved);
  EXPECT_TRUE(trials[1].late);  // 20 ms against a 1 ms limit
  EXPECT_FALSE(trials[1].success);
  EXPECT_GE(trials[1].time_ms, 20.0);
}

TEST(MotionBench, StatsMedianAndPercentile) {
  std::vector<MotionTrial> trials(5);
  const double times[] = {5.0, 1.0, 4.0, 2.0, 3.0};
  for (int i = 0; i < 5; ++i) {
    trials[i].time_ms = times[i];
    trials[i].success = i != 0;
    trials[i].path_length = i;
  }
  std::vector<const MotionTrial*> pointers;
  for (const MotionTrial& t : trials) pointers.push_back(&t);
  const MotionStats s = motionStats(pointers);
  EXPECT_EQ(s.problems, 5);
  EXPECT_EQ(s.successes, 4);
  EXPECT_DOUBLE_EQ(s.median_ms, 3.0);
  EXPECT_DOUBLE_EQ(s.p95_ms, 4.8);              // between 4 and 5
  EXPECT_DOUBLE_EQ(s.median_ms_solved, 2.5);    // 1, 2, 3, 4
  EXPECT_DOUBLE_EQ(s.median_path_length, 2.5);  // 1, 2, 3, 4
  EXPECT_DOUBLE_EQ(s.total_ms, 15.0);
}

class Workcell : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = loadScene(test::modelPath("scenes/figure1.scene.json"));
    world_.emplace(makeCollisionWorld(scene_));
  }
  Scene scene_;
  std::optional<CollisionWorld> world_;
};

TEST_F(Workcell, QueriesAreFreeInsideTheLimitsAndSeeded) {
  for (bool held : {false, true}) {
    const std::vector<MotionRequest> queries = workcellQueries(scene_, *world_, 6, 11, held);
    ASSERT_EQ(queries.size(), 6u);
    for (const MotionRequest& q : queries) {
      EXPECT_EQ(q.held.has_value(), held);
      for (const Eigen::VectorXd* c : {&q.start, &q.goal}) {
        EXPECT_TRUE(world_->arm().withinLimits(*c));
        EXPECT_FALSE(world_->check(*c, q.opening, q.held).collision);
      }
    }
    const std::vector<MotionRequest> again = workcellQueries(scene_, *world_, 6, 11, held);
    const std::vector<MotionRequest> other = workcellQueries(scene_, *world_, 6, 12, held);
    for (std::size_t i = 0; i < queries.size(); ++i) {
      EXPECT_EQ(queries[i].start, again[i].start);
      EXPECT_EQ(queries[i].goal, again[i].goal);
      EXPECT_NE(queries[i].start, other[i].start);
    }
  }
}

TEST_F(Workcell, HeldPartSitsInTheGripperAndCollidesWhereItShould) {
  const HeldPart held = workcellHeldPart(scene_, *world_);
  EXPECT_EQ(held.name, "A");
  // The grip point lies inside A (at its bounding box's centre) and the approach points down
  // into A's frame.
  const Body& a = scene_.body("A");
  const Eigen::Vector3d grip_in_a =
      held.in_tool.inverse() * world_->gripper().gripPointInTool().translation();
  EXPECT_TRUE(grip_in_a.isApprox(a.geometry->bounds().center(), 1e-9));
  // The grasp moved 0.2 m aside and 5 mm down, over the bare table: the fingertips stay 4 mm
  // above it, but the part hangs 9 mm below them and goes into the table.
  const Pose grasp_tool = a.pose * held.in_tool.inverse();
  Pose lowered = grasp_tool;
  lowered.translation() += Eigen::Vector3d(0.0, -0.2, -0.005);
  const auto ik = IkSolver::create(world_->armPtr());
  int checked = 0;
  for (const IkJoints& solution : ik->solve(lowered).solutions) {
    const Eigen::VectorXd q = solution;
    if (world_->check(q, -1.0).collision) continue;  // e.g. an elbow-down branch
    ++checked;
    const CollisionReport r = world_->check(q, -1.0, held);
    ASSERT_TRUE(r.collision);
    EXPECT_EQ(r.pairs[0], std::make_pair(std::string("A"), std::string("table")));
  }
  EXPECT_GT(checked, 0);
}

TEST_F(Workcell, RunnerOverQueries) {
  const std::vector<MotionRequest> queries = workcellQueries(scene_, *world_, 4, 3, true);
  MotionBenchOptions options;
  const MotionBenchReport report =
      runMotionQueries("workcell_held", *world_, queries, {{"straight", straightLine}}, options);
  ASSERT_EQ(report.planners.size(), 1u);
  EXPECT_EQ(report.planners[0].overall.problems, 4);
  EXPECT_EQ(report.planners[0].overall.invalid_paths, 0);
  ASSERT_EQ(report.scenarios.size(), 1u);
  EXPECT_EQ(report.scenarios[0], "workcell_held");
  EXPECT_TRUE(report.references.empty());
}

}  // namespace
}  // namespace handey
