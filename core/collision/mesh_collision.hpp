#pragma once
// Collision and distance between two polyhedra placed at poses (FCL bounding-volume
// hierarchies of OBBRSS). The free functions build the hierarchies on every call and cache
// nothing; CollisionMesh keeps one built hierarchy for repeated queries on the same shape.

#include <Eigen/Core>
#include <memory>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

/// True when the surfaces of `a` (placed at `pa`) and `b` (at `pb`) intersect or touch, or
/// when one closed solid lies entirely inside the other (FCL tests surfaces only, so that
/// case is decided by a point-containment test). An empty polyhedron collides with nothing.
/// Throws InputError when a pose is not finite.
bool meshesCollide(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb);

/// The closest points of two placed polyhedra, in the world frame.
struct MeshDistance {
  double distance = 0.0;  ///< 0 when the meshes collide (as meshesCollide says)
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();  ///< on a's surface (unset when colliding)
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();  ///< on b's surface (unset when colliding)
};

/// Smallest distance between the surfaces of two placed polyhedra and where it is reached;
/// distance 0 when they collide. Throws InputError for an empty polyhedron or a non-finite pose.
MeshDistance meshClosestPoints(const Polyhedron& a, const Pose& pa, const Polyhedron& b,
                               const Pose& pb);

/// meshClosestPoints(...).distance.
double meshDistance(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb);

/// A polyhedron with its bounding-volume hierarchy built once (building it is most of the
/// cost of a query: about 15 ms for 3,500 triangles). Immutable and cheap to copy (the
/// hierarchy is shared).
class CollisionMesh {
 public:
  explicit CollisionMesh(PolyhedronPtr shape);

  const Polyhedron& shape() const { return *shape_; }
  /// As meshesCollide, with this mesh at `pose` and `other` at `other_pose`.
  bool collides(const Pose& pose, const CollisionMesh& other, const Pose& other_pose) const;
  /// As meshClosestPoints, with this mesh as `a`.
  MeshDistance closestPoints(const Pose& pose, const CollisionMesh& other,
                             const Pose& other_pose) const;

 private:
  struct Hierarchy;
  PolyhedronPtr shape_;
  std::shared_ptr<const Hierarchy> hierarchy_;
};

}  // namespace handey
