// Mesh-mesh collision and distance (FCL) between placed polyhedra.

#include "core/collision/mesh_collision.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

Pose at(double x, double y, double z, double yaw = 0.0) {
  return poseFromXyzRpy(Eigen::Vector3d(x, y, z), Eigen::Vector3d(0, 0, yaw));
}

TEST(MeshCollision, OverlappingBoxesCollide) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(1, 1, 1));
  EXPECT_TRUE(meshesCollide(box, at(0, 0, 0), box, at(0.9, 0, 0)));
  EXPECT_TRUE(meshesCollide(box, at(0, 0, 0), box, at(0.5, 0.5, 0.5)));
  EXPECT_DOUBLE_EQ(meshDistance(box, at(0, 0, 0), box, at(0.9, 0, 0)), 0.0);
}

TEST(MeshCollision, SeparatedBoxesDoNotCollideAndTheirGapIsMeasured) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(1, 1, 1));
  EXPECT_FALSE(meshesCollide(box, at(0, 0, 0), box, at(1.1, 0, 0)));
  const MeshDistance d = meshClosestPoints(box, at(0, 0, 0), box, at(1.25, 0, 0));
  EXPECT_NEAR(d.distance, 0.25, 1e-9);
  EXPECT_NEAR(d.point_a.x(), 0.5, 1e-9) << "nearest points are in the world frame";
  EXPECT_NEAR(d.point_b.x(), 0.75, 1e-9);
}

TEST(MeshCollision, PosesAreApplied) {
  // A long bar and a cube: whether they meet depends on the bar's rotation alone.
  const Polyhedron bar = Polyhedron::box(Eigen::Vector3d(3, 0.2, 0.2));
  const Polyhedron cube = Polyhedron::box(Eigen::Vector3d(0.5, 0.5, 0.5));
  const Pose cube_pose = at(0, 1.2, 0);
  EXPECT_FALSE(meshesCollide(bar, at(0, 0, 0), cube, cube_pose));
  EXPECT_TRUE(meshesCollide(bar, at(0, 0, 0, kPi / 2), cube, cube_pose));
  // Same relative placement, both moved and turned together: same answer.
  const Pose world = poseFromXyzRpy(Eigen::Vector3d(5, -3, 2), Eigen::Vector3d(0.4, 0.2, -1.0));
  EXPECT_FALSE(meshesCollide(bar, world, cube, world * cube_pose));
  EXPECT_TRUE(meshesCollide(bar, world * at(0, 0, 0, kPi / 2), cube, world * cube_pose));
  EXPECT_NEAR(meshDistance(bar, world, cube, world * cube_pose), 1.2 - 0.1 - 0.25, 1e-9);
}

TEST(MeshCollision, SolidInsideAnotherCollides) {
  const Polyhedron big = Polyhedron::box(Eigen::Vector3d(2, 2, 2));
  const Polyhedron small = Polyhedron::box(Eigen::Vector3d(0.2, 0.2, 0.2));
  EXPECT_TRUE(meshesCollide(big, at(0, 0, 0), small, at(0.3, 0.3, 0.3)));
  EXPECT_TRUE(meshesCollide(small, at(0.3, 0.3, 0.3), big, at(0, 0, 0)));
  EXPECT_FALSE(meshesCollide(small, at(2, 0, 0), big, at(0, 0, 0)));
}

TEST(MeshCollision, NonConvexPartNotchIsFree) {
  // A cube placed in the notch of an L-shaped prism touches nothing.
  const Polyhedron l =
      Polyhedron::extrudedPolygon({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, 1.0);
  const Polyhedron cube = Polyhedron::box(Eigen::Vector3d(0.8, 0.8, 0.8));
  EXPECT_FALSE(meshesCollide(l, at(0, 0, 0), cube, at(1.5, 1.5, 0.5)));
  EXPECT_NEAR(meshDistance(l, at(0, 0, 0), cube, at(1.5, 1.5, 0.5)), 0.1, 1e-9);
  EXPECT_TRUE(meshesCollide(l, at(0, 0, 0), cube, at(1.3, 1.5, 0.5)));
}

TEST(MeshCollision, NonFinitePoseIsAnInputError) {
  const Polyhedron box = Polyhedron::box(Eigen::Vector3d(1, 1, 1));
  Pose bad = Pose::Identity();
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(meshesCollide(box, bad, box, at(0, 0, 0)), InputError);
  EXPECT_THROW(meshDistance(box, at(0, 0, 0), box, bad), InputError);
  EXPECT_FALSE(meshesCollide(Polyhedron(), at(0, 0, 0), box, at(0, 0, 0)));
}

TEST(MeshCollision, CollisionMeshAnswersLikeTheFreeFunctions) {
  const auto bar =
      std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d(3, 0.2, 0.2)));
  const auto cube =
      std::make_shared<const Polyhedron>(Polyhedron::box(Eigen::Vector3d(0.5, 0.5, 0.5)));
  const CollisionMesh bar_mesh(bar);
  const CollisionMesh cube_mesh(cube);
  for (int i = 0; i < 16; ++i) {
    const Pose bar_pose = at(0, 0, 0, i * kPi / 16);
    const Pose cube_pose = at(0.1 * i, 1.2, 0);
    SCOPED_TRACE(i);
    EXPECT_EQ(bar_mesh.collides(bar_pose, cube_mesh, cube_pose),
              meshesCollide(*bar, bar_pose, *cube, cube_pose));
    EXPECT_NEAR(bar_mesh.closestPoints(bar_pose, cube_mesh, cube_pose).distance,
                meshDistance(*bar, bar_pose, *cube, cube_pose), 1e-12);
  }
  EXPECT_TRUE(bar_mesh.collides(at(0, 0, 0, kPi / 2), cube_mesh, at(0, 1.2, 0)));
  const CollisionMesh empty(nullptr);
  EXPECT_FALSE(empty.collides(Pose::Identity(), cube_mesh, Pose::Identity()));
  EXPECT_THROW(empty.closestPoints(Pose::Identity(), cube_mesh, Pose::Identity()), InputError);
}

TEST(MeshCollision, RealPartAgainstBox) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/featuretype.STL");
  const Polyhedron part = Polyhedron::loadMesh(path);
  const Eigen::Vector3d size = part.bounds().sizes();
  const Polyhedron slab = Polyhedron::box(Eigen::Vector3d(10 * size.x(), 10 * size.y(), 1.0));
  // The slab just below the part, then lifted into it.
  const double below = part.bounds().min().z() - 0.5 - 0.01;
  EXPECT_FALSE(meshesCollide(part, Pose::Identity(), slab, at(0, 0, below)));
  EXPECT_NEAR(meshDistance(part, Pose::Identity(), slab, at(0, 0, below)), 0.01, 1e-6);
  EXPECT_TRUE(meshesCollide(part, Pose::Identity(), slab, at(0, 0, below + 0.02)));
}

}  // namespace
}  // namespace handey
