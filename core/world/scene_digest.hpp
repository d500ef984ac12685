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
/// The contents of every file the scene loads: the robot's URDF and the meshes its links name,
/// its SRDF, the meshes of the bodies (a file swapped for another under the same name gives
/// another digest).
void addFilesToDigest(Digest& digest, const Scene& scene);
/// Every box, the cell and the padding.
void addToDigest(Digest& digest, const SensedOccupancy& sensed);

}  // namespace handey
