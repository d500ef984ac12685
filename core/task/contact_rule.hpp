#pragma once
// The contact rule, one for the planner and for validation: during a move that lists contact
// bodies (a lift off what the part rests on, a descent into its place, a put-down), the held
// part may touch those bodies (reach into one by at most kContactTolerance) anywhere along the
// move, so that it can slide along a wall into a slot or a hole; within kContactReach of the
// move's contact end (where it rests or is released) it may overlap them freely. Every other
// pair that collides, and any pair during a move that lists none, is a collision.

#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/pose.hpp"
#include "core/task/plan.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// How deep a touch may be (m): faces against faces, with a margin for rounding and for the
/// faceted meshes of curved parts.
constexpr double kContactTolerance = 0.0005;

/// How deep the part, placed at `part_world`, reaches into `body` of `world` (m; 0 when they
/// are apart or only touch).
double contactDepth(const Scene& world, const std::string& part, const Pose& part_world,
                    const std::string& body);

/// The pairs of `report` (from a check with all_pairs, the held part at `part_world`) that
/// break the rule: all but (held part, a listed contact) within `tolerance`, or within the
/// contact end's window (`in_window`) at any depth. `deepest` (optional) gets the deepest
/// accepted contact.
std::vector<std::pair<std::string, std::string>> contactViolations(
    const CollisionReport& report, const Scene& world, const HeldPart* held, const Pose& part_world,
    const std::vector<std::string>& contacts, double tolerance, bool in_window,
    double* deepest = nullptr);

}  // namespace handey
