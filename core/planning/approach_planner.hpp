#pragma once
// The approach planner in the grasp plane (paper section 4.7): the hand comes to a grasp among
// objects nobody modelled. The grasp plane is midway between the two grasped faces; the
// fingers stay parallel to it and centred on it, so the gripper has three degrees of freedom
// there (x, z along the approach, and the turn theta about the plane's normal). Obstacles are
// the depth-map points inside the slab each gripper part sweeps, projected into the plane
// (so unmodelled clutter counts). A potential field attracts the grip point to the grasp and
// repels the projected gripper parts from the projected points; local minima are detected and
// left by seeded random walks, or reported.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/depth_map.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct ApproachRequest {
  /// The grip point's frame at the grasp, in the world (axes of the gripper frame G: z the
  /// approach direction, y the closing direction, i.e. the grasp plane's normal).
  Pose grasp = Pose::Identity();
  GripperSpec gripper;
  /// The opening of the fingers during the approach (m); negative: fully open.
  double opening = -1.0;
  /// Obstacle points in the world (e.g. depthMapPoints of the range finder's map).
  std::vector<Eigen::Vector3d> points;
  /// The path starts where the grip point, backed away from the grasp against the approach
  /// direction, leaves this box (the V-area); without it (empty box), `retreat` metres back.
  AxisBox region;
  double retreat = 0.15;
  /// With a region: the path starts no farther back than this (m), even where the region
  /// reaches farther (the gross motion that brings the hand there avoids what was seen).
  double max_retreat = std::numeric_limits<double>::infinity();
  double clearance = 0.003;  ///< every gripper part stays this far from every point (m)
  double influence = 0.03;   ///< points farther than this do not repel (m)
  double step = 0.002;       ///< path resolution (m; radians times the gripper length)
  int max_steps = 3000;
  int max_escapes = 25;       ///< random walks out of local minima before giving up
  double resolution = 0.001;  ///< cell of the distance fields in the plane (m)
  uint64_t seed = 1;
  /// Checked every 25 steps of the descent: a stopped search reports Timeout or Cancelled.
  StopCondition stop;
};

/// A configuration in the grasp plane: the grip point at (x, z) of the plane frame (the grasp's
/// grip-point frame) turned by theta about its y axis. (0, 0, 0) is the grasp.
struct PlaneConfig {
  double x = 0.0, z = 0.0, theta = 0.0;
};

struct ApproachReport {
  bool ok = false;
  std::vector<PlaneConfig> plane_path;  ///< start first, the grasp last
  std::vector<Pose> path;               ///< the grip point's frame in the world, per config
  double min_clearance = 0.0;  ///< smallest distance (m) from a gripper part to a slab point
  int steps = 0;
  int escapes = 0;
  bool trapped = false;     ///< stopped in a local minimum it could not leave
  PlaneConfig trap;         ///< where, when trapped
  int obstacle_points = 0;  ///< points inside the gripper's slabs
  /// Ok with a path; NoSolution with why there is none (a blocked grasp or start, a trap);
  /// Timeout or Cancelled.
  StageReport stage;
};

/// The valid pixels of a depth map as points in the world (every `stride`-th row and column).
std::vector<Eigen::Vector3d> depthMapPoints(const DepthMap& map, int stride = 1);

/// Points on the surface of a solid placed at `pose` (world), about `spacing` apart, only those
/// inside `within` (world box): how back-projected bodies of the assembly join the depth
/// points as approach obstacles. Throws InputError for spacing <= 0 or a non-finite pose.
std::vector<Eigen::Vector3d> surfacePoints(const Polyhedron& shape, const Pose& pose,
                                           double spacing, const Eigen::AlignedBox3d& within);

/// Plans the approach. Throws InputError for a non-finite grasp pose or point, a bad gripper
/// spec, or non-positive step, clearance < 0, influence <= clearance, resolution <= 0.
ApproachReport planApproach(const ApproachRequest& request);

}  // namespace handey
