#include "core/world/contacts.hpp"

#include <Eigen/Geometry>

namespace handey {

std::vector<std::string> touchingBodies(const Scene& scene, const std::string& part,
                                        const Pose& pose, double gap) {
  const Body& body = scene.body(part);
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : body.geometry->vertices()) box.extend(pose * v);
  box.min().array() -= gap;
  box.max().array() += gap;
  std::vector<std::string> out;
  for (const Body& b : scene.bodies()) {
    if (b.name == part || b.role == BodyRole::Clutter || !b.geometry) continue;
    Eigen::AlignedBox3d other;
    for (const Eigen::Vector3d& v : b.geometry->vertices()) other.extend(b.pose * v);
    if (box.intersects(other)) out.push_back(b.name);
  }
  return out;
}

}  // namespace handey
