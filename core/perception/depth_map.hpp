#pragma once
// A range-finder depth map: a pinhole camera model and, per pixel, the depth along the
// optical axis (metres; 0 = no return). The paper's "depth map in standard units".

#include <Eigen/Core>
#include <vector>

#include "core/common/pose.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// Pinhole camera; the optical frame has z along the view direction, x right, y down.
struct CameraModel {
  int width = 640;
  int height = 480;
  double fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5;  // pixels
  double min_range = 0.3;
  double max_range = 3.0;
  Pose pose = Pose::Identity();  ///< optical frame in the world

  static CameraModel fromRangeFinder(const RangeFinderSpec& spec);
  /// Pixel coordinates (u right, v down) of a point in the optical frame (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const {
    return {fx * p_camera.x() / p_camera.z() + cx, fy * p_camera.y() / p_camera.z() + cy};
  }
  /// Point in the optical frame seen at pixel (u, v) with depth z.
  Eigen::Vector3d unproject(double u, double v, double z) const {
    return {(u - cx) * z / fx, (v - cy) * z / fy, z};
  }
};

class DepthMap {
 public:
  DepthMap() = default;
  explicit DepthMap(const CameraModel& camera)
      : camera_(camera), depth_(static_cast<size_t>(camera.width) * camera.height, 0.0f) {}

  const CameraModel& camera() const { return camera_; }
  /// The camera placed elsewhere in the world (a frame built on the table, the camera's own):
  /// the depths do not change.
  void setCameraPose(const Pose& pose) { camera_.pose = pose; }
  int width() const { return camera_.width; }
  int height() const { return camera_.height; }
  /// Depth at column u, row v (metres along the optical axis; 0 = no return).
  float at(int u, int v) const { return depth_[static_cast<size_t>(v) * camera_.width + u]; }
  float& at(int u, int v) { return depth_[static_cast<size_t>(v) * camera_.width + u]; }
  bool valid(int u, int v) const { return at(u, v) > 0.0f; }
  const std::vector<float>& data() const { return depth_; }
  std::vector<float>& data() { return depth_; }

  /// The 3-D point of a valid pixel, in the optical frame and in the world.
  Eigen::Vector3d pointCamera(int u, int v) const { return camera_.unproject(u, v, at(u, v)); }
  Eigen::Vector3d pointWorld(int u, int v) const { return camera_.pose * pointCamera(u, v); }
  /// Number of pixels with a return.
  int validCount() const;

 private:
  CameraModel camera_;
  std::vector<float> depth_;
};

/// Pixels where two depth maps of the same camera disagree beyond a `shift`-pixel shift: a
/// pixel of one counts when no pixel within `shift` of it in the other has the same validity
/// and a depth within `tolerance` (m). The larger count of both directions. Throws InputError
/// for maps of different sizes.
int viewDifference(const DepthMap& a, const DepthMap& b, int shift = 1, double tolerance = 0.003);

}  // namespace handey
