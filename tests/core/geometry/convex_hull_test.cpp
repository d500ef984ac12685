// convexHullTriangles: the hull's points each once, triangles facing outwards, an exception
// for flat points.

#include "core/geometry/convex_hull.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <exception>
#include <vector>

namespace handey {
namespace {

TEST(ConvexHullTriangles, ACubeWithAPointInsideHasTwelveOutwardTriangles) {
  std::vector<Eigen::Vector3d> points;
  points.emplace_back(0.5, 0.5, 0.5);  // inside: not on the hull
  for (int i = 0; i < 8; ++i) points.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  const HullTriangles hull = convexHullTriangles(points);
  EXPECT_EQ(hull.triangles.size(), 12u);
  std::vector<int> sorted = hull.vertices;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8}));
  const Eigen::Vector3d centre(0.5, 0.5, 0.5);
  for (const Eigen::Vector3i& t : hull.triangles) {
    const Eigen::Vector3d& a = points[t[0]];
    const Eigen::Vector3d n = (points[t[1]] - a).cross(points[t[2]] - a);
    EXPECT_GT(n.dot(a - centre), 0.0) << t.transpose();
    for (int k = 0; k < 3; ++k) {
      EXPECT_NE(std::find(hull.vertices.begin(), hull.vertices.end(), t[k]), hull.vertices.end());
    }
  }
}

TEST(ConvexHullTriangles, FlatPointsThrowQhullsError) {
  const std::vector<Eigen::Vector3d> flat = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  EXPECT_THROW(convexHullTriangles(flat, "flat square"), std::exception);
}

}  // namespace
}  // namespace handey
