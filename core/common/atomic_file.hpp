#pragma once
// Writing files so that a crash never leaves half a file: write a temporary beside the target,
// flush it, then rename it over the target (rename is atomic on POSIX file systems).

#include <cstddef>
#include <string>

namespace handey {

/// Writes `contents` to `path` atomically. Throws InputError naming the path on failure.
void writeFileAtomically(const std::string& path, const std::string& contents);

/// Reads a whole file. Throws InputError naming the path if it cannot be read, or, before
/// reading anything, if it is larger than `max_bytes`.
std::string readFile(const std::string& path, std::size_t max_bytes = std::size_t{1} << 30);

}  // namespace handey
