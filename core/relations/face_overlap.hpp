#pragma once
// Whether two planar faces that should touch (an "against" relation) actually overlap.

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

/// Area of the intersection of face `face_a` of `a` (placed in B's frame at `a_in_b`) and face
/// `face_b` of `b`, both projected into the plane of face_b (holes respected).
double faceOverlapArea(const Polyhedron& a, int face_a, const Pose& a_in_b, const Polyhedron& b,
                       int face_b);

}  // namespace handey
