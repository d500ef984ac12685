#pragma once
// Symbolic geometric relations between a planar face of part A and a planar face of the
// sub-assembly B (the paper's section 4.3): against, coplanar, parallel.

#include <Eigen/Core>
#include <optional>
#include <string>

namespace handey {

enum class RelationType {
  Against,   ///< face planes coincide (up to `offset`), outward normals opposite
  Coplanar,  ///< face planes coincide (up to `offset`), outward normals the same
  Parallel,  ///< normals parallel, with the given sense; no distance condition
};

enum class Sense { Same, Opposite, Either };

const char* toString(RelationType type);
const char* toString(Sense sense);
std::optional<RelationType> relationTypeFromString(const std::string& text);
std::optional<Sense> senseFromString(const std::string& text);

/// A planar face named by index, or by a point on it and its outward normal (part frame).
struct Feature {
  std::optional<int> face;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool byIndex() const { return face.has_value(); }
};

struct Relation {
  RelationType type = RelationType::Against;
  Feature a;  ///< on the part being placed
  Feature b;  ///< on the sub-assembly
  /// Gap between the planes along B's outward normal (against, coplanar), metres.
  double offset = 0.0;
  Sense sense = Sense::Either;  ///< parallel only
  /// Where it was written ("tasks/x.task.json: steps[0].relations[2]"), for messages.
  std::string origin;
};

/// "face 3 of A against face 1 of B" (face numbers resolved where known, else "point").
std::string describe(const Relation& relation, const std::string& part_a, const std::string& part_b,
                     int face_a = -1, int face_b = -1);

}  // namespace handey
