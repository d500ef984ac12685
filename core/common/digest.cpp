#include "core/common/digest.hpp"

#include <sys/stat.h>

#include <cctype>
#include <cstdio>
#include <map>
#include <mutex>
#include <tuple>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"

namespace handey {

Digest::Digest() { sha256_init(&context_); }

void Digest::add(const void* data, std::size_t size) {
  sha256_update(&context_, size, static_cast<const std::uint8_t*>(data));
}

void Digest::add(const std::string& text) {
  add(static_cast<int>(text.size()));
  add(text.data(), text.size());
}

void Digest::add(const Eigen::Vector3d& v) {
  for (int k = 0; k < 3; ++k) add(v[k]);
}

void Digest::add(const Pose& pose) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) add(pose.matrix()(r, c));
  }
}

void Digest::addFileContents(const std::string& path) {
  // Never blocks on a FIFO or a device: read only if it is a regular file.
  Digest contents;
  double size = 0.0;
  try {
    readFileInChunks(path, [&](const char* data, std::size_t n) {
      contents.add(data, n);
      size += static_cast<double>(n);
    });
  } catch (const InputError&) {
    add(std::string("unreadable file"));
    return;
  }
  add(size);
  add(contents.hex());
}

void Digest::addFileDigest(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    add(std::string("unreadable file"));
    return;
  }
  using Key = std::tuple<std::string, long long, long long, long long, unsigned long long>;
  const Key key{path, static_cast<long long>(st.st_size), static_cast<long long>(st.st_mtim.tv_sec),
                static_cast<long long>(st.st_mtim.tv_nsec),
                static_cast<unsigned long long>(st.st_ino)};
  static std::mutex mutex;
  static std::map<Key, std::string> known;
  std::string digest;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = known.find(key);
    if (it != known.end()) digest = it->second;
  }
  if (digest.empty()) {
    Digest file;
    file.addFileContents(path);
    digest = file.hex();
    std::lock_guard<std::mutex> lock(mutex);
    if (known.size() > 4096) known.clear();
    known[key] = digest;
  }
  add(digest);
}

std::string Digest::hex() const {
  sha256_ctx copy = context_;  // sha256_digest resets what it finishes
  std::uint8_t bytes[SHA256_DIGEST_SIZE];
  sha256_digest(&copy, sizeof bytes, bytes);
  static const char* const kHex = "0123456789abcdef";
  std::string text(2 * SHA256_DIGEST_SIZE, '0');
  for (int k = 0; k < SHA256_DIGEST_SIZE; ++k) {
    text[static_cast<size_t>(2 * k)] = kHex[bytes[k] >> 4];
    text[static_cast<size_t>(2 * k + 1)] = kHex[bytes[k] & 15];
  }
  return text;
}

namespace {
bool allHex(const std::string& text) {
  for (const char c : text) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}
}  // namespace

bool Digest::looksLikeDigest(const std::string& text) {
  return text.size() == 2 * SHA256_DIGEST_SIZE && allHex(text);
}

bool Digest::isLegacyDigest(const std::string& text) { return text.size() == 16 && allHex(text); }

}  // namespace handey
