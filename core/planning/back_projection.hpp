#pragma once
// Back-projection of the assembly (paper section 4.6.2): the bodies that will surround a part
// in the final assembly, carried into the part's current frame as virtual obstacles, so that
// a grasp that is free among them is one that still permits the assembly.

#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// The scene's bodies near part `part` at its goal pose `goal_world` (world bounding boxes
/// within `reach` metres of the part's, e.g. the gripper's length), each moved by the motion
/// that takes the goal pose to the part's current pose in the scene: pose' = now * goal^-1 *
/// pose. Named "<body> (assembled)" and flagged `assembly`. The part itself, clutter and the
/// robot are left out. Throws InputError for an unknown part, a non-finite goal pose or reach.
std::vector<GraspObstacle> backProject(const Scene& scene, const std::string& part,
                                       const Pose& goal_world, double reach);

}  // namespace handey
