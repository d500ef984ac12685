#pragma once
// Limits against hostile depth inputs, checked by readDepthPng and the PCD readers before they
// decode or allocate anything in proportion to what a file declares (README, "Reliability").

#include <cstddef>
#include <cstdint>

#include "core/world/scene_limits.hpp"

namespace handey {

/// A depth PNG larger than this is refused before it is read. A 4096 x 4096 16-bit map is
/// 32 MiB uncompressed, so no real map comes near it.
inline constexpr std::uintmax_t kMaxDepthPngBytes = std::uintmax_t{64} << 20;

/// A depth PNG whose header (IHDR, read before decoding) declares more pixels than this is
/// refused, and so is a PCD whose WIDTH x HEIGHT or POINTS exceeds it: the largest map a
/// scene's range finder may make (4096 x 4096, eight times a 1280 x 1024 sensor's map).
inline constexpr std::uint64_t kMaxDepthPixels = kMaxRangeFinderPixels;

/// A PCD file larger than this is refused before it is read, and so is a binary_compressed
/// body whose declared uncompressed size exceeds it (nothing is allocated for it first). An
/// ASCII cloud of kMaxDepthPixels points with x, y, z and a colour takes about 700 MB.
inline constexpr std::uintmax_t kMaxPcdBytes = std::uintmax_t{1} << 30;

/// The PCD header (everything up to and including the DATA line) must end within this many
/// bytes; it is read and checked against the file's size before the body is.
inline constexpr std::size_t kMaxPcdHeaderBytes = std::size_t{64} << 10;

/// One point of a PCD (the sum of SIZE x COUNT over its fields) may take at most this many
/// bytes: a point with a 308-bin FPFH descriptor and the usual fields takes about 1.3 KB.
inline constexpr std::size_t kMaxPcdPointBytes = std::size_t{64} << 10;

}  // namespace handey
