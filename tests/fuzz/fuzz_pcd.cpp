// Fuzz target: the PCD reader (ascii, binary, binary_compressed): readPcd (organized clouds to
// a depth map), readPcdPoints (any cloud) and readPcdField (a named extra field).

#include <cmath>
#include <string>

#include "core/perception/depth_io.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace handey;
  const std::string path = fuzz::writeTemp("cloud.pcd", data, size);
  DepthMap map;
  if (fuzz::readsOrRefuses("readPcd", [&] { map = readPcd(path); })) {
    const CameraModel& c = map.camera();
    if (c.width <= 1 || c.height <= 1 ||
        map.data().size() != static_cast<size_t>(c.width) * static_cast<size_t>(c.height)) {
      fuzz::fail("readPcd", "a map whose size is not its camera's");
    }
    if (!(std::isfinite(c.fx) && c.fx > 0 && std::isfinite(c.fy) && c.fy > 0 &&
          std::isfinite(c.cx) && std::isfinite(c.cy) && c.pose.matrix().allFinite())) {
      fuzz::fail("readPcd", "a camera with non-finite or non-positive intrinsics or pose");
    }
    if (map.validCount() == 0) fuzz::fail("readPcd", "a map without any valid pixel");
  }
  fuzz::readsOrRefuses("readPcdPoints", [&] { readPcdPoints(path); });
  fuzz::readsOrRefuses("readPcdField", [&] { readPcdField(path, "label"); });
  return 0;
}
