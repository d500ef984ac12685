#pragma once
// The fixed halves of the depth-PNG fuzz targets: a valid 64 x 48 camera JSON, and a valid
// 16-bit PNG of that size (written by writeDepthPng), so that each target varies one file only.

#include <cmath>
#include <string>

#include "core/perception/depth_io.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace handey::fuzz {

constexpr int kDepthWidth = 64;
constexpr int kDepthHeight = 48;

struct DepthPair {
  std::string png;
  std::string camera;
};

/// Written once per process into tempDir(): depth.fixed.png and camera.fixed.json.
inline const DepthPair& fixedDepthPair() {
  static const DepthPair pair = [] {
    CameraModel camera;
    camera.width = kDepthWidth;
    camera.height = kDepthHeight;
    camera.fx = camera.fy = 52.5;
    camera.cx = 31.5;
    camera.cy = 23.5;
    DepthMap map(camera);
    for (int v = 0; v < kDepthHeight; ++v) {
      for (int u = 0; u < kDepthWidth; ++u) {
        map.at(u, v) = (u + v) % 9 == 0 ? 0.0f : static_cast<float>(1.0 + 0.01 * u - 0.005 * v);
      }
    }
    DepthPair p{(tempDir() / "depth.fixed.png").string(),
                (tempDir() / "camera.fixed.json").string()};
    mustSucceed("writeDepthPng of the fixed depth map",
                [&] { writeDepthPng(map, p.png, p.camera); });
    return p;
  }();
  return pair;
}

/// What every map that reads must satisfy.
inline void checkDepthMap(const DepthMap& map) {
  const CameraModel& c = map.camera();
  if (c.width <= 0 || c.height <= 0 ||
      map.data().size() != static_cast<size_t>(c.width) * static_cast<size_t>(c.height)) {
    fail("readDepthPng", "a map whose size is not its camera's");
  }
  if (!(c.fx > 0 && c.fy > 0 && std::isfinite(c.cx) && std::isfinite(c.cy) &&
        c.pose.matrix().allFinite())) {
    fail("readDepthPng", "a camera with non-finite or non-positive intrinsics or pose");
  }
  for (const float d : map.data()) {
    if (!std::isfinite(d) || d < 0.0f) fail("readDepthPng", "a negative or non-finite depth");
  }
}

}  // namespace handey::fuzz
