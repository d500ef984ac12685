// Primitive solids: box, extruded (non-convex) polygons, cylinder, sphere; and the convex
// hull through qhull.

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Primitives, BoxIsCentredWithSixFaces) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(0.1, 0.2, 0.4));
  EXPECT_TRUE(box.isClosed());
  EXPECT_NEAR(box.volume(), 0.008, 1e-12);
  EXPECT_NEAR(box.centerOfMass().norm(), 0.0, 1e-12);
  EXPECT_TRUE(box.bounds().min().isApprox(Eigen::Vector3d(-0.05, -0.1, -0.2)));
  EXPECT_TRUE(box.bounds().max().isApprox(Eigen::Vector3d(0.05, 0.1, 0.2)));
  ASSERT_EQ(box.faces().size(), 6u);
  for (const Face& f : box.faces()) {
    EXPECT_GT(f.normal.dot(f.centroid), 0.0) << "outward";
    EXPECT_EQ(f.outline[0].size(), 4u);
  }
  ASSERT_EQ(box.edges().size(), 12u);
  for (const Edge& e : box.edges()) EXPECT_NEAR(e.dihedral, kPi / 2, 1e-12);
  EXPECT_THROW(Polyhedron::box(Eigen::Vector3d(0.1, 0.0, 0.1)), InputError);
  EXPECT_THROW(Polyhedron::box(Eigen::Vector3d(0.1, -1.0, 0.1)), InputError);
}

TEST(Primitives, ExtrudedLHasEightFacesAndOneConcaveEdge) {
  const std::vector<Eigen::Vector2d> l = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 3}, {0, 3}};
  const Polyhedron prism = Polyhedron::extrudedPolygon(l, 0.5);
  EXPECT_TRUE(prism.isClosed());
  EXPECT_NEAR(prism.volume(), 4.0 * 0.5, 1e-12);  // L area 2 + 2
  ASSERT_EQ(prism.faces().size(), 8u);
  int concave = 0;
  for (const Edge& e : prism.edges()) {
    if (!e.convex) {
      ++concave;
      EXPECT_NEAR(e.dihedral, 3 * kPi / 2, 1e-9);
      EXPECT_NEAR(e.length(), 0.5, 1e-12) << "the vertical edge at the inner corner";
      EXPECT_NEAR(e.p0.head<2>().x(), 1.0, 1e-12);
      EXPECT_NEAR(e.p0.head<2>().y(), 1.0, 1e-12);
    }
  }
  EXPECT_EQ(concave, 1);
  EXPECT_EQ(prism.edges().size(), 18u);
  int caps = 0;
  for (const Face& f : prism.faces()) {
    if (std::abs(f.normal.z()) > 0.5) {
      ++caps;
      EXPECT_EQ(f.outline[0].size(), 6u);
      EXPECT_NEAR(f.area, 4.0, 1e-12);
      EXPECT_NEAR(f.offset, f.normal.z() > 0 ? 0.5 : 0.0, 1e-12);
    }
  }
  EXPECT_EQ(caps, 2);
}

TEST(Primitives, ExtrudedStarIsEarClippedCorrectly) {
  // A non-convex star: a fan triangulation from vertex 0 would leave the polygon.
  std::vector<Eigen::Vector2d> star;
  for (int i = 0; i < 10; ++i) {
    const double r = i % 2 == 0 ? 1.0 : 0.4;
    star.emplace_back(r * std::cos(kPi * i / 5), r * std::sin(kPi * i / 5));
  }
  double area = 0.0;
  for (std::size_t i = 0; i < star.size(); ++i) {
    const Eigen::Vector2d& p = star[i];
    const Eigen::Vector2d& q = star[(i + 1) % star.size()];
    area += 0.5 * (p.x() * q.y() - p.y() * q.x());
  }
  const Polyhedron prism = Polyhedron::extrudedPolygon(star, 2.0);
  EXPECT_TRUE(prism.isClosed());
  EXPECT_NEAR(prism.volume(), 2.0 * area, 1e-12);
  EXPECT_EQ(prism.faces().size(), 12u);
  int concave = 0;
  for (const Edge& e : prism.edges()) concave += e.convex ? 0 : 1;
  EXPECT_EQ(concave, 5);
  for (const Face& f : prism.faces()) {
    // Cap triangles must all face the same way as their face: no fold-overs.
    for (int t : f.triangles) {
      const Eigen::Vector3i& tri = prism.triangles()[t];
      const Eigen::Vector3d n = (prism.vertices()[tri[1]] - prism.vertices()[tri[0]])
                                    .cross(prism.vertices()[tri[2]] - prism.vertices()[tri[0]]);
      EXPECT_GT(n.dot(f.normal), 0.0);
    }
  }
}

TEST(Primitives, ExtrudedPolygonAcceptsClockwiseAndCollinearPoints) {
  const std::vector<Eigen::Vector2d> clockwise = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  const Polyhedron a = Polyhedron::extrudedPolygon(clockwise, 1.0);
  EXPECT_TRUE(a.isClosed());
  EXPECT_NEAR(a.volume(), 1.0, 1e-12);
  const std::vector<Eigen::Vector2d> with_midpoint = {{0, 0}, {0.5, 0}, {1, 0}, {1, 1}, {0, 1}};
  const Polyhedron b = Polyhedron::extrudedPolygon(with_midpoint, 1.0);
  EXPECT_TRUE(b.isClosed());
  EXPECT_EQ(b.faces().size(), 6u);
  EXPECT_NEAR(b.volume(), 1.0, 1e-12);
}

TEST(Primitives, BadPolygonsAreInputErrors) {
  EXPECT_THROW(Polyhedron::extrudedPolygon({{0, 0}, {1, 0}}, 1.0), InputError);
  EXPECT_THROW(Polyhedron::extrudedPolygon({{0, 0}, {1, 0}, {2, 0}}, 1.0), InputError);
  const std::vector<Eigen::Vector2d> bow_tie = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
  try {
    Polyhedron::extrudedPolygon(bow_tie, 1.0);
    FAIL() << "self-intersecting polygon accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "polygon");
    EXPECT_NE(std::string(e.what()).find("not simple"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Polyhedron::extrudedPolygon({{0, 0}, {1, 0}, {0, 1}}, 0.0), InputError);
  EXPECT_THROW(Polyhedron::extrudedPolygon({{0, 0}, {1, 0}, {0, std::nan("")}}, 1.0), InputError);
}

TEST(Primitives, CylinderVolumeApproachesPiRSquaredH) {
  const double r = 0.05, h = 0.2;
  const int sides = 64;
  const Polyhedron cyl = Polyhedron::cylinder(r, h, sides);
  EXPECT_TRUE(cyl.isClosed());
  EXPECT_EQ(cyl.faces().size(), static_cast<std::size_t>(sides + 2));
  // Exactly the inscribed prism, within 0.2% of the true cylinder.
  const double prism = 0.5 * sides * r * r * std::sin(2 * kPi / sides) * h;
  EXPECT_NEAR(cyl.volume(), prism, 1e-12);
  EXPECT_NEAR(cyl.volume(), kPi * r * r * h, 0.002 * kPi * r * r * h);
  EXPECT_NEAR(cyl.bounds().min().z(), -h / 2, 1e-12);
  EXPECT_NEAR(cyl.bounds().max().z(), h / 2, 1e-12);
  EXPECT_NEAR(cyl.centerOfMass().norm(), 0.0, 1e-12);
  EXPECT_THROW(Polyhedron::cylinder(r, h, 2), InputError);
  EXPECT_THROW(Polyhedron::cylinder(-r, h), InputError);
}

TEST(Primitives, SphereIsClosedAndRound) {
  const double r = 0.3;
  const Polyhedron ball = Polyhedron::sphere(r, 3);
  EXPECT_TRUE(ball.isClosed());
  EXPECT_EQ(ball.triangles().size(), 20u * 64u);
  for (const Eigen::Vector3d& v : ball.vertices()) EXPECT_NEAR(v.norm(), r, 1e-12);
  const double exact = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(ball.volume(), exact, 0.02 * exact);
  EXPECT_LT(ball.volume(), exact) << "inscribed";
  for (const Edge& e : ball.edges()) EXPECT_TRUE(e.convex);
  EXPECT_THROW(Polyhedron::sphere(r, -1), InputError);
}

TEST(ConvexHull, OfSevenEighthsCubeIsTheCubeLessTheMissingCornersTetrahedron) {
  // The notch removes the cube corner itself, so the hull is not the whole cube: it lacks
  // the tetrahedron cut by the plane through the three notch corners next to it (volume
  // (side/2)^3 / 6), and that plane is a seventh, triangular face.
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/7_8ths_cube.stl");
  const Polyhedron part = Polyhedron::loadMesh(path);
  const Polyhedron hull = part.convexHull();
  EXPECT_TRUE(hull.isClosed());
  const double side = part.bounds().sizes().x();
  const double half = side / 2;
  const double expected = side * side * side - half * half * half / 6;
  EXPECT_NEAR(hull.volume(), expected, 1e-6 * expected);
  EXPECT_GT(hull.volume(), part.volume());
  ASSERT_EQ(hull.faces().size(), 7u);
  int axis_faces = 0, diagonal_faces = 0;
  for (const Face& f : hull.faces()) {
    EXPECT_GT((f.centroid - hull.centerOfMass()).dot(f.normal), 0.0) << "outward";
    if (f.normal.cwiseAbs().maxCoeff() > 1 - 1e-6) ++axis_faces;
    if ((f.normal.cwiseAbs() - Eigen::Vector3d::Constant(1 / std::sqrt(3.0))).norm() < 1e-6) {
      ++diagonal_faces;
      EXPECT_NEAR(f.area, std::sqrt(3.0) / 2 * half * half, 1e-6 * f.area) << "triangle";
      EXPECT_EQ(f.outline[0].size(), 3u);
    }
  }
  EXPECT_EQ(axis_faces, 6);
  EXPECT_EQ(diagonal_faces, 1);
  for (const Edge& e : hull.edges()) EXPECT_TRUE(e.convex);
  EXPECT_EQ(hull.edges().size(), 15u);  // V - E + F = 2 with V = 10, F = 7
  EXPECT_NE(hull.source().find(path), std::string::npos);
}

TEST(ConvexHull, OfUnitCubeStlIsTheCube) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/unit_cube.STL");
  const Polyhedron hull = Polyhedron::loadMesh(path).convexHull();
  EXPECT_NEAR(hull.volume(), 1.0, 1e-9);
  EXPECT_EQ(hull.faces().size(), 6u);
  EXPECT_EQ(hull.edges().size(), 12u);
}

TEST(ConvexHull, OfConvexSolidIsItself) {
  const Polyhedron cyl = Polyhedron::cylinder(1.0, 2.0, 12);
  const Polyhedron hull = cyl.convexHull();
  EXPECT_NEAR(hull.volume(), cyl.volume(), 1e-9);
  EXPECT_EQ(hull.faces().size(), cyl.faces().size());
  const Polyhedron star_hull =
      Polyhedron::extrudedPolygon({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 3}, {0, 3}}, 1.0)
          .convexHull();
  // The L's hull fills in the triangle (2,1)-(1,1)-(1,3) of area 1.
  EXPECT_NEAR(star_hull.volume(), 5.0, 1e-9);
  EXPECT_EQ(star_hull.faces().size(), 7u);
}

TEST(ConvexHull, OfFlatPointsIsAnInputError) {
  const Polyhedron flat = Polyhedron::fromTriangles({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}},
                                                    {{0, 1, 2}, {0, 2, 3}}, "flat");
  try {
    flat.convexHull();
    FAIL() << "hull of a flat point set";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "flat");
    EXPECT_EQ(e.field(), "convex hull");
  }
}

}  // namespace
}  // namespace handey
