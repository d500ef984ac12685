// Fuzz target: mesh import (Polyhedron::loadMesh through assimp) of a .ply file.

#include "tests/fuzz/fuzz_mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return handey::fuzz::fuzzMesh("ply", data, size);
}
