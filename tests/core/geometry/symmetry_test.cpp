#include "core/geometry/symmetry.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "tests/support/test_support.hpp"

namespace handey {
namespace {

// Every symmetry maps the vertex set onto itself and is a proper rotation.
void expectMapsOntoItself(const Polyhedron& model, const std::vector<Pose>& symmetries) {
  for (const Pose& s : symmetries) {
    EXPECT_NEAR(s.linear().determinant(), 1.0, 1e-9);
    for (const Eigen::Vector3d& v : model.vertices()) {
      const Eigen::Vector3d w = s * v;
      double nearest = 1e9;
      for (const Eigen::Vector3d& u : model.vertices()) nearest = std::min(nearest, (u - w).norm());
      EXPECT_LT(nearest, 1e-6);
    }
  }
}

TEST(Symmetry, BoxWithDistinctSidesHasFourRotations) {
  const Polyhedron box = Polyhedron::box({0.1, 0.2, 0.3});
  const auto sym = symmetryTransforms(box);
  ASSERT_EQ(sym.size(), 4u);
  EXPECT_TRUE(sym.front().isApprox(Pose::Identity()));
  expectMapsOntoItself(box, sym);
}

TEST(Symmetry, SquarePrismHasEightAndCubeTwentyFour) {
  EXPECT_EQ(symmetryTransforms(Polyhedron::box({0.1, 0.1, 0.3})).size(), 8u);
  const Polyhedron cube = Polyhedron::box({0.1, 0.1, 0.1});
  const auto sym = symmetryTransforms(cube);
  EXPECT_EQ(sym.size(), 24u);
  expectMapsOntoItself(cube, sym);
}

TEST(Symmetry, OffCentreModelKeepsItsCentre) {
  // A box whose frame is at a corner: the symmetries rotate about its centre.
  const Polyhedron box =
      Polyhedron::box({0.1, 0.2, 0.3}).transformed(Pose(Eigen::Translation3d(0.05, 0.1, 0.15)));
  const auto sym = symmetryTransforms(box);
  ASSERT_EQ(sym.size(), 4u);
  for (const Pose& s : sym) EXPECT_LT((s * box.centerOfMass() - box.centerOfMass()).norm(), 1e-9);
}

TEST(Symmetry, HexPrismAndBundledParts) {
  const Polyhedron hex = Polyhedron::cylinder(0.03, 0.05, 6);
  EXPECT_EQ(symmetryTransforms(hex).size(), 12u);
  // Part A (a stepped block) and the L-bracket: no rotation maps them onto themselves except
  // the ones found here, each of which must really be a symmetry.
  for (const char* name : {"parts/part_a.stl", "parts/l_bracket.stl", "parts/wedge.stl",
                           "parts/t_block.stl", "parts/hex_prism.stl"}) {
    const Polyhedron part = Polyhedron::loadMesh(test::modelPath(name));
    const auto sym = symmetryTransforms(part);
    EXPECT_GE(sym.size(), 1u) << name;
    expectMapsOntoItself(part, sym);
  }
  EXPECT_EQ(symmetryTransforms(Polyhedron::loadMesh(test::modelPath("parts/hex_prism.stl"))).size(),
            12u);
}

TEST(Symmetry, SmoothOrEdgelessModelGetsIdentityOnly) {
  EXPECT_EQ(symmetryTransforms(Polyhedron()).size(), 1u);
}

// A 40 x 30 mm profile, 35 mm long, chamfered at its two lower corners.
Polyhedron chamferedBar(double left, double right) {
  const double w = 0.04, d = 0.03;
  return Polyhedron::extrudedPolygon(
      {{left, 0.0}, {w - right, 0.0}, {w, right}, {w, d}, {0.0, d}, {0.0, left}}, 0.035);
}

// The half turn about the bar's y axis through its middle: the profile mirrored left to right.
Pose halfTurnOfBar() {
  Pose t = Pose::Identity();
  t.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.04, 0.0, 0.035);
  return t;
}

TEST(SurfaceDeviation, ZeroForSymmetriesTheSideOffsetOtherwise) {
  const Polyhedron box = Polyhedron::box({0.1, 0.2, 0.3});
  for (const Pose& s : symmetryTransforms(box)) EXPECT_LT(surfaceDeviation(box, s), 1e-9);
  Pose quarter = Pose::Identity();
  quarter.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // The 0.2 side turned onto the 0.1 one: its ends stand 50 mm off the other side's faces.
  EXPECT_NEAR(surfaceDeviation(box, quarter), 0.05, 1e-3);
  Pose shifted = Pose::Identity();
  shifted.translation() = Eigen::Vector3d(0.0, 0.0, 0.002);
  EXPECT_NEAR(surfaceDeviation(box, shifted), 0.002, 1e-4);
}

TEST(SurfaceDeviation, AChamferLargerOnOneSideIsANearSymmetryOfItsSize) {
  const Polyhedron even = chamferedBar(0.005, 0.005);
  EXPECT_LT(surfaceDeviation(even, halfTurnOfBar()), 1e-6);
  EXPECT_GE(symmetryTransforms(even).size(), 2u);
  // 4 and 6 mm chamfers: the half turn puts each chamfer's face (6 - 4) / sqrt 2 off the
  // other's. The corner test calls it no symmetry; the surface test says how near it is.
  const Polyhedron uneven = chamferedBar(0.004, 0.006);
  EXPECT_EQ(symmetryTransforms(uneven).size(), 1u);
  EXPECT_NEAR(surfaceDeviation(uneven, halfTurnOfBar()), 0.002 / std::sqrt(2.0), 2e-4);
}

TEST(SurfaceDeviation, EmptyModelOrNonFiniteMotionIsInfinitelyFar) {
  EXPECT_TRUE(std::isinf(surfaceDeviation(Polyhedron(), Pose::Identity())));
  Pose bad = Pose::Identity();
  bad.translation().x() = std::nan("");
  EXPECT_TRUE(std::isinf(surfaceDeviation(Polyhedron::box({0.01, 0.01, 0.01}), bad)));
}

}  // namespace
}  // namespace handey
