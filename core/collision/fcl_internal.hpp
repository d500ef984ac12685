#pragma once
// FCL plumbing shared by the collision module (internal: only core/collision/*.cpp include it).

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/math/bv/OBBRSS.h>

#include <memory>

#include "core/geometry/polyhedron.hpp"

namespace handey::detail {

using Bvh = fcl::BVHModel<fcl::OBBRSSd>;

/// The polyhedron's triangles as an FCL bounding-volume hierarchy (with its local AABB);
/// null for a polyhedron without triangles.
std::shared_ptr<Bvh> makeBvh(const Polyhedron& poly);
/// The same from bare vertices and triangles; null without triangles.
std::shared_ptr<Bvh> makeBvh(const std::vector<Eigen::Vector3d>& vertices,
                             const std::vector<Eigen::Vector3i>& triangles);

}  // namespace handey::detail
