// Polyhedron from raw triangles: welding, degenerate triangles, bad indices, transforms,
// point containment.

#include "core/geometry/polyhedron.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/common/error.hpp"
#include "tests/core/geometry/geometry_test_util.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A triangle soup: three fresh vertices per triangle, jittered far below the weld tolerance.
void triangleSoup(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& t,
                  double jitter, std::vector<Eigen::Vector3d>& soup_v,
                  std::vector<Eigen::Vector3i>& soup_t) {
  int i = 0;
  for (const Eigen::Vector3i& tri : t) {
    for (int k = 0; k < 3; ++k) {
      soup_v.push_back(v[tri[k]] + Eigen::Vector3d::Constant(((i % 3) - 1) * jitter));
      ++i;
    }
    soup_t.emplace_back(i - 3, i - 2, i - 1);
  }
}

TEST(Polyhedron, FromTrianglesWeldsCoincidentVertices) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  triangleSoup(test::unitCubeVertices(), test::unitCubeTriangles(), 1e-9, v, t);
  ASSERT_EQ(v.size(), 36u);
  const Polyhedron cube = Polyhedron::fromTriangles(v, t, "soup");
  EXPECT_EQ(cube.source(), "soup");
  EXPECT_EQ(cube.vertices().size(), 8u);
  EXPECT_TRUE(cube.isClosed());
  EXPECT_EQ(cube.faces().size(), 6u);
  EXPECT_NEAR(cube.volume(), 1.0, 1e-6);
}

TEST(Polyhedron, VerticesFartherThanTheWeldToleranceStaySeparate) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  // 1e-4 of the diagonal is a thousand times the weld tolerance.
  triangleSoup(test::unitCubeVertices(), test::unitCubeTriangles(), 1e-4, v, t);
  const Polyhedron soup = Polyhedron::fromTriangles(v, t, "soup");
  EXPECT_GT(soup.vertices().size(), 8u);
  EXPECT_FALSE(soup.isClosed());
}

TEST(Polyhedron, DropsTrianglesThatWeldingCollapses) {
  std::vector<Eigen::Vector3d> v = test::unitCubeVertices();
  std::vector<Eigen::Vector3i> t = test::unitCubeTriangles();
  v.push_back(v[0] + Eigen::Vector3d(1e-10, 0, 0));  // welds into vertex 0
  t.emplace_back(0, 8, 5);                           // collapses to an edge
  t.emplace_back(3, 3, 4);                           // repeated index
  const Polyhedron cube = Polyhedron::fromTriangles(v, t, "cube");
  EXPECT_EQ(cube.triangles().size(), 12u);
  EXPECT_EQ(cube.vertices().size(), 8u);
  EXPECT_TRUE(cube.isClosed());
}

TEST(Polyhedron, BadIndicesAndNonFiniteVerticesAreInputErrors) {
  std::vector<Eigen::Vector3d> v = test::unitCubeVertices();
  std::vector<Eigen::Vector3i> t = test::unitCubeTriangles();
  t.emplace_back(0, 1, 8);
  try {
    Polyhedron::fromTriangles(v, t, "bad.stl");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bad.stl");
    EXPECT_EQ(e.field(), "triangles");
    EXPECT_NE(std::string(e.what()).find("vertex 8"), std::string::npos) << e.what();
  }
  t.back() = Eigen::Vector3i(0, -1, 2);
  EXPECT_THROW(Polyhedron::fromTriangles(v, t, "bad.stl"), InputError);
  t.pop_back();
  v[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Polyhedron::fromTriangles(v, t, "bad.stl"), InputError);
}

TEST(Polyhedron, EmptyInputGivesAnEmptyOpenPolyhedron) {
  const Polyhedron empty = Polyhedron::fromTriangles({}, {}, "nothing");
  EXPECT_TRUE(empty.triangles().empty());
  EXPECT_TRUE(empty.faces().empty());
  EXPECT_FALSE(empty.isClosed());
  EXPECT_THROW(empty.requireClosed("shape"), InputError);
}

TEST(Polyhedron, TransformedMovesGeometryAndKeepsNumbering) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(1, 2, 3));
  const Pose pose = poseFromXyzRpy(Eigen::Vector3d(0.5, -1, 2), Eigen::Vector3d(0.3, -0.7, 1.1));
  const Polyhedron moved = box.transformed(pose);
  EXPECT_NEAR(moved.volume(), box.volume(), 1e-9);
  EXPECT_NEAR(moved.surfaceArea(), box.surfaceArea(), 1e-9);
  EXPECT_TRUE(moved.centerOfMass().isApprox(pose * box.centerOfMass(), 1e-9));
  ASSERT_EQ(moved.faces().size(), box.faces().size());
  for (std::size_t i = 0; i < box.faces().size(); ++i) {
    EXPECT_TRUE(moved.faces()[i].normal.isApprox(pose.linear() * box.faces()[i].normal, 1e-9));
    EXPECT_TRUE(moved.faces()[i].centroid.isApprox(pose * box.faces()[i].centroid, 1e-9));
    EXPECT_NEAR(moved.faces()[i].area, box.faces()[i].area, 1e-9);
  }
  ASSERT_EQ(moved.edges().size(), box.edges().size());
  for (std::size_t i = 0; i < box.edges().size(); ++i) {
    EXPECT_EQ(moved.edges()[i].face_a, box.edges()[i].face_a);
    EXPECT_EQ(moved.edges()[i].face_b, box.edges()[i].face_b);
    EXPECT_NEAR(moved.edges()[i].dihedral, kPi / 2, 1e-9);
  }
  // The moved box no longer contains the origin's neighbourhood where it used to be.
  EXPECT_TRUE(moved.contains(pose * Eigen::Vector3d(0.4, 0.9, 1.4)));
  EXPECT_FALSE(moved.contains(pose * Eigen::Vector3d(0.6, 0, 0)));
}

TEST(Polyhedron, WindingNumberSeparatesInsideFromOutside) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(1, 1, 1));
  EXPECT_NEAR(box.windingNumber(Eigen::Vector3d::Zero()), 1.0, 1e-9);
  EXPECT_NEAR(box.windingNumber(Eigen::Vector3d(2, 0, 0)), 0.0, 1e-9);
  EXPECT_TRUE(box.contains(Eigen::Vector3d(0.49, -0.49, 0.49)));
  EXPECT_FALSE(box.contains(Eigen::Vector3d(0.51, 0, 0)));
}

TEST(Polyhedron, EveryEdgeIsAStraightSegmentOnBothFacePlanes) {
  const Polyhedron u = Polyhedron::extrudedPolygon(
      {{0, 0}, {3, 0}, {3, 2}, {2, 2}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, 1.0);
  for (const Edge& e : u.edges()) {
    const Eigen::Vector3d d = (e.p1 - e.p0).normalized();
    const Face& a = u.faces()[e.face_a];
    const Face& b = u.faces()[e.face_b];
    EXPECT_NEAR(d.dot(a.normal), 0.0, 1e-9);
    EXPECT_NEAR(d.dot(b.normal), 0.0, 1e-9);
    EXPECT_NEAR(a.normal.dot(e.p0), a.offset, 1e-9);
    EXPECT_NEAR(b.normal.dot(e.p1), b.offset, 1e-9);
    // face_a lies to the left of p0 -> p1 about its normal: just left of the edge and just
    // below face a is inside the solid; just right of it is outside at a convex edge.
    const Eigen::Vector3d mid = 0.5 * (e.p0 + e.p1);
    const Eigen::Vector3d left = a.normal.cross(d);
    EXPECT_TRUE(u.contains(mid + 1e-3 * left - 1e-3 * a.normal)) << "edge " << e.index;
    if (e.convex) {
      EXPECT_FALSE(u.contains(mid - 1e-3 * left - 1e-3 * a.normal));
    }
  }
  // 8 sides x 3 edges (top, bottom, vertical) = 24 edges, 2 of them concave (the notch).
  EXPECT_EQ(u.faces().size(), 10u);
  EXPECT_EQ(u.edges().size(), 24u);
  int concave = 0;
  for (const Edge& e : u.edges()) concave += e.convex ? 0 : 1;
  EXPECT_EQ(concave, 2);
}

TEST(Polyhedron, EdgesAreMaximalRunsAndFacesIgnoreCollinearMeshVertices) {
  // A 3x3x3 block with a 1x1x1 channel cut along the edge x = 0, z = 0 at 1 < y < 2: the
  // bottom (z = 0) and the side (x = 0) become U-shaped and meet in two separate runs. The
  // voxel mesh puts a vertex at every lattice point, all collinear along the runs.
  const Polyhedron block = test::voxelSolid(
      3, [](int i, int j, int k) { return !(i == 0 && j == 1 && k == 0); }, "notched block");
  ASSERT_TRUE(block.isClosed());
  EXPECT_NEAR(block.volume(), 26.0, 1e-9);
  ASSERT_EQ(block.faces().size(), 10u) << "6 sides of the block and 4 walls of the channel";
  auto face_with = [&](const Eigen::Vector3d& normal, double offset) {
    for (const Face& f : block.faces()) {
      if (f.normal.isApprox(normal, 1e-9) && std::abs(f.offset - offset) < 1e-9) return f.index;
    }
    return -1;
  };
  const int bottom = face_with(-Eigen::Vector3d::UnitZ(), 0.0);
  const int side = face_with(-Eigen::Vector3d::UnitX(), 0.0);
  ASSERT_GE(bottom, 0);
  ASSERT_GE(side, 0);
  EXPECT_EQ(block.faces()[bottom].outline.size(), 1u);
  EXPECT_EQ(block.faces()[bottom].outline[0].size(), 8u) << "U outline, collinear points gone";
  EXPECT_EQ(block.faces()[bottom].triangles.size(), 16u);
  int shared_runs = 0;
  for (const Edge& e : block.edges()) {
    if (e.face_a == std::min(bottom, side) && e.face_b == std::max(bottom, side)) {
      ++shared_runs;
      EXPECT_NEAR(e.length(), 1.0, 1e-9) << "runs stop at the channel";
      EXPECT_NEAR(e.dihedral, kPi / 2, 1e-9);
    }
  }
  EXPECT_EQ(shared_runs, 2);
  int concave = 0;
  double edge_length = 0.0;
  for (const Edge& e : block.edges()) {
    if (!e.convex) {
      ++concave;
      EXPECT_NEAR(e.dihedral, 3 * kPi / 2, 1e-9);
    }
    edge_length += e.length();
  }
  EXPECT_EQ(concave, 5) << "the channel's inner corners";
  // 12 block edges of 3 minus the unit the channel cuts away, plus 11 channel edges of 1.
  EXPECT_NEAR(edge_length, 12 * 3 - 1 + 11, 1e-9);
  // Edge indices follow (face_a, face_b) order.
  for (std::size_t i = 1; i < block.edges().size(); ++i) {
    const Edge& p = block.edges()[i - 1];
    const Edge& q = block.edges()[i];
    EXPECT_TRUE(p.face_a < q.face_a || (p.face_a == q.face_a && p.face_b <= q.face_b));
  }
}

TEST(Polyhedron, CoplanarFacesThatAreNotEdgeConnectedStaySeparate) {
  // Two bars on a base: their top faces are coplanar but not edge-connected.
  const Polyhedron comb =
      test::voxelSolid(3, [](int i, int j, int k) { return k == 0 || (k == 1 && i != 1); });
  ASSERT_TRUE(comb.isClosed());
  int top_faces = 0;
  for (const Face& f : comb.faces()) {
    if (f.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-9) && std::abs(f.offset - 2.0) < 1e-9) {
      ++top_faces;
      EXPECT_NEAR(f.area, 3.0, 1e-9);
    }
  }
  EXPECT_EQ(top_faces, 2);
}

// Two closed cubes in one mesh: overlapping, they cross (the volume would count the overlap
// twice); touching face to face or apart, they do not.
Polyhedron twoCubes(const Eigen::Vector3d& offset) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  for (const Eigen::Vector3d& at : {Eigen::Vector3d::Zero().eval(), offset}) {
    const Polyhedron cube = Polyhedron::box({0.02, 0.02, 0.02});
    const int base = static_cast<int>(v.size());
    for (const Eigen::Vector3d& p : cube.vertices()) v.push_back(p + at);
    for (const Eigen::Vector3i& tri : cube.triangles())
      t.push_back(tri + Eigen::Vector3i::Constant(base));
  }
  return Polyhedron::fromTriangles(v, t, "two cubes");
}

TEST(PolyhedronSelfIntersection, OverlappingShellsCrossTouchingOrSeparateOnesDoNot) {
  const Polyhedron overlapping = twoCubes({0.01, 0.01, 0.01});
  ASSERT_TRUE(overlapping.isClosed());
  EXPECT_TRUE(overlapping.selfIntersection().has_value());
  // The symptom it guards: the volume counts the shared 10 mm cube twice.
  EXPECT_NEAR(overlapping.volume(), 2 * 8e-6, 1e-12);
  test::expectError([&] { overlapping.requireNoSelfIntersection("triangles"); }, "two cubes",
                    "triangles", "the mesh intersects itself");
  EXPECT_FALSE(twoCubes({0.02, 0.0, 0.0}).selfIntersection().has_value()) << "face to face";
  EXPECT_FALSE(twoCubes({0.05, 0.0, 0.0}).selfIntersection().has_value());
  EXPECT_FALSE(Polyhedron::box({0.1, 0.2, 0.3}).selfIntersection().has_value());
  EXPECT_FALSE(Polyhedron::loadMesh(test::modelPath("parts/part_a.stl")).selfIntersection());
  EXPECT_FALSE(Polyhedron::sphere(0.05, 3).selfIntersection().has_value());
}

}  // namespace
}  // namespace handey
