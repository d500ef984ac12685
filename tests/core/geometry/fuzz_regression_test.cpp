// Regressions found by fuzzing mesh import (tests/fuzz, README "Fuzzing"): binary PLY files on
// which assimp 5.2 crashed or aborted the process, each built inline.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

template <class T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

// A unit cube as binary little-endian PLY; `first_x` is the first vertex's x, whose lowest
// byte is the first byte of the body. `y_property` names the vertices' second property.
std::string cubePly(float first_x, const std::string& y_property = "property float y") {
  const float v[8][3] = {{first_x, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                         {0, 0, 1},       {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int f[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                        {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::string out =
      "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\n" + y_property +
      "\nproperty float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& p : v) {
    for (float c : p) put<float>(out, c);
  }
  for (const auto& t : f) {
    put<uint8_t>(out, 3);
    for (int i : t) put<int32_t>(out, i);
  }
  return out;
}

std::string writeFile(const std::string& name, const std::string& bytes) {
  const std::string path = test::tempDir() + "/" + name;
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

float floatWithLowByte(unsigned char low) {
  const unsigned char bytes[4] = {low, 0, 0, 0x30};  // a tiny positive number, ~5e-10
  float x;
  std::memcpy(&x, bytes, 4);
  return x;
}

// fuzz_mesh_ply, first seed: models/parts/t_block.stl as binary PLY. Its first vertex has
// x = -0.01f, bytes 0A D7 23 BC: assimp skipped the 0x0A after "end_header\n", read every value
// a byte off and aborted the process in its triangulation (a failed assertion); a cube whose
// body starts with 0x0A crashed it (SEGV) instead.
TEST(MeshFuzzRegression, ABinaryPlyWhoseBodyStartsWithALineFeedLoadsWhole) {
  const std::string path = writeFile("lf_first.ply", cubePly(floatWithLowByte(0x0A)));
  Polyhedron cube;
  ASSERT_NO_THROW(cube = Polyhedron::loadMesh(path));
  EXPECT_EQ(cube.triangles().size(), 12u);
  EXPECT_TRUE(cube.isClosed());
  EXPECT_NEAR(cube.volume(), 1.0, 1e-6);
  EXPECT_EQ(cube.faces().size(), 6u);
}

TEST(MeshFuzzRegression, TheBinaryPlyOfTheTBlockLoadsLikeItsStl) {
  const Polyhedron stl = Polyhedron::loadMesh(test::modelPath("parts/t_block.stl"));
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex " +
                    std::to_string(stl.vertices().size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                    std::to_string(stl.triangles().size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : stl.vertices()) {
    for (int k = 0; k < 3; ++k) put<float>(ply, static_cast<float>(v[k]));
  }
  for (const auto& t : stl.triangles()) {
    put<uint8_t>(ply, 3);
    for (int k = 0; k < 3; ++k) put<int32_t>(ply, t[k]);
  }
  ASSERT_EQ(static_cast<unsigned char>(ply[ply.find("end_header\n") + 11]), 0x0A)
      << "the t-block's first coordinate no longer starts with 0x0A; the test lost its point";
  const Polyhedron loaded = Polyhedron::loadMesh(writeFile("t_block.ply", ply));
  EXPECT_EQ(loaded.triangles().size(), stl.triangles().size());
  EXPECT_EQ(loaded.faces().size(), stl.faces().size());
  EXPECT_NEAR(loaded.volume(), stl.volume(), 1e-9);
}

// fuzz_mesh_ply: "prop-rty float y" is not a property line, so assimp read the body with two
// floats a vertex, took coordinates for face indices and crashed (SEGV) triangulating the faces
// it made up. The header is now checked line by line before assimp reads the file.
TEST(MeshFuzzRegression, TheFuzzersPlyWithAMisspeltPropertyIsRefused) {
  const std::string path =
      std::string(HANDEY_SOURCE_DIR) + "/tests/fuzz/regressions/ply_misread_property.ply";
  test::expectError([&] { Polyhedron::loadMesh(path); }, path, "header line 6",
                    "not a PLY header line");
}

// fuzz_mesh_ply: a property of an unknown type ("property endloopfloat z") in an ASCII PLY made
// assimp write past a heap block (AddressSanitizer found the block's header overwritten).
TEST(MeshFuzzRegression, APlyPropertyOfAnUnknownTypeIsRefused) {
  const std::string path =
      std::string(HANDEY_SOURCE_DIR) + "/tests/fuzz/regressions/ply_unknown_property_type.ply";
  test::expectError([&] { Polyhedron::loadMesh(path); }, path, "header line 7",
                    "property TYPE NAME");
}

// fuzz_mesh_ply: a header declaring "element vertex" (and "element face") twice made assimp read
// the second into the arrays it sized for the first and overwrite the heap, found by
// AddressSanitizer only when the fuzzer's inputs ran in one process without a quarantine. The
// same name twice, for an element or a property, is refused.
TEST(MeshFuzzRegression, APlyDeclaringAnElementOrPropertyTwiceIsRefused) {
  const std::string found =
      std::string(HANDEY_SOURCE_DIR) + "/tests/fuzz/regressions/ply_element_declared_twice.ply";
  test::expectError([&] { Polyhedron::loadMesh(found); }, found, "header line 10",
                    "element 'vertex' is declared twice");
  try {
    Polyhedron::loadMesh(writeFile("property_twice.ply", cubePly(0.0f, "property float x")));
    FAIL() << "a PLY with two x properties was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.detail().find("property 'x' is declared twice"), std::string::npos) << e.what();
  }
}

// fuzz_mesh_ply: a first line "ply" followed by other bytes passed for no PLY here, but assimp
// takes a file for a PLY from its first three bytes, and read this one's doubled header into
// the heap out of bounds. A file that starts with "ply" is a PLY to check unless its extension
// belongs to another importer (assimp picks the importer by the extension first).
TEST(MeshFuzzRegression, AFileThatStartsWithPlyIsCheckedAsAPly) {
  const std::string found =
      std::string(HANDEY_SOURCE_DIR) + "/tests/fuzz/regressions/ply_first_line_not_ply.ply";
  test::expectError([&] { Polyhedron::loadMesh(found); }, found, "header line 1",
                    "a PLY's first line reads 'ply'");
  // Without the .ply extension too.
  std::string bytes = cubePly(0.0f);
  bytes.insert(3, "junk");
  EXPECT_THROW(Polyhedron::loadMesh(writeFile("first_line.mesh", bytes)), InputError);
  // A binary STL whose free 80-byte header starts with "ply" is still an STL.
  std::string stl = "ply2stl converter";
  stl.resize(80, ' ');
  const float corner[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const int facet[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  put<uint32_t>(stl, 4);
  for (const auto& f : facet) {
    for (int k = 0; k < 3; ++k) put<float>(stl, 0.0f);  // normal: recomputed from the winding
    for (int i : f) {
      for (float c : corner[i]) put<float>(stl, c);
    }
    put<uint16_t>(stl, 0);
  }
  EXPECT_NO_THROW(Polyhedron::loadMesh(writeFile("ply_named.stl", stl)));
}

// fuzz_mesh_ply: a header whose only "end_header" is inside a comment ("comment
// handend_headered") kept assimp reading for ever (the fuzzer's 10 s timeout). A file that
// starts like a PLY without an end_header line is refused, whatever its extension.
TEST(MeshFuzzRegression, APlyWithoutAnEndHeaderLineIsRefusedAtOnce) {
  const std::string found =
      std::string(HANDEY_SOURCE_DIR) + "/tests/fuzz/regressions/ply_end_header_in_comment.ply";
  const std::string copy = writeFile("end_header_in_comment.mesh", [&] {
    std::ifstream in(found, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }());
  for (const std::string& path : {found, copy}) {
    test::expectError([&] { Polyhedron::loadMesh(path); }, path, "header", "no 'end_header'");
  }
}

// A quad whose last index leaves the mesh: assimp's triangulation read its vertex anyway
// (SEGV). A PLY's faces are now checked before assimp reads the file (and what assimp reads of
// any format before it triangulates).
TEST(MeshFuzzRegression, AFaceThatLeavesTheMeshIsRefusedBeforeTriangulation) {
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                           {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 1000000}};
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\nproperty "
      "float y\nproperty float z\nelement face 6\nproperty list uchar int vertex_indices\n"
      "end_header\n";
  for (int v = 0; v < 8; ++v) {
    for (int k = 0; k < 3; ++k) put<float>(ply, static_cast<float>((v >> k) & 1));
  }
  for (const auto& q : quads) {
    put<uint8_t>(ply, 4);
    for (int i : q) put<int32_t>(ply, i);
  }
  const std::string path = writeFile("quad_out_of_range.ply", ply);
  test::expectError([&] { Polyhedron::loadMesh(path); }, path, "element face 5", "vertex 1000000");
}

// fuzz_mesh_ply: NUL bytes in a header line ("propert" and 100 NULs) made assimp loop for ever
// (the fuzzer's 10 s timeout; 2 minutes and counting under handey-cli).
TEST(MeshFuzzRegression, APlyHeaderWithNulBytesIsRefusedAtOnce) {
  const std::string found =
      std::string(HANDEY_SOURCE_DIR) + "/tests/fuzz/regressions/ply_nul_in_header.ply";
  EXPECT_THROW(Polyhedron::loadMesh(found), InputError);
  // A NUL in a comment of an otherwise valid header.
  const std::string ply = cubePly(0.0f, std::string("property float y\ncomment ") + '\0' + "x");
  const std::string path = writeFile("nul.ply", ply);
  test::expectError([&] { Polyhedron::loadMesh(path); }, path, "header line 6",
                    "control character 0");
}

}  // namespace
}  // namespace handey
