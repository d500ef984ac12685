#include "core/collision/mesh_collision.hpp"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/fcl_internal.hpp"
#include "core/common/error.hpp"

namespace handey {

using detail::Bvh;
using detail::makeBvh;

struct CollisionMesh::Hierarchy {
  std::shared_ptr<Bvh> model;  // null for a polyhedron without triangles
};

namespace {

void requireFinite(const Polyhedron& poly, const Pose& pose) {
  if (!isFinite(pose)) throw InputError(poly.source(), "pose", "pose of the mesh is not finite");
}

// With no surface contact, either the solids are apart or one encloses the other; one
// vertex of each, tested against the other solid, tells which.
bool oneInsideOther(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb) {
  const Pose a_in_b = pb.inverse() * pa;
  if (b.isClosed() && b.contains(a_in_b * a.vertices().front())) return true;
  return a.isClosed() && a.contains(a_in_b.inverse() * b.vertices().front());
}

bool collide(const Polyhedron& a, const std::shared_ptr<Bvh>& bvh_a, const Pose& pa,
             const Polyhedron& b, const std::shared_ptr<Bvh>& bvh_b, const Pose& pb) {
  requireFinite(a, pa);
  requireFinite(b, pb);
  if (!bvh_a || !bvh_b) return false;
  fcl::CollisionObjectd object_a(bvh_a, pa);
  fcl::CollisionObjectd object_b(bvh_b, pb);
  fcl::CollisionRequestd request;  // one contact is enough to answer yes
  fcl::CollisionResultd result;
  fcl::collide(&object_a, &object_b, request, result);
  if (result.isCollision()) return true;
  return oneInsideOther(a, pa, b, pb);
}

MeshDistance closest(const Polyhedron& a, const std::shared_ptr<Bvh>& bvh_a, const Pose& pa,
                     const Polyhedron& b, const std::shared_ptr<Bvh>& bvh_b, const Pose& pb) {
  requireFinite(a, pa);
  requireFinite(b, pb);
  if (!bvh_a) throw InputError(a.source(), "", "mesh has no triangles");
  if (!bvh_b) throw InputError(b.source(), "", "mesh has no triangles");
  MeshDistance out;
  if (collide(a, bvh_a, pa, b, bvh_b, pb)) return out;
  fcl::CollisionObjectd object_a(bvh_a, pa);
  fcl::CollisionObjectd object_b(bvh_b, pb);
  fcl::DistanceRequestd request;
  request.enable_nearest_points = true;
  fcl::DistanceResultd result;
  fcl::distance(&object_a, &object_b, request, result);
  out.distance = std::max(0.0, result.min_distance);
  out.point_a = result.nearest_points[0];
  out.point_b = result.nearest_points[1];
  return out;
}

}  // namespace

bool meshesCollide(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb) {
  requireFinite(a, pa);
  requireFinite(b, pb);
  if (a.triangles().empty() || b.triangles().empty()) return false;
  return collide(a, makeBvh(a), pa, b, makeBvh(b), pb);
}

MeshDistance meshClosestPoints(const Polyhedron& a, const Pose& pa, const Polyhedron& b,
                               const Pose& pb) {
  requireFinite(a, pa);
  requireFinite(b, pb);
  return closest(a, makeBvh(a), pa, b, makeBvh(b), pb);
}

double meshDistance(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb) {
  return meshClosestPoints(a, pa, b, pb).distance;
}

CollisionMesh::CollisionMesh(PolyhedronPtr shape) : shape_(std::move(shape)) {
  if (!shape_) shape_ = std::make_shared<const Polyhedron>();
  auto hierarchy = std::make_shared<Hierarchy>();
  hierarchy->model = makeBvh(*shape_);
  hierarchy_ = std::move(hierarchy);
}

bool CollisionMesh::collides(const Pose& pose, const CollisionMesh& other,
                             const Pose& other_pose) const {
  return collide(*shape_, hierarchy_->model, pose, *other.shape_, other.hierarchy_->model,
                 other_pose);
}

MeshDistance CollisionMesh::closestPoints(const Pose& pose, const CollisionMesh& other,
                                          const Pose& other_pose) const {
  return closest(*shape_, hierarchy_->model, pose, *other.shape_, other.hierarchy_->model,
                 other_pose);
}

namespace detail {

std::shared_ptr<Bvh> makeBvh(const std::vector<Eigen::Vector3d>& vertices,
                             const std::vector<Eigen::Vector3i>& triangles) {
  if (triangles.empty()) return nullptr;
  auto model = std::make_shared<Bvh>();
  std::vector<fcl::Triangle> tris;
  tris.reserve(triangles.size());
  for (const Eigen::Vector3i& t : triangles) tris.emplace_back(t[0], t[1], t[2]);
  model->beginModel(static_cast<int>(tris.size()), static_cast<int>(vertices.size()));
  model->addSubModel(vertices, tris);
  model->endModel();
  model->computeLocalAABB();
  return model;
}

std::shared_ptr<Bvh> makeBvh(const Polyhedron& poly) {
  return makeBvh(poly.vertices(), poly.triangles());
}

}  // namespace detail
}  // namespace handey
