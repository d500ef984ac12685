#pragma once
// Writing files so that a crash never leaves half a file: write a temporary beside the target,
// flush it, then rename it over the target (rename is atomic on POSIX file systems).

#include <string>

namespace handey {

/// Writes `contents` to `path` atomically. Throws InputError naming the path on failure.
void writeFileAtomically(const std::string& path, const std::string& contents);

/// Reads a whole file. Throws InputError naming the path if it cannot be read.
std::string readFile(const std::string& path);

}  // namespace handey
