#pragma once
// Grasps of a part free among the scene's real bodies, split by whether a back-projected body
// of the assembly (the part at its goal) rules them out: the monitor's and the teleoperation
// panel's tests grasp a part the way that will not allow the assembly, and the way that will.

#include <vector>

#include "core/planning/back_projection.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/robot/ik.hpp"
#include "core/world/scene.hpp"

namespace handey::test {

struct SplitGrasps {
  std::vector<Grasp> allowed;   ///< valid with the assembly back-projected too
  std::vector<Grasp> blocking;  ///< valid without it, "blocks the assembly" with it
};

inline SplitGrasps graspsByAssembly(const Scene& scene, const std::string& part, const Pose& goal,
                                    const IkSolver& ik, double reach = 0.25) {
  const Body& a = scene.body(part);
  GraspRequest request;
  request.part = a.geometry;
  request.part_name = part;
  request.part_pose = a.pose;
  request.gripper = scene.gripper;
  for (const Body& body : scene.bodies()) {
    if (body.name == part || body.role == BodyRole::Clutter) continue;
    request.obstacles.push_back({body.name, body.geometry, body.pose, false});
  }
  const Pose mount_inverse = scene.gripper.mount_pose.inverse();
  request.reachable = [&](const Pose& g) { return ik.solve(g * mount_inverse).ok(); };
  const GraspReport free = planGrasps(request);
  for (GraspObstacle& o : backProject(scene, part, goal, reach))
    request.obstacles.push_back(std::move(o));
  const GraspReport assembled = planGrasps(request);
  SplitGrasps out;
  for (const Grasp& g : free.grasps) {
    if (!g.valid) continue;
    for (const Grasp& h : assembled.grasps) {
      if (h.edge != g.edge || h.face != g.face || h.centred != g.centred) continue;
      if (h.reason == GraspRejection::BlocksAssembly) out.blocking.push_back(g);
      if (h.valid) out.allowed.push_back(g);
    }
  }
  return out;
}

}  // namespace handey::test
