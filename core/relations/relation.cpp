#include "core/relations/relation.hpp"

#include <sstream>

namespace handey {

const char* toString(RelationType type) {
  switch (type) {
    case RelationType::Against:
      return "against";
    case RelationType::Coplanar:
      return "coplanar";
    case RelationType::Parallel:
      return "parallel";
  }
  return "?";
}

const char* toString(Sense sense) {
  switch (sense) {
    case Sense::Same:
      return "same";
    case Sense::Opposite:
      return "opposite";
    case Sense::Either:
      return "either";
  }
  return "?";
}

std::optional<RelationType> relationTypeFromString(const std::string& text) {
  if (text == "against") return RelationType::Against;
  if (text == "coplanar") return RelationType::Coplanar;
  if (text == "parallel") return RelationType::Parallel;
  return std::nullopt;
}

std::optional<Sense> senseFromString(const std::string& text) {
  if (text == "same") return Sense::Same;
  if (text == "opposite") return Sense::Opposite;
  if (text == "either") return Sense::Either;
  return std::nullopt;
}

std::string describe(const Relation& relation, const std::string& part_a, const std::string& part_b,
                     int face_a, int face_b) {
  auto feature = [](const Feature& f, int resolved) {
    std::ostringstream ss;
    const int index = f.face ? *f.face : resolved;
    if (index >= 0) {
      ss << "face " << index;
    } else {
      ss << "the face at (" << f.point.x() << ", " << f.point.y() << ", " << f.point.z() << ")";
    }
    return ss.str();
  };
  std::ostringstream ss;
  ss << feature(relation.a, face_a) << " of " << part_a << " " << toString(relation.type)
     << (relation.type == RelationType::Parallel   ? " to "
         : relation.type == RelationType::Coplanar ? " with "
                                                   : " ")
     << feature(relation.b, face_b) << " of " << part_b;
  if (relation.type == RelationType::Parallel && relation.sense != Sense::Either) {
    ss << " (" << toString(relation.sense) << " sense)";
  }
  if (relation.type != RelationType::Parallel && relation.offset != 0.0) {
    ss << " with offset " << relation.offset << " m";
  }
  return ss.str();
}

}  // namespace handey
