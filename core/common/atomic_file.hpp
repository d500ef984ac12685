#pragma once
// Writing files so that a crash never leaves half a file: write a temporary beside the target,
// flush it, then rename it over the target (rename is atomic on POSIX file systems).

#include <cstddef>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace handey {

/// Writes `contents` to `path` atomically: the file on disk is always either the old version or
/// the new one, complete, even if the process is killed at any point. The temporary is
/// `<path>.tmp.<pid>.<n>` in the same folder (unique per process and call, so concurrent
/// writers never share one), synced before the rename; the folder is synced after it (best
/// effort). A temporary left by a killed writer is removed by the next write of the same
/// file once its process is gone. A symbolic link is written through (its target is
/// replaced, the link kept); an existing file keeps its permissions. Throws InputError naming
/// the path on failure, leaving the old file whole and no temporary behind.
void writeFileAtomically(const std::string& path, const std::string& contents);

/// Writes files that belong together (a depth map and its camera) so that a failure leaves
/// none of them changed: every new version is written and synced beside its file first, and
/// only when all are the files are replaced, one after another. A failure to write any of them
/// (a full disk, a folder without write permission) leaves every old file whole and no
/// temporary behind; the renames that follow do not fail on a working file system, and a crash
/// between two of them leaves each file whole, old or new. Throws InputError naming the file.
void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files);

/// Throws InputError naming the path unless it can be opened and is a regular file (not a
/// directory, a device or a pipe); opened without waiting, so a FIFO never hangs it.
void requireRegularFile(const std::string& path);

/// Reads a regular file (opened as requireRegularFile opens it) in pieces, each handed to
/// `chunk` in order, without holding the whole file. Throws InputError naming the path.
void readFileInChunks(const std::string& path,
                      const std::function<void(const char* data, std::size_t size)>& chunk);

/// Reads a whole file. Throws InputError naming the path if it cannot be read, if it is not a
/// regular file (opened without waiting: a FIFO or a device is refused, never read), or, before
/// reading anything, if it is larger than `max_bytes`.
std::string readFile(const std::string& path, std::size_t max_bytes = std::size_t{1} << 30);

/// The first `count` bytes of a file (fewer when it is shorter), to check a header before the
/// file is read whole. Throws InputError naming the path if it cannot be opened or is not a
/// regular file.
std::string readFilePrefix(const std::string& path, std::size_t count);

}  // namespace handey
