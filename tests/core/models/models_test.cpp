// The bundled workcell (models/, written by scripts/gen_models.py): the scene loads, the parts
// are closed polyhedra, nothing interpenetrates, the V-area is seen by the range finder and
// reached by the arm, the regrasp area is free, and A fits B at the assembled pose the task
// describes.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/collision/mesh_collision.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/task/solve_step.hpp"
#include "core/task/task.hpp"
#include "core/world/scene.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::modelPath;

constexpr double kShrink = 0.001;  // each shape loses this much of its extent per axis

const Scene& figure1() {
  static const Scene scene = loadScene(modelPath("scenes/figure1.scene.json"));
  return scene;
}

/// A copy scaled about its bounding-box centre so that each extent shrinks by kShrink: faces
/// that touch in the model (a part resting on the table) are then apart, faces that
/// interpenetrate by more than about half a millimetre still meet.
Polyhedron shrunk(const Polyhedron& p) {
  const Eigen::Vector3d center = p.bounds().center();
  const Eigen::Vector3d extent = p.bounds().sizes();
  Eigen::Vector3d factor;
  for (int i = 0; i < 3; ++i) factor[i] = (extent[i] - kShrink) / extent[i];
  std::vector<Eigen::Vector3d> vertices;
  vertices.reserve(p.vertices().size());
  for (const auto& v : p.vertices()) vertices.push_back(center + (v - center).cwiseProduct(factor));
  return Polyhedron::fromTriangles(vertices, p.triangles(), p.source() + " (shrunk)");
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::stringstream text;
  text << in.rdbuf();
  return nlohmann::json::parse(text.str());
}

/// Faces of `p` whose plane and outward normal match a point-and-normal feature.
std::vector<int> facesMatching(const Polyhedron& p, const Eigen::Vector3d& point,
                               const Eigen::Vector3d& normal) {
  std::vector<int> out;
  for (const Face& f : p.faces()) {
    if (f.normal.dot(normal.normalized()) > 1.0 - 1e-9 &&
        std::abs(f.normal.dot(point) - f.offset) < 1e-7) {
      out.push_back(f.index);
    }
  }
  return out;
}

Eigen::Vector3d vec3(const nlohmann::json& j) {
  return Eigen::Vector3d(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>());
}

TEST(Figure1Scene, LoadsWithEveryRoleAndTheNamedBodies) {
  const Scene& scene = figure1();
  EXPECT_EQ(scene.name, "figure1");
  std::set<BodyRole> roles;
  for (const Body& b : scene.bodies()) {
    roles.insert(b.role);
    ASSERT_TRUE(b.geometry) << b.name;
    EXPECT_TRUE(b.geometry->isClosed()) << b.name;
  }
  EXPECT_EQ(roles.size(), 3u);
  for (const char* name :
       {"table", "ceiling", "pedestal", "range_finder", "A", "B", "clutter_1", "clutter_2"}) {
    EXPECT_NE(scene.findBody(name), nullptr) << name;
  }
  EXPECT_EQ(scene.body("A").role, BodyRole::Part);
  EXPECT_EQ(scene.body("B").role, BodyRole::Part);
  EXPECT_EQ(scene.body("table").role, BodyRole::Obstacle);
  int clutter = 0;
  for (const Body& b : scene.bodies()) clutter += b.role == BodyRole::Clutter ? 1 : 0;
  EXPECT_GE(clutter, 2);
  EXPECT_EQ(scene.robot.tool_link, "tool0");
  EXPECT_EQ(scene.robot.home.size(), 6u);
}

TEST(Figure1Scene, PartsAreClosedPolyhedraWithEnoughFaces) {
  const Scene& scene = figure1();
  const Polyhedron& a = *scene.body("A").geometry;
  const Polyhedron& b = *scene.body("B").geometry;
  EXPECT_TRUE(a.isClosed());
  EXPECT_TRUE(b.isClosed());
  EXPECT_GE(a.faces().size(), 8u);
  EXPECT_EQ(a.faces().size(), 11u);  // extruded 9-sided profile
  EXPECT_EQ(b.faces().size(), 10u);
  EXPECT_GT(a.volume(), 0.0);
  EXPECT_GT(b.volume(), 0.0);
  // A is not a box: it has a face that is neither axis-aligned nor parallel to another one.
  int oblique = 0;
  for (const Face& f : a.faces()) oblique += f.normal.cwiseAbs().maxCoeff() < 0.99 ? 1 : 0;
  EXPECT_EQ(oblique, 1);  // the chamfer

  for (const char* mesh : {"part_a", "part_b", "l_bracket", "wedge", "t_block", "hex_prism"}) {
    const Polyhedron p = Polyhedron::loadMesh(modelPath(std::string("parts/") + mesh + ".stl"));
    EXPECT_TRUE(p.isClosed()) << mesh;
    EXPECT_EQ(p.boundaryEdgeCount(), 0) << mesh;
    EXPECT_EQ(p.nonManifoldEdgeCount(), 0) << mesh;
    EXPECT_GT(p.volume(), 1e-6) << mesh;
    EXPECT_GE(p.faces().size(), 7u) << mesh;
    EXPECT_LT(p.bounds().sizes().maxCoeff(), 0.1) << mesh;  // a few centimetres
  }
}

TEST(Figure1Scene, PartAHasParallelFacePairsTheGripperSpans) {
  const Scene& scene = figure1();
  const Polyhedron& a = *scene.body("A").geometry;
  int pairs = 0;
  for (const Face& f : a.faces()) {
    for (const Face& g : a.faces()) {
      if (f.index >= g.index || f.normal.dot(g.normal) > -1.0 + 1e-9) continue;
      const double width = std::abs(f.offset + g.offset);  // offsets of opposite normals
      if (width >= 0.02 && width <= 0.06 && width <= scene.gripper.opening_max) ++pairs;
    }
  }
  EXPECT_GE(pairs, 3);  // sides, ends, top and bottom
}

TEST(Figure1Scene, NoTwoBodiesInterpenetrate) {
  const Scene& scene = figure1();
  std::vector<Polyhedron> small;
  for (const Body& b : scene.bodies()) small.push_back(shrunk(*b.geometry));
  const auto& bodies = scene.bodies();
  for (size_t i = 0; i < bodies.size(); ++i) {
    for (size_t j = i + 1; j < bodies.size(); ++j) {
      EXPECT_FALSE(meshesCollide(small[i], bodies[i].pose, small[j], bodies[j].pose))
          << bodies[i].name << " and " << bodies[j].name;
    }
  }
}

TEST(Figure1Scene, TheShrunkCheckSeesAPartSunkIntoTheTable) {
  const Scene& scene = figure1();
  const Body& a = scene.body("A");
  const Body& table = scene.body("table");
  Pose sunk = a.pose;
  sunk.translation().z() -= 0.002;
  EXPECT_TRUE(meshesCollide(shrunk(*a.geometry), sunk, shrunk(*table.geometry), table.pose));
}

TEST(Figure1Scene, PartsAndClutterRestOnTheTable) {
  const Scene& scene = figure1();
  for (const Body& b : scene.bodies()) {
    if (b.role == BodyRole::Obstacle) continue;
    double lowest = 1e9;
    for (const auto& v : b.geometry->vertices()) lowest = std::min(lowest, (b.pose * v).z());
    EXPECT_NEAR(lowest, 0.0, 1e-6) << b.name;
  }
}

TEST(Figure1Scene, PartAAndTheClutterAreInTheVAreaAndBIsNot) {
  const Scene& scene = figure1();
  EXPECT_TRUE(scene.v_area.contains(scene.body("A").pose.translation()));
  for (const Body& b : scene.bodies()) {
    const bool inside_expected = b.name == "A" || b.role == BodyRole::Clutter;
    if (!inside_expected && b.name != "B") continue;
    int inside = 0;
    for (const auto& v : b.geometry->vertices()) {
      AxisBox grown = scene.v_area;
      grown.min.array() -= 1e-9;
      grown.max.array() += 1e-9;
      inside += grown.contains(b.pose * v) ? 1 : 0;
    }
    if (inside_expected) {
      EXPECT_EQ(inside, static_cast<int>(b.geometry->vertices().size())) << b.name;
    } else {
      EXPECT_EQ(inside, 0) << b.name;
    }
  }
}

TEST(Figure1Scene, TheRangeFinderSeesTheWholeVArea) {
  const Scene& scene = figure1();
  const RangeFinderSpec& rf = scene.range_finder;
  const Pose world_to_camera = rf.pose.inverse(Eigen::Isometry);
  const AxisBox& v = scene.v_area;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p((corner & 1) ? v.max.x() : v.min.x(),
                            (corner & 2) ? v.max.y() : v.min.y(),
                            (corner & 4) ? v.max.z() : v.min.z());
    const Eigen::Vector3d c = world_to_camera * p;
    ASSERT_GT(c.z(), 0.0) << "corner " << corner << " is behind the camera";
    const double u = rf.fx * c.x() / c.z() + rf.cx;
    const double w = rf.fy * c.y() / c.z() + rf.cy;
    EXPECT_GE(u, 0.0) << corner;
    EXPECT_LE(u, rf.width - 1.0) << corner;
    EXPECT_GE(w, 0.0) << corner;
    EXPECT_LE(w, rf.height - 1.0) << corner;
    EXPECT_GT(c.z(), rf.min_range) << corner;
    EXPECT_LT(c.z(), rf.max_range) << corner;
  }
  // Looking down: the optical axis points at the table.
  EXPECT_LT(rf.pose.linear().col(2).z(), -0.99);
  // The sensor body is above its optical centre, out of its own view.
  const Body& box = scene.body("range_finder");
  double lowest = 1e9;
  for (const auto& p : box.geometry->vertices()) lowest = std::min(lowest, (box.pose * p).z());
  EXPECT_GT(lowest, rf.pose.translation().z());
}

TEST(Figure1Scene, TheRegraspAreaIsFreeOfBodies) {
  const Scene& scene = figure1();
  const AxisBox& area = scene.regrasp_area;
  ASSERT_TRUE((area.size().array() > 0.1).all());
  EXPECT_NEAR(area.min.z(), 0.0, 1e-12);  // on the table top
  const Polyhedron box = Polyhedron::box(area.size() - Eigen::Vector3d::Constant(kShrink));
  Pose at = Pose::Identity();
  at.translation() = area.center();
  for (const Body& b : scene.bodies()) {
    EXPECT_FALSE(meshesCollide(box, at, *b.geometry, b.pose)) << b.name;
  }
  // And the check can fail: the table under the area, reached by a box 2 mm lower.
  at.translation().z() -= 0.002;
  EXPECT_TRUE(meshesCollide(box, at, *scene.body("table").geometry, scene.body("table").pose));
}

struct AssemblyFixture : public ::testing::Test {
  const Scene& scene = figure1();
  const Body& a = scene.body("A");
  const Body& b = scene.body("B");
  Pose a_goal = scene.poseOf("A_goal");
  nlohmann::json task = readJson(modelPath("tasks/figure1.task.json"));
  nlohmann::json points = readJson(modelPath("tasks/figure1_points.task.json"));
};

TEST_F(AssemblyFixture, TheGoalFrameHangsOnB) {
  const NamedFrame* frame = scene.findFrame("A_goal");
  ASSERT_NE(frame, nullptr);
  EXPECT_EQ(frame->parent, "B");
  // Both parts' frames are the assembly datum, so the goal is B's frame itself.
  EXPECT_TRUE(frame->pose.isApprox(Pose::Identity(), 1e-12));
}

TEST_F(AssemblyFixture, AAtItsGoalDoesNotInterpenetrateB) {
  EXPECT_FALSE(meshesCollide(shrunk(*a.geometry), a_goal, shrunk(*b.geometry), b.pose));
  // At the goal A only touches B: backed off 0.05 mm from the three contact planes (up, +y
  // and +x of B), A is apart from B, with no shrinking.
  Pose backed_off = a_goal;
  backed_off.translation() += b.pose.linear() * Eigen::Vector3d(5e-5, 5e-5, 5e-5);
  EXPECT_GT(meshDistance(*a.geometry, backed_off, *b.geometry, b.pose), 4e-5);
  // The clearance is real: 2 mm deeper, A's tongue goes through the groove floor.
  Pose deeper = a_goal;
  deeper.translation().z() -= 0.002;
  EXPECT_TRUE(meshesCollide(shrunk(*a.geometry), deeper, shrunk(*b.geometry), b.pose));
  // A does not move into B sideways either (the groove wall it is against).
  Pose sideways = a_goal;
  sideways.translation() -= 0.002 * b.pose.linear().col(1);
  EXPECT_TRUE(meshesCollide(shrunk(*a.geometry), sideways, shrunk(*b.geometry), b.pose));
}

TEST_F(AssemblyFixture, TheTaskRelationsHoldAtTheGoal) {
  ASSERT_EQ(task.at("format"), "handey-task/1");
  const auto& step = task.at("steps").at(0);
  EXPECT_EQ(step.at("place"), "A");
  EXPECT_EQ(step.at("on"), "B");
  const auto& relations = step.at("relations");
  ASSERT_EQ(relations.size(), 4u);
  std::vector<Eigen::Vector3d> against_normals;
  for (const auto& r : relations) {
    const Face& fa = a.geometry->faces().at(r.at("a").at("face").get<size_t>());
    const Face& fb = b.geometry->faces().at(r.at("b").at("face").get<size_t>());
    const Eigen::Vector3d na = a_goal.linear() * fa.normal;
    const Eigen::Vector3d nb = b.pose.linear() * fb.normal;
    const Eigen::Vector3d pa = a_goal * fa.centroid;
    const Eigen::Vector3d pb = b.pose * fb.centroid;
    const std::string type = r.at("type");
    if (type == "against") {
      EXPECT_LT(na.dot(nb), -1.0 + 1e-9) << r.dump();
      EXPECT_LT(std::abs(nb.dot(pa - pb)), 1e-9) << r.dump();
      against_normals.push_back(nb);
    } else {
      ASSERT_EQ(type, "parallel");
      EXPECT_EQ(r.at("sense"), "same");
      EXPECT_GT(na.dot(nb), 1.0 - 1e-9) << r.dump();
    }
  }
  // The three against planes are independent: A's pose is fixed completely.
  ASSERT_EQ(against_normals.size(), 3u);
  Eigen::Matrix3d n;
  for (int i = 0; i < 3; ++i) n.col(i) = against_normals[static_cast<size_t>(i)];
  EXPECT_GT(std::abs(n.determinant()), 0.99);
}

TEST_F(AssemblyFixture, PointFeaturesNameTheSameFacesAsIndices) {
  const auto& by_index = task.at("steps").at(0).at("relations");
  const auto& by_point = points.at("steps").at(0).at("relations");
  ASSERT_EQ(by_index.size(), by_point.size());
  for (size_t i = 0; i < by_index.size(); ++i) {
    EXPECT_EQ(by_index[i].at("type"), by_point[i].at("type"));
    for (const char* side : {"a", "b"}) {
      const Polyhedron& part = side[0] == 'a' ? *a.geometry : *b.geometry;
      const auto& feature = by_point[i].at(side);
      const std::vector<int> faces =
          facesMatching(part, vec3(feature.at("point")), vec3(feature.at("normal")));
      ASSERT_EQ(faces.size(), 1u) << side << " of relation " << i;
      EXPECT_EQ(faces[0], by_index[i].at(side).at("face").get<int>()) << side << " " << i;
    }
  }
}

/// tool0 pose holding A (at `a_pose`) by its sides (0.04 m apart, normals +-y of A) at a grip
/// point of A's frame, approaching from above with the jaws along A's y.
Pose sideGrasp(const Gripper& gripper, const Pose& a_pose, const Eigen::Vector3d& grip_in_a) {
  Pose grip = Pose::Identity();
  grip.linear().col(0) = Eigen::Vector3d(-1, 0, 0);  // x = y cross z
  grip.linear().col(1) = Eigen::Vector3d(0, 1, 0);
  grip.linear().col(2) = Eigen::Vector3d(0, 0, -1);
  grip.translation() = grip_in_a;
  return a_pose * grip * gripper.gripPointInTool().inverse(Eigen::Isometry);
}

TEST_F(AssemblyFixture, AHighSideGraspFitsTheGoalALowOneHitsB) {
  const Gripper gripper(scene.gripper);
  const double width = 0.04;
  auto clearance = [&](double x, double z) {
    const Pose tool = sideGrasp(gripper, a_goal, Eigen::Vector3d(x, 0.008, z));
    double nearest = 1e9;
    for (const GripperBox& box : gripper.boxes(width)) {
      const Pose at = tool * gripper.mountPose() * box.pose;
      nearest = std::min(nearest, meshDistance(Polyhedron::box(box.size), at, *b.geometry, b.pose));
    }
    return nearest;
  };
  for (double x : {0.01, 0.03, 0.05}) {
    for (double z : {0.028, 0.033, 0.036}) EXPECT_GT(clearance(x, z), 0.004) << x << ", " << z;
    EXPECT_EQ(clearance(x, 0.015), 0.0) << x;  // the fingers would go into B's top
  }
  // Where A lies now, the same high grasps clear the table.
  const Body& table = scene.body("table");
  for (double z : {0.028, 0.036}) {
    const Pose tool = sideGrasp(gripper, a.pose, Eigen::Vector3d(0.03, 0.008, z));
    for (const GripperBox& box : gripper.boxes(width)) {
      EXPECT_FALSE(meshesCollide(Polyhedron::box(box.size), tool * gripper.mountPose() * box.pose,
                                 *table.geometry, table.pose));
    }
  }
}

TEST_F(AssemblyFixture, TheRelationSolverPutsAAtTheGoal) {
  for (const char* file : {"tasks/figure1.task.json", "tasks/figure1_points.task.json"}) {
    const Task loaded = loadTask(modelPath(file));
    const SolveReport report = solveStep(scene, loaded, 0);
    ASSERT_EQ(report.status, SolveReport::Status::Ok) << file << ": " << report.conflict_reason;
    EXPECT_TRUE(report.free_dof.empty()) << file;
    EXPECT_TRUE(report.pose_rel.isApprox(scene.findFrame("A_goal")->pose, 1e-9)) << file;
    EXPECT_TRUE(report.pose_world.isApprox(a_goal, 1e-9)) << file;
  }
}

TEST_F(AssemblyFixture, WithoutTheEndStopOneTranslationAlongTheGrooveIsFree) {
  Task loaded = loadTask(modelPath("tasks/figure1.task.json"));
  loaded.steps.at(0).relations.pop_back();  // the paper's three relations only
  const SolveReport report = solveStep(scene, loaded, 0);
  ASSERT_EQ(report.status, SolveReport::Status::Underconstrained);
  ASSERT_EQ(report.free_dof.size(), 1u);
  EXPECT_EQ(report.free_dof[0].kind, FreeDof::Kind::Translation);
  EXPECT_GT(std::abs(report.free_dof[0].axis.x()), 1.0 - 1e-9);  // B's x: along the groove
}

// --- The arm --------------------------------------------------------------------------------

std::shared_ptr<const ArmModel> figure1Arm() {
  const Scene& scene = figure1();
  UrdfOptions options;
  options.tool_link = scene.robot.tool_link;
  options.base_pose = scene.robot.base_pose;
  return ArmModel::loadUrdf(scene.robot.urdf_resolved, options);
}

Eigen::VectorXd homeQ() {
  const auto& home = figure1().robot.home;
  return Eigen::Map<const Eigen::VectorXd>(home.data(), static_cast<Eigen::Index>(home.size()));
}

/// The PUMA 560 standard DH table the URDF is written from (Corke's puma560), plus the
/// 56.25 mm flange.
Pose dhToolPose(const Pose& base, const Eigen::VectorXd& q) {
  const double a[6] = {0, 0.4318, 0.0203, 0, 0, 0};
  const double d[6] = {0, 0, 0.15005, 0.4318, 0, 0};
  const double alpha[6] = {M_PI / 2, 0, -M_PI / 2, M_PI / 2, -M_PI / 2, 0};
  Pose t = base;
  for (int i = 0; i < 6; ++i) {
    t = t * Eigen::AngleAxisd(q[i], Eigen::Vector3d::UnitZ()) *
        Eigen::Translation3d(a[i], 0, d[i]) * Eigen::AngleAxisd(alpha[i], Eigen::Vector3d::UnitX());
  }
  return t * Eigen::Translation3d(0, 0, 0.05625);
}

TEST(Figure1Arm, TheUrdfIsThePuma560DhTable) {
  const auto arm = figure1Arm();
  ASSERT_EQ(arm->dof(), 6);
  EXPECT_EQ(arm->links().front().name, "base_link");
  const std::vector<Eigen::VectorXd> configurations = {
      homeQ(), Eigen::VectorXd::Zero(6),
      (Eigen::VectorXd(6) << 0.3, 0.7, -3.0, 0.4, 0.9, -1.2).finished(),
      (Eigen::VectorXd(6) << -1.1, 2.0, -0.5, 2.5, -1.5, 3.0).finished()};
  for (const auto& q : configurations) {
    const Pose expected = dhToolPose(figure1().robot.base_pose, q);
    EXPECT_TRUE(arm->toolPose(q).isApprox(expected, 1e-9)) << q.transpose();
  }
  // The published limits (degrees), joint 6 narrowed to [-180, 180].
  const double lower[6] = {-160, -45, -225, -110, -100, -180};
  const double upper[6] = {160, 225, 45, 170, 100, 180};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(arm->joints()[static_cast<size_t>(i)].lower, lower[i] * M_PI / 180, 1e-12);
    EXPECT_NEAR(arm->joints()[static_cast<size_t>(i)].upper, upper[i] * M_PI / 180, 1e-12);
    EXPECT_GE(arm->joints()[static_cast<size_t>(i)].max_velocity, 1.0);
  }
  EXPECT_TRUE(arm->withinLimits(homeQ()));
}

/// World-placed collision shapes of link `i` at configuration q.
std::vector<std::pair<PolyhedronPtr, Pose>> placedLink(const ArmModel& arm,
                                                       const std::vector<Pose>& poses, size_t i) {
  std::vector<std::pair<PolyhedronPtr, Pose>> out;
  for (const LinkGeometry& g : arm.links()[i].collision)
    out.emplace_back(g.shape, poses[i] * g.origin);
  return out;
}

TEST(Figure1Arm, AtHomeNoLinkTouchesANonAdjacentLinkOrTheWorld) {
  const auto arm = figure1Arm();
  const Scene& scene = figure1();
  const std::vector<Pose> poses = arm->linkPoses(homeQ());
  const size_t n = arm->links().size();
  for (size_t i = 0; i < n; ++i) {
    ASSERT_FALSE(arm->links()[i].collision.empty()) << arm->links()[i].name;
    for (size_t j = i + 2; j < n; ++j) {
      for (const auto& [gi, pi] : placedLink(*arm, poses, i)) {
        for (const auto& [gj, pj] : placedLink(*arm, poses, j)) {
          EXPECT_FALSE(meshesCollide(*gi, pi, *gj, pj))
              << arm->links()[i].name << " and " << arm->links()[j].name;
        }
      }
    }
    for (const Body& b : scene.bodies()) {
      for (const auto& [g, p] : placedLink(*arm, poses, i)) {
        EXPECT_FALSE(meshesCollide(*g, p, *b.geometry, b.pose))
            << arm->links()[i].name << " and " << b.name;
      }
    }
  }
  // The gripper, fully open, is clear of the world too; at home it points up.
  const Gripper gripper(scene.gripper);
  const Pose tool = arm->toolPose(homeQ());
  EXPECT_GT((tool * gripper.mountPose()).linear().col(2).z(), 0.99);
  for (const GripperBox& box : gripper.boxes(gripper.openingMax())) {
    const Polyhedron shape = Polyhedron::box(box.size);
    const Pose at = tool * gripper.mountPose() * box.pose;
    for (const Body& b : scene.bodies()) {
      EXPECT_FALSE(meshesCollide(shape, at, *b.geometry, b.pose)) << box.name << " and " << b.name;
    }
  }
}

TEST(Figure1Arm, TheTrunkStandsOnThePedestalWithoutTouchingIt) {
  const auto arm = figure1Arm();
  const Body& pedestal = figure1().body("pedestal");
  const std::vector<Pose> poses = arm->linkPoses(homeQ());
  double gap = 1e9;
  for (const auto& [g, p] : placedLink(*arm, poses, 0)) {
    gap = std::min(gap, meshDistance(*g, p, *pedestal.geometry, pedestal.pose));
  }
  EXPECT_GT(gap, 0.0005);
  EXPECT_LT(gap, 0.002);
}

/// Damped least squares on joints 1-3 for the wrist centre (origin of link5), from a few
/// fixed seeds, kept inside the limits. Returns the best residual.
double reachWrist(const ArmModel& arm, const Eigen::Vector3d& target, Eigen::VectorXd* solution) {
  const Eigen::VectorXd lo = arm.lowerLimits();
  const Eigen::VectorXd hi = arm.upperLimits();
  const Eigen::Vector3d base = arm.basePose().translation();
  const double toward = std::atan2(target.y() - base.y(), target.x() - base.x());
  double best = 1e9;
  for (double q2 : {0.3, 1.2, 2.2}) {
    for (double q3 : {-3.0, -2.0, -1.0}) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
      q << toward, q2, q3, 0, 0, 0;
      for (int iter = 0; iter < 200; ++iter) {
        const Eigen::Vector3d e = target - arm.linkPoses(q)[5].translation();
        if (e.norm() < 1e-9) break;
        Eigen::Matrix3d j;
        for (int k = 0; k < 3; ++k) {
          Eigen::VectorXd dq = q;
          dq[k] += 1e-6;
          j.col(k) =
              (arm.linkPoses(dq)[5].translation() - arm.linkPoses(q)[5].translation()) / 1e-6;
        }
        const Eigen::Vector3d step =
            j.transpose() *
            (j * j.transpose() + 1e-4 * Eigen::Matrix3d::Identity()).ldlt().solve(e);
        for (int k = 0; k < 3; ++k) q[k] = std::clamp(q[k] + step[k], lo[k], hi[k]);
      }
      const double err = (target - arm.linkPoses(q)[5].translation()).norm();
      if (err < best) {
        best = err;
        if (solution) *solution = q;
      }
    }
  }
  return best;
}

TEST(Figure1Arm, TheWristReachesAboveTheVAreaAndBsGroove) {
  const auto arm = figure1Arm();
  const Scene& scene = figure1();
  const AxisBox& v = scene.v_area;
  std::vector<Eigen::Vector3d> targets;
  for (int corner = 0; corner < 8; ++corner) {
    targets.emplace_back((corner & 1) ? v.max.x() : v.min.x(), (corner & 2) ? v.max.y() : v.min.y(),
                         ((corner & 4) ? v.max.z() : v.min.z()) + 0.25);
  }
  targets.push_back(v.center() + Eigen::Vector3d(0, 0, 0.25));
  // B's groove runs 80 mm along x of B's frame, 16.8 mm wide, from B's origin.
  const Pose b = scene.body("B").pose;
  for (double x : {0.0, 0.04, 0.08}) {
    for (double y : {0.0, 0.0168}) targets.push_back(b * Eigen::Vector3d(x, y, 0.25));
  }
  for (const auto& t : targets) {
    Eigen::VectorXd q;
    EXPECT_LT(reachWrist(*arm, t, &q), 1e-6) << t.transpose();
  }
  // And the check can fail: 1 m beyond the V-area is out of reach.
  EXPECT_GT(reachWrist(*arm, v.max + Eigen::Vector3d(1.0, 0, 0), nullptr), 0.1);
}

/// tool0 pose that puts the gripper's grip point at `point`, approaching straight down, the
/// jaws closing along (cos yaw, sin yaw, 0).
Pose downGrasp(const Gripper& gripper, const Eigen::Vector3d& point, double yaw) {
  const Eigen::Vector3d y(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d z(0.0, 0.0, -1.0);
  Pose grip = Pose::Identity();
  grip.linear().col(0) = y.cross(z);
  grip.linear().col(1) = y;
  grip.linear().col(2) = z;
  grip.translation() = point;
  return grip * gripper.gripPointInTool().inverse(Eigen::Isometry);
}

TEST(Figure1Arm, TheGripperReachesDownOverTheVAreaTheRegraspAreaAndB) {
  const auto arm = figure1Arm();
  const Scene& scene = figure1();
  const Gripper gripper(scene.gripper);
  const auto ik = IkSolver::create(arm);
  EXPECT_EQ(ik->kind(), IkKind::SphericalWrist) << ik->description();
  std::vector<Eigen::Vector3d> points;
  for (const AxisBox* area : {&scene.v_area, &scene.regrasp_area}) {
    for (double fx : {0.0, 0.5, 1.0}) {
      for (double fy : {0.0, 0.5, 1.0}) {
        points.emplace_back(area->min.x() + fx * area->size().x(),
                            area->min.y() + fy * area->size().y(), 0.03);
      }
    }
  }
  const Pose b = scene.body("B").pose;
  for (double x : {0.0, 0.04, 0.08}) points.push_back(b * Eigen::Vector3d(x, 0.008, 0.028));
  for (const auto& p : points) {
    for (double yaw : {0.0, M_PI / 4, M_PI / 2, 3 * M_PI / 4}) {
      const Pose tool = downGrasp(gripper, p, yaw);
      const IkSolutions sols = ik->solve(tool);
      ASSERT_TRUE(sols.ok()) << p.transpose() << " yaw " << yaw << ": " << sols.reason;
      for (const auto& q : sols.solutions) {
        EXPECT_TRUE(arm->withinLimits(q));
        EXPECT_TRUE(arm->toolPose(q).isApprox(tool, 1e-9));
      }
    }
  }
}

}  // namespace
}  // namespace handey
