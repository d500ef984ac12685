#pragma once
// Stable placements of a part on a horizontal table (paper section 4.7): the faces of the
// part's convex hull (coplanar hull facets merged) on which it rests without tipping, each with
// its stability margin, and the pose of the part resting on one, turned by phi about the
// vertical. The planner's use of them (where to put a part down, which turns fit the regrasp
// area) is in core/planning/placements.hpp.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

struct Placement {
  int index = -1;      ///< position in the list computePlacements returns
  int hull_face = -1;  ///< the face of the part's convex hull it rests on
  /// Outward unit normal of that face in the part frame: it points down, into the table.
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double offset = 0.0;  ///< the face's plane: normal . x = offset (part frame)
  Loop outline;         ///< the hull face's polygon (part frame), counter-clockwise about normal
  double area = 0.0;    ///< of the hull face
  /// The centre of mass projected along the normal onto the face's plane (part frame).
  Eigen::Vector3d com_foot = Eigen::Vector3d::Zero();
  /// Signed distance (m) of com_foot from the polygon's boundary: positive inside. The part
  /// rests stably when it is positive; the larger, the further it may be tilted before it tips.
  double margin = 0.0;
  double com_height = 0.0;  ///< height of the centre of mass above the table
  /// Faces of the part lying in the plane: the ones that touch the table.
  std::vector<int> touching_faces;
  bool stable = false;

  /// Pose of the part frame in a table frame whose origin is com_foot's place on the table
  /// (z up, the table top at z = 0), turned by phi (rad) about the vertical. phi = 0 turns the
  /// part's hull face normal straight down by the shortest rotation.
  Pose onTable(double phi) const;
};

/// Every face of the part's convex hull as a placement: the stable ones first, by decreasing
/// margin (ties by hull face), then the unstable ones. `source` names the part in messages.
/// Throws InputError (source, field "mesh") for a part that is not closed, has no volume, or
/// whose centre of mass does not lie strictly inside its hull (an inconsistent mesh: inverted
/// or overlapping shells).
std::vector<Placement> computePlacements(const Polyhedron& part, const std::string& source = "");

/// The stable placements only (a prefix of computePlacements's list).
std::vector<Placement> stablePlacements(const Polyhedron& part, const std::string& source = "");

/// World pose of the part resting on `placement` with its com_foot at `spot` (a point of the
/// table top), turned by phi about the vertical.
Pose placementPose(const Placement& placement, double phi, const Eigen::Vector3d& spot);

/// The rotation that turns the placement's hull face straight down by the shortest rotation
/// (onTable(0)'s), and how far the part must rise so that its lowest vertex is on the table.
Eigen::Matrix3d downRotation(const Placement& placement);
double restingLift(const Polyhedron& part, const Eigen::Matrix3d& rotation);

/// The stable placements whose margin is at least `min_margin` (m), in the order of the hull's
/// faces: the localizer's resting hypotheses and the localization benchmark's scenes.
std::vector<Placement> placementsByHullFace(const Polyhedron& part, double min_margin);

}  // namespace handey
