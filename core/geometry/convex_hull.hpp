#pragma once
// The one call of qhull: the triangles of the convex hull of a point set. Polyhedron::convexHull
// makes a mesh of them; the collision pre-test builds its enclosing hulls from them.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace handey {

struct HullTriangles {
  /// Indices into the points, counter-clockwise seen from outside, in qhull's facet order.
  std::vector<Eigen::Vector3i> triangles;
  /// The points on the hull, each once, in the order qhull names them facet by facet (each
  /// facet's vertices in qhull's order, before the triangle is turned to face outwards).
  std::vector<int> vertices;
};

/// qhull with "Qt" (triangulated output): every facet becomes one triangle. Throws qhull's
/// exception (a std::exception; `label` names the points in its message) for flat or
/// degenerate points; the triangles are empty when qhull returns no facet.
HullTriangles convexHullTriangles(const std::vector<Eigen::Vector3d>& points,
                                  const std::string& label = "");

}  // namespace handey
