// Limits against hostile mesh files (mesh_limits.hpp): files above the size limit and headers
// that declare more triangles or elements than allowed, or than the file holds, are refused
// before assimp reads them. "Too big" files are sparse (truncate), so the tests are quick and
// take no disk.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>

#include "core/common/error.hpp"
#include "core/geometry/mesh_limits.hpp"
#include "core/geometry/polyhedron.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

using test::expectError;

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// Grows (or cuts) the file to `size` bytes; the new bytes are a hole, zeros on reading.
void resize(const std::string& path, std::uintmax_t size) {
  ASSERT_EQ(::truncate(path.c_str(), static_cast<off_t>(size)), 0) << path;
}

std::string stlHeader(const std::string& text, std::uint32_t count) {
  std::string header = text;
  header.resize(80, ' ');
  header.append(reinterpret_cast<const char*>(&count), 4);
  return header;
}

// A closed unit cube as binary STL triangles (normals left zero).
std::string binaryStlCube(const std::string& header_text) {
  const float v[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                         {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::string out = stlHeader(header_text, 12);
  for (const auto& tri : f) {
    float record[12] = {0, 0, 0};
    for (int k = 0; k < 3; ++k) std::memcpy(record + 3 + 3 * k, v[tri[k]], sizeof(float) * 3);
    out.append(reinterpret_cast<const char*>(record), sizeof record);
    out.append(2, '\0');
  }
  return out;
}

const char* const kCubePlyBody =
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
    "3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n";

std::string plyHeader(const std::string& vertices, const std::string& faces) {
  return "ply\nformat ascii 1.0\nelement vertex " + vertices +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + faces +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

TEST(MeshLimits, FileAboveTheSizeLimitIsRefusedBeforeItIsRead) {
  const std::string path = test::tempDir() + "/huge.stl";
  writeBytes(path, stlHeader("binary", 1));
  resize(path, kMaxMeshFileBytes + 1);
  expectError([&] { Polyhedron::loadMesh(path); }, path, "",
              "is 536870913 bytes, more than the limit of 536870912 for a mesh file");
  // At the limit the size passes; the header (one triangle declared) is what is wrong then.
  resize(path, kMaxMeshFileBytes);
  expectError([&] { Polyhedron::loadMesh(path); }, path, "triangle count", "declares 1 triangles");
}

TEST(MeshLimits, BinaryStlDeclaringMoreTrianglesThanTheLimitIsRefused) {
  const std::string path = test::tempDir() + "/many.stl";
  const std::uint32_t count = kMaxMeshTriangles + 1;
  writeBytes(path, stlHeader("binary", count));
  resize(path, 84 + std::uintmax_t{50} * count);  // consistent with its count
  expectError([&] { Polyhedron::loadMesh(path); }, path, "triangle count",
              "has 750001 triangles, more than the limit of 750000");
}

TEST(MeshLimits, BinaryStlWhoseCountTheFileCannotHoldIsRefused) {
  const std::string dir = test::tempDir();
  std::string cube = binaryStlCube("binary");
  writeBytes(dir + "/short.stl", cube.substr(0, cube.size() - 50));
  expectError([&] { Polyhedron::loadMesh(dir + "/short.stl"); }, dir + "/short.stl",
              "triangle count",
              "declares 12 triangles (84 + 50 x 12 = 684 bytes), the file has 634");
  writeBytes(dir + "/tiny.stl", "\x01\x02 no mesh");
  expectError([&] { Polyhedron::loadMesh(dir + "/tiny.stl"); }, dir + "/tiny.stl", "header",
              "10 bytes are too short for a binary STL");
}

TEST(MeshLimits, BinaryStlWithASolidHeaderStillLoads) {
  // Some CAD exporters start binary STL headers with "solid": the count decides.
  const std::string path = test::tempDir() + "/cube.stl";
  writeBytes(path, binaryStlCube("solid cube exported as binary"));
  const Polyhedron cube = Polyhedron::loadMesh(path);
  EXPECT_EQ(cube.faces().size(), 6u);
  EXPECT_TRUE(cube.isClosed());
}

TEST(MeshLimits, PlyHeaderCountsAreCheckedBeforeReading) {
  const std::string dir = test::tempDir();
  writeBytes(dir + "/ok.ply", plyHeader("8", "12") + kCubePlyBody);
  EXPECT_EQ(Polyhedron::loadMesh(dir + "/ok.ply").faces().size(), 6u);

  writeBytes(dir + "/lying.ply", plyHeader("4000000000", "12") + kCubePlyBody);
  expectError([&] { Polyhedron::loadMesh(dir + "/lying.ply"); }, dir + "/lying.ply",
              "element vertex", "declares 4000000000 elements of 3 properties, but only 144 bytes");
  writeBytes(dir + "/faces.ply", plyHeader("8", "5000001") + kCubePlyBody);
  expectError([&] { Polyhedron::loadMesh(dir + "/faces.ply"); }, dir + "/faces.ply", "element face",
              "has 5000001 triangles, more than the limit of 750000");
  writeBytes(dir + "/open.ply", "ply\nformat ascii 1.0\nelement vertex 8\n");
  expectError([&] { Polyhedron::loadMesh(dir + "/open.ply"); }, dir + "/open.ply", "header",
              "no 'end_header' within the first 65536 bytes");
  writeBytes(dir + "/not.ply", "solid cube\nendsolid cube\n");
  expectError([&] { Polyhedron::loadMesh(dir + "/not.ply"); }, dir + "/not.ply", "header",
              "does not start with 'ply'");
}

TEST(MeshLimits, OffHeaderCountsAreCheckedBeforeReading) {
  const std::string dir = test::tempDir();
  const std::string body =
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
      "3 0 2 1\n3 0 3 2\n3 4 5 6\n3 4 6 7\n3 0 1 5\n3 0 5 4\n"
      "3 1 2 6\n3 1 6 5\n3 2 3 7\n3 2 7 6\n3 3 0 4\n3 3 4 7\n";
  writeBytes(dir + "/ok.off", "OFF\n# a cube\n8 12 0\n" + body);
  EXPECT_EQ(Polyhedron::loadMesh(dir + "/ok.off").faces().size(), 6u);
  writeBytes(dir + "/lying.off", "OFF\n3000000000 12 0\n" + body);
  expectError([&] { Polyhedron::loadMesh(dir + "/lying.off"); }, dir + "/lying.off", "vertex count",
              "declares 3000000000 vertices and 12 faces, more than a file of");
  writeBytes(dir + "/faces.off", "OFF 8 5000001 0\n" + body);
  expectError([&] { Polyhedron::loadMesh(dir + "/faces.off"); }, dir + "/faces.off", "face count",
              "has 5000001 triangles");
}

TEST(MeshLimits, ColladaNodeInstancesAreLimited) {
  const std::string path = test::tempDir() + "/bomb.dae";
  std::string nodes;
  for (int k = 0; k < 17; ++k) {
    nodes += "<node id=\"n" + std::to_string(k) + "\"><instance_node url=\"#n" +
             std::to_string(k + 1) + "\"/></node>\n";
  }
  writeBytes(path, "<?xml version=\"1.0\"?>\n<COLLADA version=\"1.4.1\"><library_nodes>" + nodes +
                       "<node id=\"n17\"/></library_nodes></COLLADA>\n");
  expectError([&] { Polyhedron::loadMesh(path); }, path, "instance_node",
              "17 node instances, more than the limit of 16");
}

}  // namespace
}  // namespace handey
