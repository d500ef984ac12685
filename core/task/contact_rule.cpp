#include "core/task/contact_rule.hpp"

#include <algorithm>

#include "core/collision/penetration.hpp"

namespace handey {

double contactDepth(const Scene& world, const std::string& part, const Pose& part_world,
                    const std::string& body) {
  const Body& a = world.body(part);
  const Body& b = world.body(body);
  if (!a.geometry || !b.geometry) return 0.0;
  return penetrationDepth(*a.geometry, part_world, *b.geometry, b.pose);
}

std::vector<std::pair<std::string, std::string>> contactViolations(
    const CollisionReport& report, const Scene& world, const HeldPart* held, const Pose& part_world,
    const std::vector<std::string>& contacts, double tolerance, bool in_window, double* deepest) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& pair : report.pairs) {
    const std::string* other = nullptr;
    if (held != nullptr) {
      if (pair.first == held->name) other = &pair.second;
      if (pair.second == held->name) other = &pair.first;
    }
    if (other == nullptr || std::find(contacts.begin(), contacts.end(), *other) == contacts.end()) {
      out.push_back(pair);
      continue;
    }
    if (in_window) continue;
    const double depth = contactDepth(world, held->name, part_world, *other);
    if (depth > tolerance) {
      out.push_back(pair);
    } else if (deepest != nullptr) {
      *deepest = std::max(*deepest, depth);
    }
  }
  return out;
}

}  // namespace handey
