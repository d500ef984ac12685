#include "core/perception/capture_frame.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/common/format.hpp"

namespace handey {

CaptureFrame frameFromSupport(const DepthMap& map, const CaptureFrameOptions& options) {
  CaptureFrame frame;
  const int valid = map.validCount();
  if (valid == 0) {
    frame.reason = "the map has no valid pixel";
    return frame;
  }
  frame.plane = findSupportPlane(map, options.plane);
  const SupportPlane& plane = frame.plane;
  const double fraction = static_cast<double>(plane.inliers.size()) / valid;
  if (!plane.found || fraction < options.min_inlier_fraction) {
    frame.reason =
        "no support plane: the largest plane holds " +
        std::to_string(static_cast<int>(std::lround(100.0 * fraction))) +
        "% of the points, fewer than " +
        std::to_string(static_cast<int>(std::lround(100.0 * options.min_inlier_fraction))) + "%";
    return frame;
  }
  // The objects: what stands on the plane, on the sensor's side.
  std::vector<Eigen::Vector3d> above;
  for (int v = 0; v < map.height(); ++v) {
    for (int u = 0; u < map.width(); ++u) {
      if (!map.valid(u, v)) continue;
      const Eigen::Vector3d p = map.pointWorld(u, v);
      const double h = plane.height(p);
      if (h > options.min_height && h < options.max_height) above.push_back(p);
    }
  }
  frame.object_points = static_cast<int>(above.size());
  if (above.empty()) {
    frame.reason = "nothing stands on the support plane (no point between " +
                   shortNumber(options.min_height * 1000.0) + " mm and " +
                   shortNumber(options.max_height * 1000.0) + " mm above it)";
    return frame;
  }
  // z: the plane's normal (towards the sensor); x: the camera's x axis laid on the plane
  // (its y when x is nearly the normal); the origin under the middle of the objects.
  const Eigen::Vector3d z = plane.normal.normalized();
  const Eigen::Matrix3d cam = map.camera().pose.linear();
  Eigen::Vector3d x = cam.col(0) - cam.col(0).dot(z) * z;
  if (x.norm() < 1e-3) x = cam.col(1) - cam.col(1).dot(z) * z;
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : above) mean += p;
  mean /= static_cast<double>(above.size());
  const Eigen::Vector3d origin = mean - plane.height(mean) * z;
  frame.world_in_map.linear().col(0) = x;
  frame.world_in_map.linear().col(1) = y;
  frame.world_in_map.linear().col(2) = z;
  frame.world_in_map.translation() = origin;
  // The V-area: the objects' extent in the new frame, from the table up.
  const Pose to_world = frame.world_in_map.inverse();
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& p : above) box.extend(to_world * p);
  const Eigen::Vector3d pad(options.margin, options.margin, options.margin);
  frame.v_area.min = box.min() - pad;
  frame.v_area.max = box.max() + pad;
  frame.v_area.min.z() = 0.0;
  frame.found = true;
  return frame;
}

DepthMap inCaptureFrame(const DepthMap& map, const CaptureFrame& frame) {
  DepthMap out = map;
  out.setCameraPose(frame.world_in_map.inverse() * map.camera().pose);
  return out;
}

}  // namespace handey
