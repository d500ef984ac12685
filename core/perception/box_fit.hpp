#pragma once
// A box from a one-sided capture of it (two or three faces seen): the dominant planes, made
// mutually orthogonal, give the box's axes and seen faces; the points give the hidden extents.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/common/pose.hpp"

namespace handey {

struct BoxFitOptions {
  double plane_tolerance = 0.005;  ///< a point lies on a face within this (m)
  int iterations = 300;            ///< RANSAC samples per face
  /// A plane is a face only when it holds at least this fraction of the points.
  double min_face_fraction = 0.05;
  /// Faces 2 and 3 must be orthogonal to the ones found before within this (radians).
  double orthogonality_tolerance = 0.15;
  /// Extents are taken between these quantiles of the points' projections (robust to strays).
  double extent_quantile = 0.005;
  /// The sensor's position, used to orient a face outwards when no other face can.
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
  uint64_t seed = 1;
};

struct BoxFit {
  bool ok = false;  ///< at least one face was found
  /// Centre and axes of the box (rotation columns = axes x, y, z) in the points' frame.
  Pose pose = Pose::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< full size along the axes
  int faces = 0;                                   ///< seen faces found (1..3)
  /// Per seen face: the axis index (0..2) and the outward normal's sign along it.
  std::vector<int> face_axis;
  std::vector<int> face_sign;
  double explained_fraction = 0.0;  ///< points within plane_tolerance of a seen face
  double rms = 0.0;                 ///< of those points to their face
  /// The largest plane among the points no seen face explains, as a fraction of all points:
  /// a box leaves only scattered points (edges, noise); a prism or a curved body leaves faces.
  double largest_other_plane = 0.0;
};

/// Fits a box to points of its surface. Deterministic for a given seed; an empty or tiny
/// input gives ok = false.
BoxFit fitBox(const std::vector<Eigen::Vector3d>& points, const BoxFitOptions& options = {});

}  // namespace handey
