#pragma once
// Limits against hostile scene files, checked by loadScene (README, "Reliability"). The scene
// document itself is held to kMaxJsonBytes and kMaxJsonDepth, its meshes to mesh_limits.hpp.

#include <cstdint>

namespace handey {

/// The range finder's width x height may not exceed this (the simulator, the localizer and the
/// depth view allocate a map of that size): 4096 x 4096. Depth files read from disk are held
/// to the same (kMaxDepthPixels is this constant), so any map a scene's sensor can make can be
/// written and read back.
inline constexpr std::uint64_t kMaxRangeFinderPixels = std::uint64_t{4096} * 4096;

}  // namespace handey
