#pragma once
// The proper rigid symmetries of a polyhedral part: the motions that map it onto itself. A
// localizer cannot tell these poses apart, so it reports them as equivalent and scores a pose
// against the truth up to them.

#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

/// Rigid motions T (in the model's frame, rotations only, no mirrors) with T(model) = model:
/// every face-edge corner maps onto a corner and every edge onto an edge of the same length
/// and dihedral, within `relative_tolerance` x the bounding-box diagonal. The identity comes
/// first; the rest are ordered by rotation angle, then axis. A model without edges (a smooth
/// mesh) gets the identity alone.
std::vector<Pose> symmetryTransforms(const Polyhedron& model, double relative_tolerance = 1e-5);

/// How far a rigid motion (in the model's frame) moves the part's surface off itself: the
/// larger of the two one-sided distances between the surface and its moved copy (a Hausdorff
/// distance), over points spaced about `spacing` on every triangle, edge and corner. 0 for
/// a symmetry; for a nearly symmetric part (a chamfer 3 mm larger on one side) the size of the
/// difference. A motion that is not a symmetry of a part with fine detail nearer than
/// `spacing` may read a little low. Infinity for an empty model or more than 4 million
/// point-triangle tests (spacing grown until there are fewer is tried first).
double surfaceDeviation(const Polyhedron& model, const Pose& motion, double spacing = 0.001);

}  // namespace handey
