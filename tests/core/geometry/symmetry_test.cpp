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
  const Polyhedron box = Polyhedron::box({0.1, 0.2, 0.3}).transformed(
      Pose(Eigen::Translation3d(0.05, 0.1, 0.15)));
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

}  // namespace
}  // namespace handey
