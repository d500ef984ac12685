// The relation solver on two boxes: free degrees of freedom derived by hand for every
// combination of a pool of relations, conflicts, features by point and normal.

#include "core/relations/relation_solver.hpp"

#include <gtest/gtest.h>

#include <bitset>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {
namespace {

// A: 0.10 x 0.06 x 0.04 box, B: 0.30 x 0.20 x 0.10 box, both centred on their origins.
const Polyhedron& boxA() {
  static const Polyhedron a = Polyhedron::box({0.10, 0.06, 0.04});
  return a;
}
const Polyhedron& boxB() {
  static const Polyhedron b = Polyhedron::box({0.30, 0.20, 0.10});
  return b;
}

// The face of a centred box whose outward normal is `n` (by point and normal).
Feature side(const Polyhedron& box, const Eigen::Vector3d& n) {
  Feature f;
  f.normal = n;
  f.point = 0.5 * box.bounds().sizes().cwiseProduct(n);
  return f;
}

Relation rel(RelationType type, const Eigen::Vector3d& na, const Eigen::Vector3d& nb,
             Sense sense = Sense::Either, double offset = 0.0) {
  Relation r;
  r.type = type;
  r.a = side(boxA(), na);
  r.b = side(boxB(), nb);
  r.sense = sense;
  r.offset = offset;
  r.origin = "test";
  return r;
}

const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY(),
                      Z = Eigen::Vector3d::UnitZ();

SolveRequest request(std::vector<Relation> relations) {
  SolveRequest r;
  r.part_a = &boxA();
  r.part_b = &boxB();
  r.relations = std::move(relations);
  // A somewhere off B, slightly turned, so that "nearest the reference" is visible.
  r.reference = poseFromXyzRpy({0.5, 0.4, 0.3}, {0.1, -0.05, 0.2});
  r.check_contact = false;
  return r;
}

int count(const SolveReport& report, FreeDof::Kind kind) {
  int n = 0;
  for (const auto& d : report.free_dof) n += d.kind == kind ? 1 : 0;
  return n;
}

bool hasAxis(const SolveReport& report, FreeDof::Kind kind, const Eigen::Vector3d& axis) {
  for (const auto& d : report.free_dof) {
    if (d.kind == kind && std::abs(std::abs(d.axis.dot(axis)) - 1.0) < 1e-9) return true;
  }
  return false;
}

TEST(RelationSolver, EveryCombinationOfThePoolGivesTheHandDerivedFreedoms) {
  // The pool: r0 A's bottom against B's top; r1 A's -x side against B's +x side; r2 A's -y
  // side coplanar with B's -y side; r3 A's +x side parallel (same sense) to B's +x side.
  const std::vector<Relation> pool = {
      rel(RelationType::Against, -Z, Z), rel(RelationType::Against, -X, X),
      rel(RelationType::Coplanar, -Y, -Y), rel(RelationType::Parallel, X, X, Sense::Same)};
  struct Expected {
    int rotations, translations;
    std::vector<Eigen::Vector3d> rotation_axes, translation_axes;
  };
  // Derived by hand: rotations are fixed by two non-parallel normals, one axis of normals
  // leaves the rotation about it; each independent plane normal fixes one translation.
  const std::map<unsigned, Expected> expected = {
      {0b0001, {1, 2, {Z}, {X, Y}}}, {0b0010, {1, 2, {X}, {Y, Z}}},
      {0b0100, {1, 2, {Y}, {X, Z}}}, {0b1000, {1, 3, {X}, {X, Y, Z}}},
      {0b0011, {0, 1, {}, {Y}}},     {0b0101, {0, 1, {}, {X}}},
      {0b1001, {0, 2, {}, {X, Y}}},  {0b0110, {0, 1, {}, {Z}}},
      {0b1010, {1, 2, {X}, {Y, Z}}}, {0b1100, {0, 2, {}, {X, Z}}},
      {0b0111, {0, 0, {}, {}}},      {0b1011, {0, 1, {}, {Y}}},
      {0b1101, {0, 1, {}, {X}}},     {0b1110, {0, 1, {}, {Z}}},
      {0b1111, {0, 0, {}, {}}}};
  ASSERT_EQ(expected.size(), 15u);
  for (const auto& [mask, want] : expected) {
    std::vector<Relation> relations;
    for (int i = 0; i < 4; ++i) {
      if (mask & (1u << i)) relations.push_back(pool[i]);
    }
    const SolveReport report = solveRelations(request(relations));
    SCOPED_TRACE("relations " + std::bitset<4>(mask).to_string());
    const bool determined = want.rotations == 0 && want.translations == 0;
    EXPECT_EQ(report.status,
              determined ? SolveReport::Status::Ok : SolveReport::Status::Underconstrained);
    EXPECT_EQ(count(report, FreeDof::Kind::Rotation), want.rotations);
    EXPECT_EQ(count(report, FreeDof::Kind::Translation), want.translations);
    for (const auto& axis : want.rotation_axes) {
      EXPECT_TRUE(hasAxis(report, FreeDof::Kind::Rotation, axis)) << axis.transpose();
    }
    for (const auto& axis : want.translation_axes) {
      EXPECT_TRUE(hasAxis(report, FreeDof::Kind::Translation, axis)) << axis.transpose();
    }
    for (const auto& r : report.residuals) {
      EXPECT_LT(r.angle, 1e-12);
      EXPECT_LT(r.distance, 1e-12);
    }
  }
}

TEST(RelationSolver, FullyDeterminedPoseIsTheExpectedOne) {
  const SolveReport report =
      solveRelations(request({rel(RelationType::Against, -Z, Z), rel(RelationType::Against, -X, X),
                              rel(RelationType::Coplanar, -Y, -Y)}));
  ASSERT_EQ(report.status, SolveReport::Status::Ok);
  // A sits on B's top (z = 0.05 + 0.02), beside its +x side (x = 0.15 + 0.05), flush with
  // its -y side (y = -0.10 + 0.03), unrotated.
  EXPECT_TRUE(report.pose_rel.translation().isApprox(Eigen::Vector3d(0.20, -0.07, 0.07), 1e-12));
  EXPECT_TRUE(report.pose_rel.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST(RelationSolver, FreeDegreesStayAtTheReference) {
  SolveRequest r = request({rel(RelationType::Against, -Z, Z)});
  const SolveReport report = solveRelations(r);
  ASSERT_EQ(report.status, SolveReport::Status::Underconstrained);
  // x and y are kept from the reference; z is fixed by the contact.
  EXPECT_NEAR(report.pose_rel.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(report.pose_rel.translation().y(), 0.4, 1e-12);
  EXPECT_NEAR(report.pose_rel.translation().z(), 0.07, 1e-12);
  // The yaw of the reference (0.2) survives; roll and pitch are removed.
  const Eigen::Vector3d rpy = rpyFromRotation(report.pose_rel.linear());
  EXPECT_NEAR(rpy.x(), 0.0, 1e-9);
  EXPECT_NEAR(rpy.y(), 0.0, 1e-9);
  EXPECT_NEAR(rpy.z(), 0.2, 1e-2);
  for (const auto& d : report.free_dof) EXPECT_FALSE(d.chosen.empty());
}

TEST(RelationSolver, OffsetLeavesAGap) {
  const SolveReport report =
      solveRelations(request({rel(RelationType::Against, -Z, Z, Sense::Either, 0.005)}));
  EXPECT_NEAR(report.pose_rel.translation().z(), 0.075, 1e-12);
}

TEST(RelationSolver, TwoAgainstOnParallelFacesWithDifferentOffsetsConflict) {
  const SolveReport report =
      solveRelations(request({rel(RelationType::Against, -Z, Z), rel(RelationType::Against, -X, X),
                              rel(RelationType::Against, -Z, Z, Sense::Either, 0.01)}));
  EXPECT_EQ(report.status, SolveReport::Status::Inconsistent);
  EXPECT_EQ(report.conflicts, (std::vector<int>{0, 2}));
  EXPECT_NE(report.conflict_reason.find("planes"), std::string::npos) << report.conflict_reason;
}

TEST(RelationSolver, AgainstAndCoplanarOnTheSamePairConflict) {
  const SolveReport report = solveRelations(
      request({rel(RelationType::Coplanar, -Y, -Y), rel(RelationType::Against, -Z, Z),
               rel(RelationType::Coplanar, -Z, Z)}));
  EXPECT_EQ(report.status, SolveReport::Status::Inconsistent);
  EXPECT_EQ(report.conflicts, (std::vector<int>{1, 2}));
  EXPECT_FALSE(report.conflict_reason.empty());
}

TEST(RelationSolver, AnglesThatCannotMatchConflict) {
  // A's x and z sides are perpendicular; B's +x and -x are opposite: no rotation does both.
  const SolveReport report =
      solveRelations(request({rel(RelationType::Parallel, X, X, Sense::Same),
                              rel(RelationType::Parallel, Z, -X, Sense::Same)}));
  EXPECT_EQ(report.status, SolveReport::Status::Inconsistent);
  EXPECT_EQ(report.conflicts.size(), 2u);
}

TEST(RelationSolver, EitherSenseListsTheOtherSolution) {
  // A's z axis parallel to B's z, either way, with a reference pose upright: the upright one
  // is chosen and the upside-down one listed.
  SolveRequest r = request({rel(RelationType::Parallel, Z, Z, Sense::Either),
                            rel(RelationType::Parallel, X, X, Sense::Same)});
  r.reference = poseFromXyzRpy({0, 0, 0.3}, {0.05, 0, 0});
  const SolveReport report = solveRelations(r);
  ASSERT_NE(report.status, SolveReport::Status::Inconsistent);
  EXPECT_LT(rotationDistance(report.pose_rel, Pose::Identity()), 1e-9);
  ASSERT_EQ(report.alternatives.size(), 1u);
  EXPECT_NEAR(rotationDistance(report.alternatives[0], Pose::Identity()), M_PI, 1e-9);
}

TEST(RelationSolver, PointAndNormalResolveToTheSameFaceAsItsIndex) {
  const Polyhedron& a = boxA();
  for (const Face& face : a.faces()) {
    Feature f;
    // A point inside the face, off its centroid, and its normal.
    f.point = face.centroid + 0.3 * (face.outline[0][0] - face.centroid);
    f.normal = face.normal;
    EXPECT_EQ(resolveFeature(a, f, "test", "a"), face.index);
  }
}

TEST(RelationSolver, BadFeaturesAreNamed) {
  Feature out_of_range;
  out_of_range.face = 99;
  try {
    resolveFeature(boxA(), out_of_range, "task.json: steps[0]", "relations[1].a");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("relations[1].a.face"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("99"), std::string::npos);
  }
  Feature nowhere;
  nowhere.point = {1, 1, 1};
  nowhere.normal = Z;
  EXPECT_THROW(resolveFeature(boxA(), nowhere, "t", "a"), InputError);
  Feature wrong_normal = side(boxA(), Z);
  wrong_normal.normal = X;
  try {
    resolveFeature(boxA(), wrong_normal, "t", "relations[0].b");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("normal"), std::string::npos) << e.what();
  }
}

TEST(RelationSolver, ContactCheckWarnsWhenAgainstFacesDoNotTouch) {
  // Against B's top but pushed far along x: the planes coincide, the outlines do not meet.
  SolveRequest r = request({rel(RelationType::Against, -Z, Z)});
  r.check_contact = true;
  r.reference = poseFromXyzRpy({1.0, 0, 0.3}, {0, 0, 0});
  const SolveReport far = solveRelations(r);
  ASSERT_FALSE(far.warnings.empty());
  EXPECT_NE(far.warnings.front().find("do not touch"), std::string::npos);
  r.reference = poseFromXyzRpy({0.02, 0, 0.3}, {0, 0, 0});
  const SolveReport near = solveRelations(r);
  EXPECT_TRUE(near.warnings.empty()) << near.warnings.front();
}

}  // namespace
}  // namespace handey
