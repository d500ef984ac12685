#pragma once
// Whether a list of unordered name pairs (colliding pairs, disabled pairs, proxy self pairs)
// holds {a, b} in either order: the question the collision tests keep asking.

#include <string>
#include <utility>
#include <vector>

namespace handey::test {

inline bool hasPair(const std::vector<std::pair<std::string, std::string>>& pairs,
                    const std::string& a, const std::string& b) {
  for (const auto& [x, y] : pairs) {
    if ((x == a && y == b) || (x == b && y == a)) return true;
  }
  return false;
}

}  // namespace handey::test
