#include "core/world/scene_digest.hpp"

namespace handey {

void addToDigest(Digest& d, const GripperSpec& g) {
  d.add(g.mount_pose);
  d.add(g.opening_min);
  d.add(g.opening_max);
  d.add(g.finger);
  d.add(g.cross_piece);
  d.add(g.force_sensor);
  d.add(g.grip_depth);
}

void addToDigest(Digest& d, const Body& b) {
  d.add(b.name);
  d.add(static_cast<int>(b.role));
  d.add(static_cast<int>(b.shape.kind));
  d.add(b.shape.mesh_resolved);
  d.add(b.shape.scale);
  d.add(b.shape.box);
  d.add(b.pose);
}

void addToDigest(Digest& d, const SensedOccupancy& s) {
  d.add(static_cast<int>(s.boxes.size()));
  for (const auto& b : s.boxes) d.add(b.data(), sizeof(double) * 6);
  d.add(s.cell);
  d.add(s.padding);
}

}  // namespace handey
