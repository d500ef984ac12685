#pragma once
// The parts of a scene that cached and approved results depend on, added to a Digest in one
// fixed way (the regrasp graphs' and the plans' fingerprints).

#include "core/common/digest.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// Mount pose, opening range, box sizes, grip depth.
void addToDigest(Digest& digest, const GripperSpec& gripper);
/// Name, role, shape (kind, mesh file, scale, box) and pose.
void addToDigest(Digest& digest, const Body& body);
/// Every box, the cell and the padding.
void addToDigest(Digest& digest, const SensedOccupancy& sensed);

}  // namespace handey
