#pragma once
// Limits against hostile arm description files, checked by ArmModel::loadUrdf (README,
// "Reliability"). The meshes a URDF names are held to the mesh limits (mesh_limits.hpp).

#include <cstdint>

namespace handey {

/// A URDF or SRDF file larger than this is refused before it is read. Real descriptions are
/// tens of kilobytes (the UR5's: 12 KB); the XML parser holds the whole document in memory
/// several times over.
inline constexpr std::uintmax_t kMaxUrdfBytes = std::uintmax_t{16} << 20;

}  // namespace handey
