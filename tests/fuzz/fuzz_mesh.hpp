#pragma once
// The body of the mesh fuzz targets (fuzz_mesh_stl / _obj / _ply): the input is written to a
// file with the format's extension, which is how assimp picks the importer it tries first.

#include <cmath>
#include <string>

#include "core/geometry/polyhedron.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace handey::fuzz {

inline int fuzzMesh(const char* extension, const uint8_t* data, size_t size) {
  const std::string path = writeTemp(std::string("input.") + extension, data, size);
  Polyhedron mesh;
  if (!readsOrRefuses("Polyhedron::loadMesh", [&] { mesh = Polyhedron::loadMesh(path); })) {
    return 0;
  }
  // What loads is a usable model: finite vertices, triangles indexing them, a face per triangle.
  for (const auto& v : mesh.vertices()) {
    if (!v.allFinite()) fail("Polyhedron::loadMesh", "accepted a non-finite vertex");
  }
  const int n = static_cast<int>(mesh.vertices().size());
  for (const auto& t : mesh.triangles()) {
    if ((t.array() < 0).any() || (t.array() >= n).any()) {
      fail("Polyhedron::loadMesh", "a triangle indexes a vertex that does not exist");
    }
  }
  if (mesh.triangleFace().size() != mesh.triangles().size()) {
    fail("Polyhedron::loadMesh", "triangleFace() does not have one entry per triangle");
  }
  return 0;
}

}  // namespace handey::fuzz
