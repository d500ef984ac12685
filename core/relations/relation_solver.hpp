#pragma once
// Turns a set of relations between faces of A and B into the pose of A relative to B, and
// explains the outcome: fully determined, free degrees of freedom (named), or which
// relations contradict each other. The rotation and the translation decouple: every
// relation fixes directions (R n_a = +-n_b) and, for against/coplanar, one linear equation
// n_b . t = c, so both are solved exactly (Wahba/SVD for R, least norm change for t).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/relations/relation.hpp"

namespace handey {

struct SolveRequest {
  const Polyhedron* part_a = nullptr;  ///< in A's own frame
  const Polyhedron* part_b = nullptr;  ///< in B's own frame
  std::string name_a = "A";
  std::string name_b = "B";
  std::vector<Relation> relations;
  /// Free degrees of freedom are resolved by staying nearest this pose of A in B's frame.
  Pose reference = Pose::Identity();
  /// B's pose in the world, to report A's world pose.
  Pose b_world = Pose::Identity();
  /// Check contact and interpenetration of the solved pose (FCL); off for pure algebra.
  bool check_contact = true;
  /// Checked before the work starts (the solve itself takes well under a millisecond).
  StopCondition stop;
};

struct FreeDof {
  enum class Kind { Translation, Rotation };
  Kind kind = Kind::Translation;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  ///< unit, in B's frame
  /// For a rotation: a point of the axis in B's frame (A's origin at the solution).
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  /// How the value was chosen, e.g. "kept from the reference: 0.0123 m".
  std::string chosen;
};

struct RelationResidual {
  double angle = 0.0;     ///< radians between R n_a and the required direction
  double distance = 0.0;  ///< metres off the required plane (against, coplanar)
};

struct SolveReport {
  enum class Status { Ok, Underconstrained, Inconsistent };
  Status status = Status::Inconsistent;
  Pose pose_rel = Pose::Identity();    ///< A in B's frame
  Pose pose_world = Pose::Identity();  ///< A in the world
  std::vector<FreeDof> free_dof;
  std::vector<RelationResidual> residuals;  ///< one per relation, in order
  /// For Inconsistent: the smallest set of relations (indices) that cannot hold together,
  /// and why in words.
  std::vector<int> conflicts;
  std::string conflict_reason;
  /// Other discrete solutions (e.g. a parallel with sense "either"), A in B's frame.
  std::vector<Pose> alternatives;
  std::vector<std::string> warnings;
  std::vector<int> face_a;  ///< resolved face index of each relation's A feature
  std::vector<int> face_b;
  /// Ok for a pose (fully placed or with its free degrees of freedom chosen), NoSolution for
  /// relations that contradict each other (the reason is conflict_reason), Timeout or
  /// Cancelled when stopped first.
  StageReport stage;
};

const char* toString(SolveReport::Status status);

/// Finds the face a feature names. Throws InputError(origin, field, ...) for an index out of
/// range, a point on no face, a point whose face has another normal, several candidates.
int resolveFeature(const Polyhedron& part, const Feature& feature, const std::string& origin,
                   const std::string& field);

/// Solves. Throws InputError only for bad features (see resolveFeature) or a missing part;
/// an infeasible set of relations is a normal report with status Inconsistent.
SolveReport solveRelations(const SolveRequest& request);

}  // namespace handey
