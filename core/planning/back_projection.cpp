#include "core/planning/back_projection.hpp"

#include <cmath>

#include "core/common/error.hpp"

namespace handey {

namespace {

Eigen::AlignedBox3d worldBounds(const Polyhedron& shape, const Pose& pose) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : shape.vertices()) box.extend(pose * v);
  return box;
}

}  // namespace

std::vector<GraspObstacle> backProject(const Scene& scene, const std::string& part,
                                       const Pose& goal_world, double reach) {
  HANDEY_THROW_UNLESS(goal_world.matrix().allFinite(), scene.source, "goal pose",
                      "the goal pose of " + part + " is not finite");
  HANDEY_THROW_UNLESS(std::isfinite(reach) && reach >= 0.0, scene.source, "reach",
                      "must be finite and >= 0");
  const Body* a = nullptr;
  for (const Body& b : scene.bodies()) a = b.name == part ? &b : a;
  HANDEY_THROW_UNLESS(a != nullptr && a->geometry != nullptr, scene.source, "part",
                      "no body named '" + part + "' with a geometry");
  Eigen::AlignedBox3d near = worldBounds(*a->geometry, goal_world);
  near.min().array() -= reach;
  near.max().array() += reach;
  const Pose carry = a->pose * goal_world.inverse();
  std::vector<GraspObstacle> out;
  for (const Body& b : scene.bodies()) {
    if (b.name == part || b.role == BodyRole::Clutter || b.geometry == nullptr) continue;
    if (!near.intersects(worldBounds(*b.geometry, b.pose))) continue;
    out.push_back({b.name + " (assembled)", b.geometry, carry * b.pose, true});
  }
  return out;
}

}  // namespace handey
