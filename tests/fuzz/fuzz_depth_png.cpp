// Fuzz target: readDepthPng's image half: the PNG bytes vary, the camera JSON is a valid
// 64 x 48 one (fuzz_depth_camera varies the JSON).

#include "tests/fuzz/fuzz_depth.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const fuzz::DepthPair& fixed = fuzz::fixedDepthPair();
  const std::string png = fuzz::writeTemp("depth.png", data, size);
  DepthMap map;
  if (fuzz::readsOrRefuses("readDepthPng (PNG)", [&] { map = readDepthPng(png, fixed.camera); })) {
    fuzz::checkDepthMap(map);
  }
  return 0;
}
