#include "core/planning/approach_planner.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "core/common/error.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/robot/gripper.hpp"
#include "core/world/scene_file.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

Scene figure1() { return loadScene(test::modelPath("scenes/figure1.scene.json")); }

// A grasp from straight above: approach (z of G) down, closing along world y turned by yaw.
Pose topGrasp(const Eigen::Vector3d& at, double yaw) {
  Pose g = Pose::Identity();
  g.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
  g.translation() = at;
  return g;
}

// Exact smallest distance from the gripper's four boxes, along the path, to the points.
double exactClearance(const ApproachRequest& rq, const ApproachReport& report) {
  const Gripper gripper(rq.gripper);
  const auto boxes = gripper.boxes(rq.opening);
  const Pose grip_inverse = gripper.gripPoint().inverse();
  double best = std::numeric_limits<double>::infinity();
  for (const Pose& grip : report.path) {
    const Pose g = grip * grip_inverse;
    for (const GripperBox& b : boxes) {
      const Pose to_box = (g * b.pose).inverse();
      const Eigen::Vector3d half = 0.5 * b.size;
      for (const Eigen::Vector3d& q : rq.points) {
        const Eigen::Vector3d l = to_box * q;
        best = std::min(best, (l.cwiseAbs() - half).cwiseMax(0.0).norm());
      }
    }
  }
  return best;
}

// Points on the faces of a box (a stand-in for what a range finder sees of an object).
void addBoxPoints(std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi, double spacing = 0.002) {
  for (double x = lo.x(); x <= hi.x() + 1e-9; x += spacing)
    for (double y = lo.y(); y <= hi.y() + 1e-9; y += spacing)
      for (double z = lo.z(); z <= hi.z() + 1e-9; z += spacing) {
        const bool face = std::abs(x - lo.x()) < 1e-9 || std::abs(x - hi.x()) < 1e-9 ||
                          std::abs(y - lo.y()) < 1e-9 || std::abs(y - hi.y()) < 1e-9 ||
                          std::abs(z - lo.z()) < 1e-9 || std::abs(z - hi.z()) < 1e-9;
        if (face) points.emplace_back(x, y, z);
      }
}

ApproachRequest basicRequest() {
  ApproachRequest rq;
  rq.gripper = figure1().gripper;
  rq.opening = 0.05;
  rq.grasp = topGrasp({0.5, 0.0, 0.10}, 0.0);
  rq.retreat = 0.15;
  return rq;
}

TEST(ApproachPlanner, FreeSpaceGivesTheStraightApproach) {
  const ApproachRequest rq = basicRequest();
  const ApproachReport r = planApproach(rq);
  ASSERT_TRUE(r.ok) << r.stage.reason;
  ASSERT_GE(r.path.size(), 2u);
  // From 15 cm above the grasp straight down to it.
  EXPECT_LT((r.path.front().translation() - Eigen::Vector3d(0.5, 0.0, 0.25)).norm(), 1e-9);
  EXPECT_LT((r.path.back().translation() - rq.grasp.translation()).norm(), 1e-9);
  EXPECT_TRUE(r.path.back().linear().isApprox(rq.grasp.linear(), 1e-9));
  for (const PlaneConfig& c : r.plane_path) {
    EXPECT_NEAR(c.x, 0.0, 1e-9);
    EXPECT_NEAR(c.theta, 0.0, 1e-9);
  }
  EXPECT_FALSE(r.trapped);
  EXPECT_EQ(r.obstacle_points, 0);
}

TEST(ApproachPlanner, StartsWhereTheApproachLeavesTheRegion) {
  ApproachRequest rq = basicRequest();
  rq.region.min = {0.3, -0.2, 0.0};
  rq.region.max = {0.7, 0.2, 0.2};
  const ApproachReport r = planApproach(rq);
  ASSERT_TRUE(r.ok) << r.stage.reason;
  EXPECT_NEAR(r.path.front().translation().z(), 0.2, 1e-9);  // the region's top
}

TEST(ApproachPlanner, GoesAroundABarAcrossTheApproach) {
  ApproachRequest rq = basicRequest();
  // A bar 2 cm wide (x) crossing the grasp plane (long in y) between the gripper at the grasp
  // (its flange 95 mm above the grip point) and at the start (15 cm higher).
  addBoxPoints(rq.points, {0.49, -0.10, 0.205}, {0.51, 0.10, 0.225});
  const ApproachReport r = planApproach(rq);
  ASSERT_TRUE(r.ok) << r.stage.reason;
  EXPECT_GT(r.obstacle_points, 0);
  double widest = 0.0;
  for (const PlaneConfig& c : r.plane_path) widest = std::max(widest, std::abs(c.x));
  // Around the bar: at least the fingers (2 cm wide) pass beside it, turned or not.
  EXPECT_GT(widest, 0.01 + 0.01 + rq.clearance);
  EXPECT_LT((r.path.back().translation() - rq.grasp.translation()).norm(), 1e-9);
  const double exact = exactClearance(rq, r);
  EXPECT_GE(exact, rq.clearance - 1e-4) << "exact clearance " << exact;
  EXPECT_NEAR(r.min_clearance, exact, 0.003);
}

TEST(ApproachPlanner, PointsBesideTheSlabsDoNotObstruct) {
  ApproachRequest rq = basicRequest();
  // The same bar, but 10 cm beside the grasp plane: outside every slab of the gripper.
  addBoxPoints(rq.points, {0.49, 0.10, 0.17}, {0.51, 0.20, 0.19});
  const ApproachReport r = planApproach(rq);
  ASSERT_TRUE(r.ok) << r.stage.reason;
  EXPECT_EQ(r.obstacle_points, 0);
  for (const PlaneConfig& c : r.plane_path) EXPECT_NEAR(c.x, 0.0, 1e-9);
}

TEST(ApproachPlanner, ReportsATrapItCannotLeave) {
  ApproachRequest rq = basicRequest();
  rq.max_escapes = 5;
  rq.retreat = 0.25;
  // A closed box around the gripper at the grasp: a lid above its flange, walls 10 cm to
  // either side, a floor below the finger tips.
  addBoxPoints(rq.points, {0.40, -0.10, 0.25}, {0.60, 0.10, 0.252});
  addBoxPoints(rq.points, {0.40, -0.10, 0.0}, {0.402, 0.10, 0.25});
  addBoxPoints(rq.points, {0.598, -0.10, 0.0}, {0.60, 0.10, 0.25});
  addBoxPoints(rq.points, {0.40, -0.10, 0.0}, {0.60, 0.10, 0.002});
  const ApproachReport r = planApproach(rq);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.trapped);
  EXPECT_EQ(r.escapes, rq.max_escapes);
  EXPECT_NE(r.stage.reason.find("local minimum"), std::string::npos) << r.stage.reason;
  EXPECT_TRUE(r.path.empty());
}

TEST(ApproachPlanner, AGraspInsideAnObstacleIsRefused) {
  ApproachRequest rq = basicRequest();
  // A point where the left finger will be.
  const Gripper gripper(rq.gripper);
  const Pose finger =
      rq.grasp * gripper.gripPoint().inverse() * gripper.boxPose(Gripper::kFingerLeft, rq.opening);
  rq.points.push_back(finger.translation());
  const ApproachReport r = planApproach(rq);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.stage.reason.find("at the grasp"), std::string::npos) << r.stage.reason;
  EXPECT_NE(r.stage.reason.find("fingers"), std::string::npos) << r.stage.reason;
}

TEST(ApproachPlanner, SameSeedSamePath) {
  ApproachRequest rq = basicRequest();
  addBoxPoints(rq.points, {0.49, -0.10, 0.205}, {0.51, 0.10, 0.225});
  const ApproachReport a = planApproach(rq), b = planApproach(rq);
  ASSERT_TRUE(a.ok && b.ok);
  ASSERT_EQ(a.path.size(), b.path.size());
  for (size_t k = 0; k < a.path.size(); ++k) EXPECT_TRUE(a.path[k].isApprox(b.path[k], 0.0));
}

// The case: part A among the Figure-1 clutter, seen by the simulated range finder,
// grasped from above by its two long sides (y = -12 mm and y = 28 mm of its frame).
TEST(ApproachPlanner, ReachesPartAInTheRenderedFigure1Map) {
  const Scene scene = figure1();
  RangeSimOptions sim;
  sim.seed = 4;
  const DepthMap map = renderDepth(scene, CameraModel::fromRangeFinder(scene.range_finder), sim);
  ApproachRequest rq;
  rq.gripper = scene.gripper;
  rq.points = depthMapPoints(map);
  ASSERT_GT(rq.points.size(), 100000u);
  const Pose a = scene.body("A").pose;
  // Centre of the sides in A's frame: x mid-length, y between the sides, z 30 mm up.
  const Eigen::Vector3d centre = a * Eigen::Vector3d(0.030, 0.008, 0.030);
  const double yaw = std::atan2(a.linear()(1, 0), a.linear()(0, 0));
  rq.grasp = topGrasp(centre, yaw);  // closing along A's y
  rq.opening = 0.040 + 0.012;        // A is 40 mm across its sides
  rq.region = scene.v_area;
  const ApproachReport r = planApproach(rq);
  ASSERT_TRUE(r.ok) << r.stage.reason;
  EXPECT_GT(r.obstacle_points, 100);
  EXPECT_LT((r.path.back().translation() - rq.grasp.translation()).norm(), 1e-9);
  EXPECT_NEAR(r.path.front().translation().z(), scene.v_area.max.z(), 1e-6);
  // Every depth point near the path (the rest is far away) at least the clearance away.
  ApproachRequest near = rq;
  near.points.clear();
  for (const Eigen::Vector3d& q : rq.points)
    if ((q - centre).norm() < 0.35) near.points.push_back(q);
  const double exact = exactClearance(near, r);
  EXPECT_GE(exact, rq.clearance - 1e-4) << "exact clearance " << exact;
}

TEST(ApproachPlanner, SurfacePointsOfABodyInsideABox) {
  const Polyhedron box = Polyhedron::box({0.1, 0.1, 0.1});
  Pose pose = Pose::Identity();
  pose.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  const Eigen::AlignedBox3d all(Eigen::Vector3d(0.9, -0.1, -0.1), Eigen::Vector3d(1.1, 0.1, 0.1));
  const std::vector<Eigen::Vector3d> pts = surfacePoints(box, pose, 0.005, all);
  ASSERT_GT(pts.size(), 6u * 20 * 20 / 2);
  for (const Eigen::Vector3d& p : pts) {
    const Eigen::Vector3d l = (p - pose.translation()).cwiseAbs();
    EXPECT_NEAR(l.maxCoeff(), 0.05, 1e-9);  // on the surface
  }
  // Only what lies inside the box asked for: the +x half.
  const Eigen::AlignedBox3d half(Eigen::Vector3d(1.0, -0.1, -0.1), Eigen::Vector3d(1.1, 0.1, 0.1));
  for (const Eigen::Vector3d& p : surfacePoints(box, pose, 0.005, half)) EXPECT_GE(p.x(), 1.0);
  EXPECT_THROW(surfacePoints(box, pose, 0.0, all), InputError);
}

TEST(ApproachPlanner, RejectsBadRequests) {
  ApproachRequest rq = basicRequest();
  rq.grasp.translation().x() = std::nan("");
  EXPECT_THROW(planApproach(rq), InputError);
  rq = basicRequest();
  rq.step = 0.0;
  EXPECT_THROW(planApproach(rq), InputError);
  rq = basicRequest();
  rq.influence = rq.clearance;
  EXPECT_THROW(planApproach(rq), InputError);
  rq = basicRequest();
  rq.points.push_back({0.5, std::nan(""), 0.1});
  EXPECT_THROW(planApproach(rq), InputError);
  rq = basicRequest();
  rq.gripper.opening_max = -1.0;
  EXPECT_THROW(planApproach(rq), InputError);
}

}  // namespace
}  // namespace handey
