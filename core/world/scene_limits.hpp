#pragma once
// Limits against hostile scene files, checked by loadScene (README, "Reliability"). The scene
// document itself is held to kMaxJsonBytes and kMaxJsonDepth, its meshes to mesh_limits.hpp.

#include <cstdint>

namespace handey {

/// The range finder's width x height may not exceed this (the simulator, the localizer and the
/// depth view allocate a map of that size): 4096 x 4096, the same as kMaxDepthPixels for the
/// depth files read from disk.
inline constexpr std::uint64_t kMaxRangeFinderPixels = std::uint64_t{4096} * 4096;

}  // namespace handey
