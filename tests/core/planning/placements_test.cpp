#include "core/planning/placements.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/common/error.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Placements, ACubeHasSixStablePlacementsWithHalfItsSideAsMargin) {
  const Polyhedron cube = Polyhedron::box(Eigen::Vector3d::Constant(0.04));
  const std::vector<Placement> placements = computePlacements(cube, "cube");
  ASSERT_EQ(placements.size(), 6u);
  for (const Placement& p : placements) {
    EXPECT_TRUE(p.stable);
    EXPECT_NEAR(p.margin, 0.02, 1e-9);
    EXPECT_NEAR(p.com_height, 0.02, 1e-9);
    EXPECT_NEAR(p.area, 0.0016, 1e-9);
    ASSERT_EQ(p.touching_faces.size(), 1u);
    // The face touching the table is the one whose normal is the placement's.
    EXPECT_GT(cube.faces()[static_cast<size_t>(p.touching_faces[0])].normal.dot(p.normal), 0.999);
  }
  EXPECT_EQ(stablePlacements(cube).size(), 6u);
}

// A parallelogram leaning to the right, extruded: resting on its short bottom or top side the
// centre of mass lies 5 cm beyond the edge and it tips over.
Polyhedron leaningPrism() {
  return Polyhedron::extrudedPolygon({{0.0, 0.0}, {0.1, 0.0}, {0.3, 0.1}, {0.2, 0.1}}, 0.05);
}

TEST(Placements, APlacementWhoseCentreOfMassFallsOutsideItsFaceIsUnstable) {
  const std::vector<Placement> placements = computePlacements(leaningPrism(), "leaning");
  ASSERT_EQ(placements.size(), 6u);
  int unstable = 0;
  for (const Placement& p : placements) {
    if (p.stable) {
      EXPECT_GT(p.margin, 0.0);
      continue;
    }
    ++unstable;
    EXPECT_NEAR(std::abs(p.normal.y()), 1.0, 1e-9);  // the short sides, y = 0 and y = 0.1
    EXPECT_NEAR(p.margin, -0.05, 1e-9);
  }
  EXPECT_EQ(unstable, 2);
  // Stable ones first, by decreasing margin.
  for (size_t k = 1; k < placements.size(); ++k) {
    if (placements[k - 1].stable == placements[k].stable) {
      EXPECT_LE(placements[k].margin, placements[k - 1].margin + 1e-12);
    }
    EXPECT_FALSE(!placements[k - 1].stable && placements[k].stable);
    EXPECT_EQ(placements[k].index, static_cast<int>(k));
  }
  EXPECT_EQ(stablePlacements(leaningPrism()).size(), 4u);
}

TEST(Placements, OnTableRestsTheFaceOnTheTableWithTheCentreOfMassAboveTheSpot) {
  const Polyhedron part = leaningPrism();
  for (const Placement& p : computePlacements(part)) {
    for (const double phi : {0.0, 1.0, 4.0}) {
      const Eigen::Vector3d spot(0.3, -0.4, 0.02);
      const Pose pose = placementPose(p, phi, spot);
      double lowest = 1e9;
      for (const Eigen::Vector3d& v : part.vertices()) lowest = std::min(lowest, (pose * v).z());
      EXPECT_NEAR(lowest, spot.z(), 1e-9);
      const Eigen::Vector3d com = pose * part.centerOfMass();
      EXPECT_NEAR(com.x(), spot.x(), 1e-9);
      EXPECT_NEAR(com.y(), spot.y(), 1e-9);
      EXPECT_NEAR(com.z() - spot.z(), p.com_height, 1e-9);
      EXPECT_TRUE((pose.linear() * p.normal).isApprox(-Eigen::Vector3d::UnitZ(), 1e-9));
      // phi turns about the vertical.
      const Pose turned = p.onTable(phi);
      const Pose base = p.onTable(0.0);
      EXPECT_TRUE(turned.linear().isApprox(
          Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()).toRotationMatrix() * base.linear(),
          1e-9));
    }
  }
}

TEST(Placements, ACentreOfMassOutsideTheHullIsAnInconsistentMesh) {
  // Two cubes, the smaller one inside out: the signed volume stays positive but the centre
  // of mass lands far outside both.
  const Polyhedron big = Polyhedron::box(Eigen::Vector3d::Constant(1.0));
  const Polyhedron small = Polyhedron::box(Eigen::Vector3d::Constant(0.9));
  std::vector<Eigen::Vector3d> vertices = big.vertices();
  std::vector<Eigen::Vector3i> triangles = big.triangles();
  const int base = static_cast<int>(vertices.size());
  for (const Eigen::Vector3d& v : small.vertices())
    vertices.push_back(v + Eigen::Vector3d(3, 0, 0));
  for (const Eigen::Vector3i& t : small.triangles()) {
    triangles.emplace_back(base + t[0], base + t[2], base + t[1]);
  }
  const Polyhedron odd = Polyhedron::fromTriangles(vertices, triangles, "odd.stl");
  ASSERT_TRUE(odd.isClosed());
  test::expectError([&] { computePlacements(odd, "odd.stl"); }, "odd.stl", "mesh",
                    "does not lie inside the part's convex hull");
}

TEST(Placements, AnOpenMeshIsRefused) {
  const Polyhedron cube = Polyhedron::box(Eigen::Vector3d::Constant(1.0));
  std::vector<Eigen::Vector3i> triangles = cube.triangles();
  triangles.pop_back();
  const Polyhedron open = Polyhedron::fromTriangles(cube.vertices(), triangles, "open.stl");
  test::expectError([&] { computePlacements(open, "open.stl"); }, "open.stl", "mesh", "not closed");
}

TEST(Placements, FittingPhisKeepsThePartInsideTheArea) {
  const Polyhedron bar = Polyhedron::box(Eigen::Vector3d(0.2, 0.04, 0.03));
  const std::vector<Placement> placements = computePlacements(bar);
  AxisBox area;
  area.min = Eigen::Vector3d(0.0, 0.0, 0.0);
  area.max = Eigen::Vector3d(0.201, 0.06, 0.05);
  const Eigen::Vector3d spot = regraspSpot(area);
  EXPECT_TRUE(spot.isApprox(Eigen::Vector3d(0.1005, 0.03, 0.0)));
  for (const Placement& p : placements) {
    double height = 0.0;
    const std::vector<char> fits = fittingPhis(p, bar.vertices(), area, spot, 36, 0.001, &height);
    ASSERT_EQ(fits.size(), 36u);
    const int count = static_cast<int>(std::count(fits.begin(), fits.end(), 1));
    if (std::abs(p.normal.x()) > 0.5) {
      // Standing on its end it is 0.2 m tall: never inside.
      EXPECT_EQ(count, 0);
      EXPECT_NEAR(height, 0.201, 1e-9);
    } else {
      // Lying down it fits only along the area (phi = 0 and pi).
      EXPECT_EQ(count, 2) << "placement " << p.index;
      EXPECT_TRUE(fits[0] && fits[18]);
    }
  }
  (void)kPi;
}

}  // namespace
}  // namespace handey
