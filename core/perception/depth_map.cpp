#include "core/perception/depth_map.hpp"

#include <algorithm>
#include <cmath>

#include "core/common/error.hpp"

namespace handey {

CameraModel CameraModel::fromRangeFinder(const RangeFinderSpec& spec) {
  CameraModel c;
  c.width = spec.width;
  c.height = spec.height;
  c.fx = spec.fx;
  c.fy = spec.fy;
  c.cx = spec.cx;
  c.cy = spec.cy;
  c.min_range = spec.min_range;
  c.max_range = spec.max_range;
  c.pose = spec.pose;
  return c;
}

int DepthMap::validCount() const {
  return static_cast<int>(
      std::count_if(depth_.begin(), depth_.end(), [](float d) { return d > 0.0f; }));
}

int viewDifference(const DepthMap& a, const DepthMap& b, int shift, double tolerance) {
  HANDEY_THROW_UNLESS(a.width() == b.width() && a.height() == b.height(), "", "depth",
                      "the two depth maps differ in size");
  const int w = a.width(), h = a.height();
  auto count = [&](const DepthMap& x, const DepthMap& y) {
    int n = 0;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const double dx = x.data()[static_cast<size_t>(v) * w + u];
        bool matched = false;
        for (int dv = -shift; dv <= shift && !matched; ++dv) {
          for (int du = -shift; du <= shift && !matched; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
            const double dy = y.data()[static_cast<size_t>(vv) * w + uu];
            matched = (dx > 0.0) == (dy > 0.0) && (dx <= 0.0 || std::abs(dx - dy) <= tolerance);
          }
        }
        if (!matched) ++n;
      }
    }
    return n;
  };
  return std::max(count(a, b), count(b, a));
}

}  // namespace handey
