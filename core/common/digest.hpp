#pragma once
// A stable digest (64-bit FNV-1a) of the inputs of a cached or approved result: equal inputs
// give equal digests in every process and build, so they can be compared across files.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/geometry/pose.hpp"

namespace handey {

class Digest {
 public:
  void add(const void* data, std::size_t size);
  void add(double value) { add(&value, sizeof value); }
  void add(int value) { add(&value, sizeof value); }
  void add(const std::string& text);
  void add(const Eigen::Vector3d& v);
  void add(const Pose& pose);  ///< the 3 x 4 matrix
  /// 16 hexadecimal digits.
  std::string hex() const;

 private:
  std::uint64_t hash_ = 14695981039346656037ULL;
};

}  // namespace handey
