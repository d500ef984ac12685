#pragma once
// A world frame for a capture that has none (a PCD saved by another program, a BOP image
// without extrinsics): the dominant support plane the objects stand on becomes the table at
// z = 0, and the region above it where the objects are becomes the V-area, so that the
// localizer can search a region and take parts as resting on the table, as it does in a
// workcell whose camera is calibrated.

#include <string>

#include "core/common/pose.hpp"
#include "core/perception/cloud_segmentation.hpp"
#include "core/perception/depth_map.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct CaptureFrameOptions {
  PlaneFitOptions plane;
  /// Points this far above the plane, and up to max_height, count as the objects (m).
  double min_height = 0.008;
  double max_height = 0.5;
  /// The V-area reaches this far around the objects' points and above the highest (m).
  double margin = 0.02;
  /// Fewer inliers than this fraction of the valid pixels: no support plane.
  double min_inlier_fraction = 0.1;
};

struct CaptureFrame {
  bool found = false;
  std::string reason;  ///< why not, when !found
  SupportPlane plane;  ///< in the map's own world frame
  /// The new world (z up from the plane, the origin under the objects' middle, x along the
  /// camera's x as seen from above) in the map's own world frame.
  Pose world_in_map = Pose::Identity();
  AxisBox v_area;         ///< in the new world frame
  int object_points = 0;  ///< the points between min_height and max_height above the plane
};

/// The support plane of the map and the world frame built on it. found = false (with the
/// reason) when no plane holds min_inlier_fraction of the valid pixels, or nothing stands on it.
CaptureFrame frameFromSupport(const DepthMap& map, const CaptureFrameOptions& options = {});

/// The same map with its camera placed in the new world: its pose is world_in_map^-1 times
/// the old one; the depths do not change.
DepthMap inCaptureFrame(const DepthMap& map, const CaptureFrame& frame);

}  // namespace handey
