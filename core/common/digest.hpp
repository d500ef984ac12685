#pragma once
// A stable digest (SHA-256, nettle) of the inputs of a cached or approved result: equal inputs
// give equal digests in every process and build, so they can be compared across files; an
// approval bound to one cannot be moved to another plan by searching for a collision.

#include <nettle/sha2.h>

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/common/pose.hpp"

namespace handey {

class Digest {
 public:
  Digest();
  void add(const void* data, std::size_t size);
  void add(double value) { add(&value, sizeof value); }
  void add(int value) { add(&value, sizeof value); }
  void add(const std::string& text);
  void add(const Eigen::Vector3d& v);
  void add(const Pose& pose);  ///< the 3 x 4 matrix
  /// The contents of a file (its size, then its bytes), or a marker saying it could not be read
  /// (a missing file gives another digest than any content).
  void addFileContents(const std::string& path);
  /// As addFileContents, by the file's own digest, kept per process for a file whose path,
  /// size, modification time and inode are unchanged (a scene's meshes are digested once).
  void addFileDigest(const std::string& path);
  /// 64 hexadecimal digits (SHA-256); the digest can be added to after.
  std::string hex() const;

  /// Digests of this kind: 64 lower-case hexadecimal digits.
  static bool looksLikeDigest(const std::string& text);
  /// A digest of the kind earlier versions wrote (16 hexadecimal digits, 64-bit FNV-1a, which
  /// can be forged): refused with its own message where an approval or a fingerprint is read.
  static bool isLegacyDigest(const std::string& text);

 private:
  sha256_ctx context_;
};

}  // namespace handey
