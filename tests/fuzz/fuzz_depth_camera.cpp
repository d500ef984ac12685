// Fuzz target: readDepthPng's camera half: the BOP camera JSON varies, the PNG is a valid
// 64 x 48 16-bit depth map.

#include "tests/fuzz/fuzz_depth.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const fuzz::DepthPair& fixed = fuzz::fixedDepthPair();
  const std::string camera = fuzz::writeTemp("camera.json", data, size);
  DepthMap map;
  if (fuzz::readsOrRefuses("readDepthPng (camera)",
                           [&] { map = readDepthPng(fixed.png, camera); })) {
    fuzz::checkDepthMap(map);
  }
  return 0;
}
