#include "core/common/digest.hpp"

#include <cstdio>

namespace handey {

void Digest::add(const void* data, std::size_t size) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < size; ++k) {
    hash_ ^= bytes[k];
    hash_ *= 1099511628211ULL;
  }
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

std::string Digest::hex() const {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash_));
  return text;
}

}  // namespace handey
