#pragma once
// How deep two placed polyhedra interpenetrate, to tell parts that merely touch (an
// assembly, faces against faces) from parts that overlap. FCL's contact depths are not
// meaningful for coplanar touching faces, so the depth is measured directly: points of each
// surface (vertices, edge points, face points) that lie inside the other solid, and their
// distance to its surface (FCL distance against a bounding-volume hierarchy).

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

/// Largest depth of a surface point of one solid inside the other (metres); 0 when they are
/// apart or only touch. Points are sampled along edges every `spacing` metres (default:
/// 1/100 of the smaller solid's bounding-box diagonal).
double penetrationDepth(const Polyhedron& a, const Pose& pa, const Polyhedron& b, const Pose& pb,
                        double spacing = 0.0);

}  // namespace handey
