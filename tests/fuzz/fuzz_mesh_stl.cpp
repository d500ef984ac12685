// Fuzz target: mesh import (Polyhedron::loadMesh, assimp) of a .stl file, binary or ASCII.

#include "tests/fuzz/fuzz_mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return handey::fuzz::fuzzMesh("stl", data, size);
}
