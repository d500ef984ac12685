// The parallel-jaw grasp planner: candidates per convex edge, opposite faces and mutual
// visibility, widths against the opening, the grasping range, the IK hook, sorting, bad input.

#include "core/planning/grasp_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <set>

#include "core/collision/mesh_collision.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/robot/gripper.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

PolyhedronPtr cube(double side) {
  return std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d::Constant(side)));
}

PolyhedronPtr model(const std::string& relative) {
  return std::make_shared<const Polyhedron>(Polyhedron::loadMesh(test::modelPath(relative)));
}

GraspRequest requestFor(PolyhedronPtr part) {
  GraspRequest request;
  request.part = std::move(part);
  request.gripper.opening_max = 0.08;
  return request;
}

// Independent of the planner's polygon code: winding number of the loops about p, in the
// plane of the face (outer loop counter-clockwise about the normal, holes clockwise).
bool insideFace(const Face& face, const Eigen::Vector3d& p) {
  const Eigen::Vector3d& n = face.normal;
  double winding = 0.0;
  for (const Loop& loop : face.outline) {
    for (size_t i = 0; i < loop.size(); ++i) {
      const Eigen::Vector3d a = loop[i] - p;
      const Eigen::Vector3d b = loop[(i + 1) % loop.size()] - p;
      winding += std::atan2(n.dot(a.cross(b)), a.dot(b) - n.dot(a) * n.dot(b));
    }
  }
  return std::abs(winding) > M_PI;  // 2 pi inside, 0 outside
}

std::array<Eigen::Vector3d, 4> padCorners(const Grasp& grasp, const GripperSpec& gripper,
                                          double shrink) {
  const Eigen::Vector3d across = grasp.axis.cross(grasp.approach).normalized();
  // The pad the grasp says it has: the finger's width or less, its depth maybe cut at the edge.
  EXPECT_LE(grasp.pad_width, gripper.finger.x() + 1e-9);
  EXPECT_GE(grasp.pad_width, std::min(gripper.finger.x(), kMinPadWidth) - 1e-6);
  const double hw = 0.5 * grasp.pad_width - shrink;
  const double hi = grasp.pad_hi - shrink, lo = grasp.pad_lo + shrink;
  return {grasp.point + hi * grasp.approach + hw * across,
          grasp.point + hi * grasp.approach - hw * across,
          grasp.point + lo * grasp.approach + hw * across,
          grasp.point + lo * grasp.approach - hw * across};
}

// What a valid grasp must satisfy, checked from the model alone.
void expectGeometricallyValid(const Polyhedron& part, const Grasp& grasp,
                              const GripperSpec& gripper) {
  SCOPED_TRACE("edge " + std::to_string(grasp.edge) + " face " + std::to_string(grasp.face));
  ASSERT_GE(grasp.opposite_face, 0);
  const Face& face = part.faces()[static_cast<size_t>(grasp.face)];
  const Face& other = part.faces()[static_cast<size_t>(grasp.opposite_face)];
  EXPECT_LT(face.normal.dot(other.normal), -0.9999);
  EXPECT_NEAR(face.normal.dot(grasp.point), face.offset, 1e-9);
  EXPECT_NEAR(grasp.approach.dot(face.normal), 0.0, 1e-9);
  EXPECT_NEAR(grasp.width, face.offset + other.offset, 1e-6);
  EXPECT_LE(grasp.width, gripper.opening_max);
  EXPECT_GE(grasp.width, gripper.opening_min);
  EXPECT_FALSE(grasp.range.empty());
  for (const Eigen::Vector3d& corner : padCorners(grasp, gripper, 1e-6)) {
    EXPECT_TRUE(insideFace(face, corner));
    const Eigen::Vector3d below = corner + grasp.width * grasp.axis;
    EXPECT_NEAR(other.normal.dot(below), other.offset, 1e-5);
    EXPECT_TRUE(insideFace(other, below));
  }
}

// A face behind this one whose normal is within `angle` of the opposite.
bool hasAntiparallelFace(const Polyhedron& part, int face_index, double angle) {
  const Face& face = part.faces()[static_cast<size_t>(face_index)];
  for (const Face& other : part.faces()) {
    if (other.normal.dot(face.normal) < -std::cos(angle) && face.offset + other.offset > 1e-9) {
      return true;
    }
  }
  return false;
}

// The gripper boxes at the grasp (fingers 0.5 mm thinner on their inner side), in the world.
bool gripperHitsPart(const GraspRequest& request, const Grasp& grasp, double theta) {
  const Gripper gripper(request.gripper);
  const Pose g = request.part_pose * grasp.gripperPose(theta, request.gripper);
  for (int i = 0; i < 4; ++i) {
    Eigen::Vector3d size = gripper.boxSize(i);
    Pose pose = gripper.boxPose(i, grasp.width);
    if (i == Gripper::kFingerLeft || i == Gripper::kFingerRight) {
      size.y() -= 0.0005;
      pose.translation().y() += (i == Gripper::kFingerLeft ? 0.00025 : -0.00025);
    }
    if (meshesCollide(Polyhedron::box(size), g * pose, *request.part, request.part_pose)) {
      return true;
    }
  }
  return false;
}

TEST(GraspPlanner, CubeGivesTwoValidGraspsPerEdge) {
  GraspRequest request = requestFor(cube(0.04));
  request.edge_offset = 0.014;
  const GraspReport report = planGrasps(request);
  ASSERT_EQ(report.grasps.size(), 24u);
  EXPECT_EQ(report.valid_count, 24);
  std::set<std::pair<int, int>> seen;
  for (const Grasp& grasp : report.grasps) {
    EXPECT_TRUE(grasp.valid) << toString(grasp.reason) << " " << grasp.detail;
    EXPECT_NEAR(grasp.width, 0.04, 1e-9);
    const Edge& edge = request.part->edges()[static_cast<size_t>(grasp.edge)];
    EXPECT_TRUE(grasp.face == edge.face_a || grasp.face == edge.face_b);
    seen.insert({grasp.edge, grasp.face});
    // Distance from the edge line: the requested offset; the approach points away from it.
    const Eigen::Vector3d dir = (edge.p1 - edge.p0).normalized();
    const Eigen::Vector3d rel = grasp.point - edge.p0;
    EXPECT_NEAR((rel - rel.dot(dir) * dir).norm(), 0.014, 1e-9);
    EXPECT_GT(rel.dot(grasp.approach), 0.0);
    EXPECT_NEAR(grasp.approach.dot(dir), 0.0, 1e-9);
    expectGeometricallyValid(*request.part, grasp, request.gripper);
  }
  EXPECT_EQ(seen.size(), 24u);  // both faces of every edge
}

// Along the edge: on a box 70 x 40 x 30 mm, the 70 mm edges also give candidates moved toward
// either end by as much as keeps the finger a tenth of the grip depth from the end (with a
// finger 20 mm wide and a grip depth of 25 mm: 35 - 10 - 2.5 = 22.5 mm); the 40 and 30 mm
// edges are too short to move by the finger's half width, and keep their one candidate. Every
// candidate is geometrically valid.
TEST(GraspPlanner, AlongEdgeMovesThePointTowardEitherEndOfALongEdge) {
  GraspRequest request = requestFor(
      std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d(0.07, 0.04, 0.03))));
  const GraspReport plain = planGrasps(request);
  request.along_edge = true;
  const GraspReport moved = planGrasps(request);
  const long shift = std::lround(
      (0.035 - 0.5 * request.gripper.finger.x() - 0.1 * request.gripper.grip_depth) * 1e6);
  ASSERT_EQ(shift, 22500);
  std::map<std::pair<int, int>, std::set<long>> shifts;  // (edge, face) -> shifts (um)
  for (const Grasp& g : moved.grasps) {
    shifts[{g.edge, g.face}].insert(std::lround(g.along_edge * 1e6));
    const Edge& edge = request.part->edges()[static_cast<size_t>(g.edge)];
    const Eigen::Vector3d middle = 0.5 * (edge.p0 + edge.p1);
    const Eigen::Vector3d dir = (edge.p1 - edge.p0).normalized();
    EXPECT_NEAR((g.point - middle).dot(dir), g.along_edge, 1e-9);
    if (g.valid) expectGeometricallyValid(*request.part, g, request.gripper);
  }
  int long_edges = 0;
  for (const auto& [key, set] : shifts) {
    const Edge& edge = request.part->edges()[static_cast<size_t>(key.first)];
    if (edge.length() > 0.06) {
      ++long_edges;
      EXPECT_EQ(set, (std::set<long>{-shift, 0, shift})) << "edge " << key.first;
    } else {
      EXPECT_EQ(set, (std::set<long>{0})) << "edge " << key.first;
    }
  }
  EXPECT_EQ(long_edges, 8);  // 4 edges of 70 mm, both faces of each
  EXPECT_GT(moved.valid_count, plain.valid_count);
}

// The pad turns with the gripper: 13 mm from the edge, a pad 30 mm wide and 25 mm deep fits on
// the face at theta = 0 (12.5 mm of it towards the edge) but not turned a quarter (15 mm).
TEST(GraspPlanner, RangeKeepsOnlyRotationsWhereTheTurnedPadFits) {
  GraspRequest request = requestFor(cube(0.04));
  request.gripper.finger.x() = 0.03;
  request.edge_offset = 0.013;
  const GraspReport report = planGrasps(request);
  ASSERT_EQ(report.valid_count, 24);
  for (int i = 0; i < report.valid_count; ++i) {
    const Grasp& g = report.grasps[static_cast<size_t>(i)];
    auto inRange = [&](double theta) {
      return std::any_of(g.range.begin(), g.range.end(),
                         [&](const AngleInterval& a) { return a.contains(theta); });
    };
    EXPECT_TRUE(inRange(0.0));
    EXPECT_FALSE(inRange(M_PI / 2));
    EXPECT_FALSE(inRange(-M_PI / 2));
    EXPECT_LT(g.rangeSize(), 2.0 * M_PI - 0.5);
  }
}

TEST(GraspPlanner, GraspsToTryAreTheFirstValidOnesInOrder) {
  const GraspReport report = planGrasps(requestFor(cube(0.04)));
  const std::vector<Grasp> tries = graspsToTry(report);
  ASSERT_EQ(tries.size(), static_cast<size_t>(kGraspTries));
  for (size_t k = 0; k < tries.size(); ++k) {
    EXPECT_TRUE(tries[k].valid);
    EXPECT_EQ(tries[k].edge, report.grasps[k].edge);
    EXPECT_EQ(tries[k].face, report.grasps[k].face);
  }
  EXPECT_EQ(graspsToTry(report, 100).size(), static_cast<size_t>(report.valid_count));
  GraspReport none = report;
  for (Grasp& g : none.grasps) g.valid = false;
  EXPECT_TRUE(graspsToTry(none).empty());
}

TEST(GraspPlanner, DefaultOffsetIsSixTenthsOfTheGripDepth) {
  const GraspRequest request = requestFor(cube(0.04));
  const GraspReport report = planGrasps(request);
  ASSERT_FALSE(report.grasps.empty());
  const Grasp& grasp = report.grasps.front();
  const Edge& edge = request.part->edges()[static_cast<size_t>(grasp.edge)];
  const Eigen::Vector3d mid = 0.5 * (edge.p0 + edge.p1);
  EXPECT_NEAR((grasp.point - mid).norm(), 0.6 * request.gripper.grip_depth, 1e-9);
}

TEST(GraspPlanner, RangeIsFreeInsideAndBlockedOutside) {
  GraspRequest request = requestFor(cube(0.04));
  // Grasping point 20 mm from the edge: at theta = 0 the cross-piece (25 mm behind the grip
  // point) is 5 mm clear of the part; turned by 45 degrees it cuts the part's corner (28 mm
  // from the axis).
  request.edge_offset = 0.02;
  const GraspReport report = planGrasps(request);
  int blocked_somewhere = 0;
  for (const Grasp& grasp : report.grasps) {
    ASSERT_TRUE(grasp.valid);
    EXPECT_TRUE(std::any_of(grasp.range.begin(), grasp.range.end(),
                            [&](const AngleInterval& i) { return i.contains(grasp.theta); }));
    EXPECT_FALSE(gripperHitsPart(request, grasp, grasp.theta));
    for (const AngleInterval& interval : grasp.range) {
      EXPECT_FALSE(gripperHitsPart(request, grasp, interval.lo));
      EXPECT_FALSE(gripperHitsPart(request, grasp, interval.hi));
      EXPECT_FALSE(gripperHitsPart(request, grasp, 0.5 * (interval.lo + interval.hi)));
    }
    EXPECT_LT(grasp.rangeSize(), 2.0 * M_PI - 0.1);
    const bool hit = gripperHitsPart(request, grasp, M_PI / 4);
    EXPECT_TRUE(hit);
    for (const AngleInterval& interval : grasp.range) {
      EXPECT_FALSE(hit && interval.contains(M_PI / 4));
    }
    blocked_somewhere += hit ? 1 : 0;
  }
  EXPECT_EQ(blocked_somewhere, 24);
}

// The coarse windows (inflated / shrunk gripper) must give exactly the samples a test of
// every sample gives.
TEST(GraspPlanner, RangeMatchesSampleBySampleCheck) {
  GraspRequest request = requestFor(model("parts/l_bracket.stl"));
  request.range_step = 3.0 * M_PI / 180.0;
  const GraspReport report = planGrasps(request);
  ASSERT_GT(report.valid_count, 0);
  int free_samples = 0, blocked_samples = 0;
  for (int i = 0; i < report.valid_count; ++i) {
    const Grasp& grasp = report.grasps[static_cast<size_t>(i)];
    for (int k = 0; k < 120; ++k) {
      const double theta = -M_PI + k * request.range_step;
      const bool in_range = std::any_of(grasp.range.begin(), grasp.range.end(),
                                        [&](const AngleInterval& a) { return a.contains(theta); });
      const bool hit = gripperHitsPart(request, grasp, theta);
      // The range is free of collision; a free rotation may still be left out where the turned
      // finger pad leaves a face.
      if (in_range) {
        EXPECT_FALSE(hit) << "edge " << grasp.edge << " face " << grasp.face << " theta " << theta;
      }
      (hit ? blocked_samples : free_samples) += 1;
    }
  }
  EXPECT_GT(free_samples, 0);
  EXPECT_GT(blocked_samples, 0);
}

TEST(GraspPlanner, BigCubeIsTooWide) {
  const GraspReport report = planGrasps(requestFor(cube(0.1)));
  ASSERT_EQ(report.grasps.size(), 24u);
  EXPECT_EQ(report.valid_count, 0);
  for (const Grasp& grasp : report.grasps) {
    EXPECT_EQ(grasp.reason, GraspRejection::TooWide);
    EXPECT_STREQ(toString(grasp.reason), "too wide");
    EXPECT_NEAR(grasp.width, 0.1, 1e-9);
  }
}

TEST(GraspPlanner, ThinPlateIsTooNarrow) {
  GraspRequest request =
      requestFor(std::make_shared<const Polyhedron>(Polyhedron::box({0.06, 0.06, 0.004})));
  request.gripper.opening_min = 0.01;
  const GraspReport report = planGrasps(request);
  int narrow = 0;
  for (const Grasp& grasp : report.grasps) {
    if (grasp.reason == GraspRejection::TooNarrow) {
      ++narrow;
      EXPECT_NEAR(grasp.width, 0.004, 1e-9);
    }
  }
  // The plate's two big faces, four edges each; the thin rims cannot hold the pad.
  EXPECT_EQ(narrow, 8);
}

// The planner takes normals within 3 mrad of opposite as parallel; the checks leave a margin
// on either side of that tolerance.
void expectReasonsMatchFaces(const Polyhedron& part, const GraspReport& report) {
  for (const Grasp& grasp : report.grasps) {
    if (hasAntiparallelFace(part, grasp.face, 1e-3)) {
      EXPECT_NE(grasp.reason, GraspRejection::NoOppositeFace) << "face " << grasp.face;
    }
    if (!hasAntiparallelFace(part, grasp.face, 4e-3)) {
      EXPECT_EQ(grasp.reason, GraspRejection::NoOppositeFace) << "face " << grasp.face;
    }
    if (grasp.reason == GraspRejection::NoOppositeFace) {
      EXPECT_EQ(grasp.opposite_face, -1);
    }
  }
}

// A pad said to leave its face has a point (of a 9 x 9 grid over it) outside the face.
void expectPadReallyLeaves(const Polyhedron& part, const Grasp& grasp, const GripperSpec& gripper) {
  if (grasp.detail.find("leaves face") == std::string::npos) return;
  const Face& face = part.faces()[static_cast<size_t>(grasp.face)];
  const Eigen::Vector3d across = grasp.axis.cross(grasp.approach).normalized();
  bool outside = false;
  for (int i = 0; i <= 8 && !outside; ++i) {
    for (int j = 0; j <= 8 && !outside; ++j) {
      const Eigen::Vector3d p = grasp.point +
                                (i / 8.0 - 0.5) * 0.999 * gripper.grip_depth * grasp.approach +
                                (j / 8.0 - 0.5) * 0.999 * gripper.finger.x() * across;
      outside = !insideFace(face, p);
    }
  }
  EXPECT_TRUE(outside) << "edge " << grasp.edge << " face " << grasp.face;
}

TEST(GraspPlanner, WedgeRampHasNoOppositeFace) {
  const GraspRequest request = requestFor(model("parts/wedge.stl"));
  const Polyhedron& part = *request.part;
  const GraspReport report = planGrasps(request);
  std::map<GraspRejection, int> reasons;
  for (const Grasp& grasp : report.grasps) ++reasons[grasp.reason];
  expectReasonsMatchFaces(part, report);
  // The ramp (normal tilted up and toward +x) has no parallel face.
  int ramp_candidates = 0;
  for (const Grasp& grasp : report.grasps) {
    const Eigen::Vector3d& n = part.faces()[static_cast<size_t>(grasp.face)].normal;
    if (n.z() > 0.1 && n.x() > 0.1) {
      ++ramp_candidates;
      EXPECT_EQ(grasp.reason, GraspRejection::NoOppositeFace);
      EXPECT_STREQ(toString(grasp.reason), "no opposite face");
    }
  }
  EXPECT_EQ(ramp_candidates, 4);  // one per convex edge around the ramp
  // The 30 mm back face's pad does not project into the 10 mm end face.
  EXPECT_GT(reasons[GraspRejection::NoMutualVisibility], 0);
  EXPECT_GT(report.valid_count, 0);
  for (int i = 0; i < report.valid_count; ++i) {
    expectGeometricallyValid(part, report.grasps[static_cast<size_t>(i)], request.gripper);
  }
}

TEST(GraspPlanner, LBracketRejectsWhatDoesNotFit) {
  const GraspRequest request = requestFor(model("parts/l_bracket.stl"));
  const Polyhedron& part = *request.part;
  const GraspReport report = planGrasps(request);
  std::map<GraspRejection, int> reasons;
  for (const Grasp& grasp : report.grasps) ++reasons[grasp.reason];
  expectReasonsMatchFaces(part, report);
  int convex = 0;
  for (const Edge& edge : part.edges()) convex += edge.convex ? 1 : 0;
  EXPECT_EQ(static_cast<int>(report.grasps.size()), 2 * convex);
  EXPECT_GT(reasons[GraspRejection::NoMutualVisibility], 0);  // the 8 mm plate ends
  EXPECT_GT(report.valid_count, 0);
  for (int i = 0; i < report.valid_count; ++i) {
    expectGeometricallyValid(part, report.grasps[static_cast<size_t>(i)], request.gripper);
  }
  for (size_t i = 0; i < report.grasps.size(); ++i) {
    EXPECT_EQ(report.grasps[i].valid, static_cast<int>(i) < report.valid_count);
  }
}

void checkRealPart(const std::string& path) {
  // The trimesh parts are in inches (angle block 34 mm, idler riser 75 mm); a gripper with
  // 10 mm fingers and a 12 mm grip suits them.
  GraspRequest request =
      requestFor(std::make_shared<const Polyhedron>(Polyhedron::loadMesh(path, 0.0254)));
  request.gripper.opening_max = 0.1;
  request.gripper.finger = Eigen::Vector3d(0.01, 0.008, 0.03);
  request.gripper.grip_depth = 0.012;
  request.range_step = 4.0 * M_PI / 180.0;
  const GraspReport report = planGrasps(request);
  ASSERT_FALSE(report.grasps.empty());
  EXPECT_GT(report.valid_count, 0);
  expectReasonsMatchFaces(*request.part, report);
  for (int i = 0; i < report.valid_count; ++i) {
    const Grasp& grasp = report.grasps[static_cast<size_t>(i)];
    EXPECT_TRUE(grasp.valid);
    expectGeometricallyValid(*request.part, grasp, request.gripper);
    EXPECT_FALSE(gripperHitsPart(request, grasp, grasp.theta));
  }
  for (size_t i = static_cast<size_t>(report.valid_count); i < report.grasps.size(); ++i) {
    EXPECT_FALSE(report.grasps[i].valid);
    EXPECT_NE(report.grasps[i].reason, GraspRejection::None);
    expectPadReallyLeaves(*request.part, report.grasps[i], request.gripper);
  }
}

TEST(GraspPlanner, AngleBlockGraspsAreGeometricallyValid) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/angle_block.STL");
  checkRealPart(path);
}

TEST(GraspPlanner, IdlerRiserGraspsAreGeometricallyValid) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/idler_riser.STL");
  checkRealPart(path);
}

// A 40 mm cube resting on a table. Whatever grips the bottom face has a finger in the table
// at every rotation; so has a side grasp from a bottom edge (its grip point 15 mm up, the
// 30 mm cross-piece reaches the table wherever the fingers clear it).
GraspRequest cubeOnTable() {
  GraspRequest request = requestFor(cube(0.04));
  request.part_pose = Pose(Eigen::Translation3d(0.1, 0.0, 0.02));
  request.obstacles.push_back(
      {"table", std::make_shared<const Polyhedron>(Polyhedron::box({0.6, 0.6, 0.02})),
       Pose(Eigen::Translation3d(0.0, 0.0, -0.01))});
  return request;
}

TEST(GraspPlanner, TableEmptiesTheRangeOfBottomGrasps) {
  const GraspRequest request = cubeOnTable();
  const GraspReport report = planGrasps(request);
  ASSERT_EQ(report.grasps.size(), 24u);
  int blocked = 0;
  for (const Grasp& grasp : report.grasps) {
    // The part's axes are the world's here.
    if (std::abs(grasp.axis.z()) > 0.5 || grasp.approach.z() > 0.5) {
      ++blocked;
      EXPECT_EQ(grasp.reason, GraspRejection::RangeEmpty);
      EXPECT_STREQ(toString(grasp.reason), "range empty");
      EXPECT_EQ(grasp.detail, "table");
      EXPECT_TRUE(grasp.range.empty());
    } else {
      EXPECT_TRUE(grasp.valid) << toString(grasp.reason) << " " << grasp.detail;
    }
  }
  EXPECT_EQ(blocked, 12);  // top and bottom faces (4 edges each), side faces' bottom edges
  EXPECT_EQ(report.valid_count, 12);
}

TEST(GraspPlanner, ValidGraspsAreSortedByVerticalApproach) {
  const GraspReport report = planGrasps(cubeOnTable());
  ASSERT_GT(report.valid_count, 1);
  for (int i = 1; i < report.valid_count; ++i) {
    EXPECT_LE(report.grasps[static_cast<size_t>(i - 1)].approach_z,
              report.grasps[static_cast<size_t>(i)].approach_z);
  }
  // Side faces gripped from their top edge come straight down.
  EXPECT_NEAR(report.grasps.front().approach_z, -1.0, 1e-9);
  const Pose g = cubeOnTable().part_pose * report.grasps.front().gripperPose(
                                               report.grasps.front().theta, cubeOnTable().gripper);
  EXPECT_NEAR(g.linear().col(2).z(), -1.0, 1e-9);
}

TEST(GraspPlanner, IkHookRejects) {
  GraspRequest request = cubeOnTable();
  int calls = 0;
  request.reachable = [&calls](const Pose&) {
    ++calls;
    return false;
  };
  const GraspReport report = planGrasps(request);
  EXPECT_EQ(report.valid_count, 0);
  EXPECT_GT(calls, 0);
  int no_ik = 0;
  for (const Grasp& grasp : report.grasps) {
    if (grasp.reason == GraspRejection::NoIk) {
      ++no_ik;
      EXPECT_STREQ(toString(grasp.reason), "no IK");
    }
  }
  EXPECT_EQ(no_ik, 12);
}

TEST(GraspPlanner, IkHookChoosesTheRotation) {
  GraspRequest request = cubeOnTable();
  // Only approaches tilted at least 30 degrees off vertical, coming from +x.
  request.reachable = [](const Pose& g) {
    const Eigen::Vector3d z = g.linear().col(2);
    return z.z() > -std::cos(M_PI / 6) && z.x() < -0.2;
  };
  const GraspReport report = planGrasps(request);
  ASSERT_GT(report.valid_count, 0);
  for (int i = 0; i < report.valid_count; ++i) {
    const Grasp& grasp = report.grasps[static_cast<size_t>(i)];
    const Pose g = request.part_pose * grasp.gripperPose(grasp.theta, request.gripper);
    EXPECT_TRUE(request.reachable(g));
  }
  EXPECT_LT(report.valid_count, 12);
}

TEST(GraspPlanner, IntervalThroughPiContainsBothSides) {
  const AngleInterval wrapping{3.0, 3.5};  // from 3.0 rad through pi to 3.5 - 2 pi
  EXPECT_TRUE(wrapping.contains(3.1));
  EXPECT_TRUE(wrapping.contains(-3.0));
  EXPECT_FALSE(wrapping.contains(-2.7));
  EXPECT_FALSE(wrapping.contains(0.0));
  const AngleInterval plain{-0.5, 0.5};
  EXPECT_TRUE(plain.contains(0.2 + 2.0 * M_PI));
  EXPECT_FALSE(plain.contains(0.6));
}

TEST(GraspPlanner, BadInputThrows) {
  GraspRequest request = requestFor(cube(0.04));
  request.part = nullptr;
  EXPECT_THROW(planGrasps(request), ContractViolation) << "a caller's bug, not bad input";

  const std::vector<Eigen::Vector3d> vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  request.part = std::make_shared<const Polyhedron>(
      Polyhedron::fromTriangles(vertices, {Eigen::Vector3i(0, 1, 2)}, "open.stl"));
  test::expectError([&] { planGrasps(request); }, "open.stl", "part", "closed");

  request = requestFor(cube(0.04));
  request.gripper.opening_max = 0.0;
  test::expectError([&] { planGrasps(request); }, "", "gripper.opening", "0");

  request = requestFor(cube(0.04));
  request.part_pose.translation().x() = std::nan("");
  EXPECT_THROW(planGrasps(request), InputError);

  request = requestFor(cube(0.04));
  request.range_step = 0.0;
  test::expectError([&] { planGrasps(request); }, "", "range_step", "0");

  request = requestFor(cube(0.04));
  request.obstacles.push_back({"ghost", nullptr, Pose::Identity()});
  test::expectError([&] { planGrasps(request); }, "", "obstacles[0]", "ghost");
}

}  // namespace
}  // namespace handey
