#include "core/perception/depth_map.hpp"

#include <algorithm>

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

}  // namespace handey
