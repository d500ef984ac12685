#include "core/common/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <utility>
#include <vector>

#include "core/common/error.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

// Numbers the temporaries of one process, so two threads saving the same file at once (or one
// save following another whose temporary a crash left behind) never open the same one.
std::atomic<unsigned long> temp_counter{0};

bool allDigits(const std::string& text) {
  if (text.empty()) return false;
  for (const char c : text) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// The writer's process id of a temporary of `name` ("<name>.tmp.<pid>.<n>", or "<name>.tmp.<pid>"
// as earlier versions wrote them); -1 for any other file.
long temporaryOwner(const std::string& entry, const std::string& name) {
  const std::string prefix = name + ".tmp.";
  if (entry.size() <= prefix.size() || entry.compare(0, prefix.size(), prefix) != 0) return -1;
  const std::string rest = entry.substr(prefix.size());
  const std::size_t dot = rest.find('.');
  const std::string pid = rest.substr(0, dot);
  if (!allDigits(pid) || pid.size() > 9) return -1;
  if (dot != std::string::npos && !allDigits(rest.substr(dot + 1))) return -1;
  return std::stol(pid);
}

// A writer killed between creating its temporary and the rename leaves the temporary behind;
// the next write of the same file removes those whose process is gone. Temporaries of live
// processes (this one included: another thread may be writing) are left alone.
void removeStaleTemporaries(const fs::path& dir, const std::string& name) {
  std::error_code ec;
  fs::directory_iterator it(dir.empty() ? fs::path(".") : dir, ec);
  for (const fs::directory_iterator end; !ec && it != end; it.increment(ec)) {
    const long pid = temporaryOwner(it->path().filename().string(), name);
    if (pid <= 0 || pid == static_cast<long>(::getpid())) continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
}

// After the rename the new directory entry must reach the disk too, or a power cut could bring
// back the old file (or none). Best effort: some file systems cannot sync a folder.
void syncFolder(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

}  // namespace

namespace {

// A new version written and synced beside its target, waiting to be renamed over it.
struct Staged {
  std::string path;  // as the caller named it, for messages
  fs::path target;   // the file replaced (a symbolic link's target)
  std::string tmp;
};

Staged stage(const std::string& path, const std::string& contents) {
  Staged out{path, fs::path(path), {}};
  std::error_code ec;
  // Renaming over a symbolic link would replace the link by a plain file; write its target.
  if (fs::is_symlink(out.target, ec)) {
    const fs::path resolved = fs::weakly_canonical(out.target, ec);
    if (!ec) out.target = resolved;
  }
  // A folder cannot be replaced by a file: said before anything is written, so that files
  // written together are refused before the first of them is replaced.
  if (fs::is_directory(out.target, ec)) {
    throw InputError(path, "", "cannot replace file: it is a folder");
  }
  // Nor a device, a pipe or a socket by a plain file (--out /dev/null must not replace the
  // system's): only a regular file or a new path is written.
  {
    struct stat existing {};
    if (::stat(out.target.c_str(), &existing) == 0 && !S_ISREG(existing.st_mode)) {
      throw InputError(path, "",
                       "is not a regular file (a device, a pipe or a socket): only a regular "
                       "file or a new path is written");
    }
  }
  removeStaleTemporaries(out.target.parent_path(), out.target.filename().string());

  struct stat old_stat {};
  const bool replaces = ::stat(out.target.c_str(), &old_stat) == 0;
  int fd = -1;
  for (int attempt = 0; attempt < 1000 && fd < 0; ++attempt) {
    out.tmp = out.target.string() + ".tmp." + std::to_string(::getpid()) + "." +
              std::to_string(temp_counter++);
    fd = ::open(out.tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) throw InputError(path, "", std::string("cannot write: ") + std::strerror(errno));
  const auto fail = [&](const std::string& what) {
    const std::string why = std::strerror(errno);
    if (fd >= 0) ::close(fd);
    std::remove(out.tmp.c_str());
    throw InputError(path, "", what + why);
  };
  // The new version keeps the old one's permissions (a private file stays private). Best
  // effort: some file systems (FAT) have no permissions to keep.
  if (replaces) (void)::fchmod(fd, old_stat.st_mode & 07777);
  const char* data = contents.data();
  size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write: ");
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  // The data must be on disk before the rename makes it the file, or a crash right after
  // could leave the new name on an empty file.
  if (::fsync(fd) != 0) fail("cannot write: ");
  const int closed = ::close(fd);
  fd = -1;
  if (closed != 0) fail("cannot write: ");
  return out;
}

void commit(const Staged& staged) {
  if (std::rename(staged.tmp.c_str(), staged.target.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(staged.tmp.c_str());
    throw InputError(staged.path, "", "cannot replace file: " + why);
  }
  syncFolder(staged.target.parent_path());
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::string& contents) {
  commit(stage(path, contents));
}

void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<Staged> staged;
  staged.reserve(files.size());
  try {
    for (const auto& [path, contents] : files) staged.push_back(stage(path, contents));
  } catch (...) {
    for (const Staged& s : staged) std::remove(s.tmp.c_str());
    throw;
  }
  for (size_t k = 0; k < staged.size(); ++k) {
    try {
      commit(staged[k]);
    } catch (...) {
      for (size_t j = k + 1; j < staged.size(); ++j) std::remove(staged[j].tmp.c_str());
      throw;
    }
  }
}

namespace {

// Opens `path` for reading without waiting (a FIFO with no writer, a device) and keeps it only
// if it is a regular file; the descriptor is then blocking again. Throws InputError naming it.
class RegularFile {
 public:
  explicit RegularFile(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) {
      throw InputError(path, "",
                       errno == ENOENT
                           ? "cannot open file (missing)"
                           : std::string("cannot open file (") + std::strerror(errno) + ")");
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      fd_ = -1;
      // A device or a pipe has no size to check and may never end (/dev/zero, a FIFO).
      throw InputError(path, "", "is not a regular file (a device or a pipe?)");
    }
    size_ = static_cast<std::size_t>(st.st_size);
    const int flags = ::fcntl(fd_, F_GETFL);
    if (flags >= 0) ::fcntl(fd_, F_SETFL, flags & ~O_NONBLOCK);
  }
  ~RegularFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  RegularFile(const RegularFile&) = delete;
  RegularFile& operator=(const RegularFile&) = delete;
  std::size_t size() const { return size_; }
  // Up to `count` bytes into `out`; 0 at the end. Throws on a read error.
  std::size_t read(char* out, std::size_t count) {
    for (;;) {
      const ssize_t n = ::read(fd_, out, count);
      if (n >= 0) return static_cast<std::size_t>(n);
      if (errno == EINTR) continue;
      throw InputError(path_, "", std::string("error while reading file: ") + std::strerror(errno));
    }
  }

 private:
  std::string path_;
  int fd_ = -1;
  std::size_t size_ = 0;
};

}  // namespace

void requireRegularFile(const std::string& path) { RegularFile check(path); }

void readFileInChunks(const std::string& path,
                      const std::function<void(const char* data, std::size_t size)>& chunk) {
  RegularFile in(path);
  char buffer[1 << 16];
  for (std::size_t n = in.read(buffer, sizeof buffer); n > 0; n = in.read(buffer, sizeof buffer)) {
    chunk(buffer, n);
  }
}

std::string readFile(const std::string& path, std::size_t max_bytes) {
  RegularFile in(path);
  if (in.size() > max_bytes) {
    throw InputError(path, "",
                     "is " + std::to_string(in.size()) + " bytes, more than the limit of " +
                         std::to_string(max_bytes) + " for this kind of file");
  }
  // Read at most one byte past the limit, so a file that grows while it is read is refused
  // rather than read without bound.
  std::string text;
  text.resize(std::min(in.size(), max_bytes) + 1);
  std::size_t used = 0;
  for (;;) {
    if (used == text.size()) {
      if (used > max_bytes) break;
      text.resize(std::min(text.size() * 2, max_bytes + 1));
    }
    const std::size_t n = in.read(text.data() + used, text.size() - used);
    if (n == 0) break;
    used += n;
  }
  if (used > max_bytes) {
    throw InputError(path, "",
                     "grew beyond the limit of " + std::to_string(max_bytes) +
                         " bytes for this kind of file while it was read");
  }
  text.resize(used);
  return text;
}

std::string readFilePrefix(const std::string& path, std::size_t count) {
  RegularFile in(path);
  std::string bytes(count, '\0');
  std::size_t used = 0;
  while (used < count) {
    const std::size_t n = in.read(bytes.data() + used, count - used);
    if (n == 0) break;
    used += n;
  }
  bytes.resize(used);
  return bytes;
}

}  // namespace handey
