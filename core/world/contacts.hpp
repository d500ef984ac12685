#pragma once
// Which modelled bodies a part touches at a pose, by bounding boxes: what it rests on or is
// pressed against, the pairs a planner, a validator or the monitor lets touch.

#include <string>
#include <vector>

#include "core/world/scene.hpp"

namespace handey {

/// The scene's bodies (not clutter, not the part itself) whose world bounding boxes come
/// within `gap` metres of the part's bounding box with the part at `pose`. Throws InputError
/// for an unknown part.
std::vector<std::string> touchingBodies(const Scene& scene, const std::string& part,
                                        const Pose& pose, double gap = 0.002);

}  // namespace handey
