// Mesh files: every format assimp reads, the real parts of ../shared/data/parts/trimesh,
// and the bad-input paths (missing, empty, garbage, open meshes).

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <string>
#include <tuple>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "tests/core/geometry/geometry_test_util.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Normal directions rounded to the nearest axis-like direction, as a comparable key.
std::tuple<long, long, long> directionKey(const Eigen::Vector3d& n) {
  return {std::lround(n.x() * 1000), std::lround(n.y() * 1000), std::lround(n.z() * 1000)};
}

void expectOutlinesOriented(const Polyhedron& p) {
  for (const Face& f : p.faces()) {
    ASSERT_FALSE(f.outline.empty()) << "face " << f.index;
    EXPECT_GT(test::loopSignedArea(f.outline[0], f.normal), 0.0)
        << "outer loop of face " << f.index;
    for (std::size_t h = 1; h < f.outline.size(); ++h) {
      EXPECT_LT(test::loopSignedArea(f.outline[h], f.normal), 0.0)
          << "hole " << h << " of face " << f.index;
    }
  }
}

TEST(MeshImport, UnitCubeHasSixSquareFacesAndTwelveRightAngleEdges) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/unit_cube.STL");
  const Polyhedron cube = Polyhedron::loadMesh(path);
  EXPECT_TRUE(cube.isClosed());
  EXPECT_NEAR(cube.volume(), 1.0, 1e-9);
  EXPECT_NEAR(cube.surfaceArea(), 6.0, 1e-9);
  ASSERT_EQ(cube.faces().size(), 6u);
  std::set<std::tuple<long, long, long>> normals;
  for (const Face& f : cube.faces()) {
    EXPECT_EQ(f.index, &f - cube.faces().data());
    EXPECT_NEAR(f.normal.norm(), 1.0, 1e-12);
    EXPECT_NEAR(f.normal.cwiseAbs().maxCoeff(), 1.0, 1e-9) << "normal along an axis";
    EXPECT_NEAR(f.area, 1.0, 1e-9);
    EXPECT_NEAR(f.normal.dot(f.centroid), f.offset, 1e-12);
    // The centroid of a face of a centred cube is half a side along its normal.
    EXPECT_NEAR((f.centroid - cube.centerOfMass()).dot(f.normal), 0.5, 1e-9);
    ASSERT_EQ(f.outline.size(), 1u);
    EXPECT_EQ(f.outline[0].size(), 4u) << "collinear vertices removed, face " << f.index;
    EXPECT_EQ(f.triangles.size(), 2u);
    normals.insert(directionKey(f.normal));
  }
  EXPECT_EQ(normals.size(), 6u) << "one face per direction +-x, +-y, +-z";
  expectOutlinesOriented(cube);
  ASSERT_EQ(cube.edges().size(), 12u);
  for (const Edge& e : cube.edges()) {
    EXPECT_TRUE(e.convex);
    EXPECT_NEAR(e.dihedral, kPi / 2, 1e-9);
    EXPECT_NEAR(e.length(), 1.0, 1e-9);
    EXPECT_LT(e.face_a, e.face_b);
    EXPECT_NEAR(cube.faces()[e.face_a].normal.dot(cube.faces()[e.face_b].normal), 0.0, 1e-9);
  }
}

TEST(MeshImport, SevenEighthsCubeHasNineFacesAndConcaveEdges) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/7_8ths_cube.stl");
  const Polyhedron part = Polyhedron::loadMesh(path);
  ASSERT_TRUE(part.isClosed());
  ASSERT_EQ(part.faces().size(), 9u);
  std::set<std::tuple<long, long, long>> normals;
  int l_shaped = 0;
  for (const Face& f : part.faces()) {
    normals.insert(directionKey(f.normal));
    ASSERT_EQ(f.outline.size(), 1u);
    if (f.outline[0].size() == 6) ++l_shaped;
  }
  EXPECT_EQ(normals.size(), 6u);
  EXPECT_EQ(l_shaped, 3) << "the three faces around the missing octant are L-shaped";
  int concave = 0;
  for (const Edge& e : part.edges()) {
    if (e.convex) {
      EXPECT_NEAR(e.dihedral, kPi / 2, 1e-6);
    } else {
      ++concave;
      EXPECT_NEAR(e.dihedral, 3 * kPi / 2, 1e-6);
    }
  }
  EXPECT_EQ(concave, 3) << "the three inner edges of the notch";
  // Euler: V - E + F = 2 for a genus-0 solid whose faces are simply connected.
  EXPECT_EQ(14 - static_cast<int>(part.edges().size()) + 9, 2);
  const double side = part.bounds().sizes().x();
  EXPECT_NEAR(part.volume(), 7.0 / 8.0 * side * side * side, 1e-6 * side * side * side);
  expectOutlinesOriented(part);
}

TEST(MeshImport, MassPropertiesMatchCadWithinHalfAPercent) {
  HANDEY_SHARED_DATA_OR_SKIP(json_path, "parts/trimesh/mass_properties.json");
  std::ifstream in(json_path);
  const nlohmann::json reference = nlohmann::json::parse(in);
  ASSERT_EQ(reference.size(), 2u);
  for (const nlohmann::json& entry : reference) {
    const std::string name = entry.at("filename").get<std::string>();
    SCOPED_TRACE(name);
    const std::string path = test::sharedDataPath("parts/trimesh/" + name);
    ASSERT_FALSE(path.empty());
    const Polyhedron part = Polyhedron::loadMesh(path);
    ASSERT_TRUE(part.isClosed());
    const double volume = entry.at("mass").get<double>() / entry.at("density").get<double>();
    EXPECT_NEAR(part.volume(), volume, 0.005 * volume);
    const std::vector<double> c = entry.at("center_mass").get<std::vector<double>>();
    const Eigen::Vector3d com(c[0], c[1], c[2]);
    EXPECT_LT((part.centerOfMass() - com).norm(), 0.005 * com.norm())
        << "got " << part.centerOfMass().transpose() << ", CAD " << com.transpose();
    const double area = entry.at("area").get<double>();
    EXPECT_NEAR(part.surfaceArea(), area, 0.005 * area);
  }
}

TEST(MeshImport, EveryTrimeshPartLoadsClosedWithConsistentFaces) {
  for (const std::string name :
       {"unit_cube.STL", "featuretype.STL", "plate_holes.STL", "octagonal_pocket.stl",
        "20mm-xyz-cube.stl", "7_8ths_cube.stl", "angle_block.STL", "idler_riser.STL"}) {
    SCOPED_TRACE(name);
    HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/" + name);
    const Polyhedron part = Polyhedron::loadMesh(path);
    EXPECT_TRUE(part.isClosed());
    EXPECT_EQ(part.boundaryEdgeCount(), 0);
    EXPECT_NO_THROW(part.requireClosed("shape"));
    EXPECT_GT(part.volume(), 0.0);
    EXPECT_TRUE(part.bounds().contains(part.centerOfMass()));
    double face_area = 0.0;
    std::size_t triangles = 0;
    for (const Face& f : part.faces()) {
      EXPECT_NEAR(f.normal.norm(), 1.0, 1e-9);
      face_area += f.area;
      triangles += f.triangles.size();
      for (int t : f.triangles) EXPECT_EQ(part.triangleFace()[t], f.index);
    }
    EXPECT_EQ(triangles, part.triangles().size()) << "every triangle in exactly one face";
    EXPECT_NEAR(face_area, part.surfaceArea(), 1e-9 * part.surfaceArea());
    // Faces are numbered by their lowest triangle.
    for (std::size_t f = 1; f < part.faces().size(); ++f) {
      EXPECT_LT(part.faces()[f - 1].triangles.front(), part.faces()[f].triangles.front());
    }
    for (const Edge& e : part.edges()) {
      EXPECT_LT(e.face_a, e.face_b);
      EXPECT_GT(e.dihedral, 0.0);
      EXPECT_LT(e.dihedral, 2 * kPi);
      EXPECT_EQ(e.convex, e.dihedral < kPi);
      EXPECT_GT(e.length(), 0.0);
    }
    expectOutlinesOriented(part);
  }
}

TEST(MeshImport, FeatureTypeHasLargeFlatFacesAndBothEdgeKinds) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/featuretype.STL");
  const Polyhedron part = Polyhedron::loadMesh(path);
  EXPECT_EQ(part.triangles().size(), 3476u);
  // Curved surfaces split into many facets, but the largest faces are the block's flat sides.
  double largest = 0.0;
  for (const Face& f : part.faces()) largest = std::max(largest, f.area);
  EXPECT_GT(largest, 0.1 * part.surfaceArea());
  EXPECT_LT(part.faces().size(), part.triangles().size() / 2);
  bool convex = false, concave = false;
  for (const Edge& e : part.edges()) (e.convex ? convex : concave) = true;
  EXPECT_TRUE(convex && concave);
}

TEST(MeshImport, PlateWithHolesHasFacesWithHoleLoops) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/plate_holes.STL");
  const Polyhedron plate = Polyhedron::loadMesh(path);
  const Face* biggest = nullptr;
  int faces_with_holes = 0;
  for (const Face& f : plate.faces()) {
    if (f.outline.size() > 1) ++faces_with_holes;
    if (biggest == nullptr || f.area > biggest->area) biggest = &f;
  }
  EXPECT_GE(faces_with_holes, 2) << "top and bottom of the plate";
  ASSERT_NE(biggest, nullptr);
  ASSERT_GT(biggest->outline.size(), 1u) << "the plate's largest face is pierced";
  // Outline area (outer minus holes) equals the face's triangle area.
  double outline_area = 0.0;
  for (const Loop& loop : biggest->outline)
    outline_area += test::loopSignedArea(loop, biggest->normal);
  EXPECT_NEAR(outline_area, biggest->area, 1e-6 * biggest->area);
  // Every outline vertex lies on the face plane.
  for (const Loop& loop : biggest->outline) {
    for (const Eigen::Vector3d& p : loop) {
      EXPECT_NEAR(biggest->normal.dot(p), biggest->offset, 1e-6 * plate.bounds().diagonal().norm());
    }
  }
}

TEST(MeshImport, LoadingTwiceGivesIdenticalFacesAndEdges) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/featuretype.STL");
  const Polyhedron a = Polyhedron::loadMesh(path);
  const Polyhedron b = Polyhedron::loadMesh(path);
  ASSERT_EQ(a.faces().size(), b.faces().size());
  for (std::size_t i = 0; i < a.faces().size(); ++i) {
    const Face &fa = a.faces()[i], &fb = b.faces()[i];
    EXPECT_EQ(fa.triangles, fb.triangles);
    EXPECT_EQ(fa.normal, fb.normal);
    EXPECT_EQ(fa.area, fb.area);
    ASSERT_EQ(fa.outline.size(), fb.outline.size());
    for (std::size_t l = 0; l < fa.outline.size(); ++l) EXPECT_EQ(fa.outline[l], fb.outline[l]);
  }
  ASSERT_EQ(a.edges().size(), b.edges().size());
  for (std::size_t i = 0; i < a.edges().size(); ++i) {
    const Edge &ea = a.edges()[i], &eb = b.edges()[i];
    EXPECT_EQ(std::tie(ea.index, ea.face_a, ea.face_b), std::tie(eb.index, eb.face_a, eb.face_b));
    EXPECT_EQ(ea.p0, eb.p0);
    EXPECT_EQ(ea.p1, eb.p1);
    EXPECT_EQ(ea.dihedral, eb.dihedral);
  }
  // Edges are sorted by their face pair.
  for (std::size_t i = 1; i < a.edges().size(); ++i) {
    EXPECT_LE(std::tie(a.edges()[i - 1].face_a, a.edges()[i - 1].face_b),
              std::tie(a.edges()[i].face_a, a.edges()[i].face_b));
  }
}

TEST(MeshImport, ReadsAsciiStlObjPlyAndCollada) {
  const std::string dir = test::tempDir();
  const std::string stl =
      test::writeAsciiStl(dir + "/cube.stl", test::unitCubeVertices(), test::unitCubeTriangles());
  const std::string obj = test::writeText(dir + "/cube.obj",
                                          "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                                          "v 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
                                          "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\n"
                                          "f 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n");
  const std::string ply = test::writeText(
      dir + "/cube.ply",
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n"
      "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n");
  for (const std::string& path : {stl, obj, ply}) {
    SCOPED_TRACE(path);
    const Polyhedron cube = Polyhedron::loadMesh(path);
    EXPECT_EQ(cube.source(), path);
    EXPECT_TRUE(cube.isClosed());
    EXPECT_EQ(cube.vertices().size(), 8u);
    EXPECT_EQ(cube.faces().size(), 6u);
    EXPECT_EQ(cube.edges().size(), 12u);
    EXPECT_NEAR(cube.volume(), 1.0, 1e-9);
    EXPECT_TRUE(cube.centerOfMass().isApprox(Eigen::Vector3d(0.5, 0.5, 0.5), 1e-9));
  }
}

TEST(MeshImport, ColladaNodesAreMergedWithTheirTransformsAndUnit) {
  // Two instances of a unit cube, the second translated by 5 along x, in centimetres with
  // z up: the loader must place both, convert to metres and keep z as z.
  const std::string path =
      test::writeText(test::tempDir() + "/two_cubes.dae", R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube" name="cube"><mesh>
      <source id="cube-pos">
        <float_array id="cube-pos-array" count="24">0 0 0 1 0 0 0 1 0 1 1 0 0 0 1 1 0 1 0 1 1 1 1 1</float_array>
        <technique_common><accessor source="#cube-pos-array" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="cube-vtx"><input semantic="POSITION" source="#cube-pos"/></vertices>
      <triangles count="12"><input semantic="VERTEX" source="#cube-vtx" offset="0"/>
        <p>0 2 3 0 3 1 4 5 7 4 7 6 0 1 5 0 5 4 2 6 7 2 7 3 0 4 6 0 6 2 1 3 7 1 7 5</p>
      </triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="Scene" name="Scene">
    <node id="a" name="a"><instance_geometry url="#cube"/></node>
    <node id="b" name="b"><translate>5 0 0</translate><instance_geometry url="#cube"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
)");
  const Polyhedron cubes = Polyhedron::loadMesh(path);
  EXPECT_TRUE(cubes.isClosed());
  EXPECT_EQ(cubes.faces().size(), 12u);
  // assimp computes in single precision.
  EXPECT_NEAR(cubes.volume(), 2e-6, 1e-11);
  EXPECT_LT(cubes.bounds().min().norm(), 1e-7);
  EXPECT_NEAR(cubes.bounds().max().x(), 0.06, 1e-7);
  EXPECT_NEAR(cubes.bounds().max().y(), 0.01, 1e-7);
  EXPECT_NEAR(cubes.bounds().max().z(), 0.01, 1e-7) << "z stays up (COLLADA up axis ignored)";
}

TEST(MeshImport, ScaleAppliesPerAxis) {
  const std::string path = test::writeAsciiStl(test::tempDir() + "/cube.stl",
                                               test::unitCubeVertices(), test::unitCubeTriangles());
  EXPECT_NEAR(Polyhedron::loadMesh(path, 0.001).volume(), 1e-9, 1e-18);
  const Polyhedron stretched = Polyhedron::loadMesh(path, Eigen::Vector3d(2, 3, 4));
  EXPECT_NEAR(stretched.volume(), 24.0, 1e-9);
  EXPECT_TRUE(stretched.bounds().max().isApprox(Eigen::Vector3d(2, 3, 4)));
  // A mirroring scale still gives an outward solid.
  const Polyhedron mirrored = Polyhedron::loadMesh(path, Eigen::Vector3d(-1, 1, 1));
  EXPECT_TRUE(mirrored.isClosed());
  EXPECT_NEAR(mirrored.volume(), 1.0, 1e-9);
  EXPECT_THROW(Polyhedron::loadMesh(path, 0.0), InputError);
  EXPECT_THROW(Polyhedron::loadMesh(path, std::nan("")), InputError);
}

// The error names the file; `needle` is part of the explanation.
void expectInputError(const std::string& path, const std::string& needle) {
  try {
    Polyhedron::loadMesh(path);
    FAIL() << "no error for " << path;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(MeshImport, MissingFileIsAnInputErrorNamingIt) {
  expectInputError(test::tempDir() + "/no_such_mesh.stl", "does not exist");
}

TEST(MeshImport, EmptyFileIsAnInputError) {
  expectInputError(test::writeText(test::tempDir() + "/empty.stl", ""), "empty");
}

TEST(MeshImport, GarbageFileIsAnInputErrorWithAssimpsReason) {
  std::mt19937 rng(20240611);  // seeded: the same bytes every run
  std::string bytes(5000, '\0');
  for (char& c : bytes) c = static_cast<char>(rng() & 0xff);
  expectInputError(test::writeText(test::tempDir() + "/garbage.stl", bytes), "cannot read mesh: ");
  expectInputError(test::writeText(test::tempDir() + "/words.obj", "this is not a mesh\n"),
                   "no triangles");
  expectInputError(test::tempDir(), "directory");
}

TEST(MeshImport, OpenMeshIsNotClosedAndRequireClosedNamesTheFile) {
  std::vector<Eigen::Vector3i> triangles = test::unitCubeTriangles();
  triangles.pop_back();
  const std::string path =
      test::writeAsciiStl(test::tempDir() + "/open_cube.stl", test::unitCubeVertices(), triangles);
  const Polyhedron open = Polyhedron::loadMesh(path);
  EXPECT_FALSE(open.isClosed());
  EXPECT_EQ(open.boundaryEdgeCount(), 3);
  try {
    open.requireClosed("shape");
    FAIL() << "requireClosed accepted an open mesh";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.field(), "shape");
    EXPECT_NE(std::string(e.what()).find("not closed (3 boundary edges"), std::string::npos)
        << e.what();
  }
}

TEST(MeshImport, InsideOutMeshIsTurnedOutward) {
  std::vector<Eigen::Vector3i> triangles = test::unitCubeTriangles();
  for (Eigen::Vector3i& t : triangles) std::swap(t[1], t[2]);
  const std::string path =
      test::writeAsciiStl(test::tempDir() + "/inside_out.stl", test::unitCubeVertices(), triangles);
  const Polyhedron cube = Polyhedron::loadMesh(path);
  EXPECT_TRUE(cube.isClosed());
  EXPECT_NEAR(cube.volume(), 1.0, 1e-9);
  for (const Face& f : cube.faces()) {
    EXPECT_GT((f.centroid - cube.centerOfMass()).dot(f.normal), 0.0) << "outward normal";
  }
}

}  // namespace
}  // namespace handey
