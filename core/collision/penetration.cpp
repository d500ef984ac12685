#include "core/collision/penetration.hpp"

#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>

#include "core/collision/fcl_internal.hpp"
#include "core/collision/mesh_collision.hpp"

namespace handey {
namespace {

// Points of `poly`'s surface in its own frame: vertices, points along every mesh edge and
// the centroid of every triangle.
std::vector<Eigen::Vector3d> surfaceSamples(const Polyhedron& poly, double spacing) {
  std::vector<Eigen::Vector3d> out(poly.vertices().begin(), poly.vertices().end());
  for (const Eigen::Vector3i& t : poly.triangles()) {
    const Eigen::Vector3d& p0 = poly.vertices()[t[0]];
    const Eigen::Vector3d& p1 = poly.vertices()[t[1]];
    const Eigen::Vector3d& p2 = poly.vertices()[t[2]];
    out.push_back((p0 + p1 + p2) / 3.0);
    for (const auto& [u, v] : {std::pair{p0, p1}, std::pair{p1, p2}, std::pair{p2, p0}}) {
      const int steps = static_cast<int>(std::ceil((v - u).norm() / spacing));
      for (int k = 1; k < steps; ++k) out.push_back(u + (v - u) * (static_cast<double>(k) / steps));
    }
  }
  return out;
}

// Deepest sample of `from` (placed at p_from) inside `into` (placed at p_into).
double deepestInside(const Polyhedron& from, const Pose& p_from, const Polyhedron& into,
                     const Pose& p_into, double spacing) {
  if (!into.isClosed()) return 0.0;
  const Pose from_in_into = p_into.inverse() * p_from;
  fcl::CollisionObjectd surface(detail::makeBvh(into), Pose::Identity());
  auto probe_shape = std::make_shared<fcl::Sphered>(1e-9);
  double depth = 0.0;
  for (const Eigen::Vector3d& local : surfaceSamples(from, spacing)) {
    const Eigen::Vector3d p = from_in_into * local;
    if (!into.contains(p)) continue;
    Pose at = Pose::Identity();
    at.translation() = p;
    fcl::CollisionObjectd probe(probe_shape, at);
    fcl::DistanceRequestd request;
    fcl::DistanceResultd result;
    fcl::distance(&probe, &surface, request, result);
    depth = std::max(depth, std::max(0.0, result.min_distance));
  }
  return depth;
}

}  // namespace

double penetrationDepth(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb,
                        double spacing) {
  if (!meshesCollide(a, pa, b, pb)) return 0.0;
  if (spacing <= 0.0) {
    spacing = 0.01 * std::min(a.bounds().diagonal().norm(), b.bounds().diagonal().norm());
  }
  return std::max(deepestInside(a, pa, b, pb, spacing), deepestInside(b, pb, a, pa, spacing));
}

}  // namespace handey
