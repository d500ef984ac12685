// The convex hull through qhull's C++ interface.

#include "core/geometry/convex_hull.hpp"

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullFacet.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertex.h>
#include <libqhullcpp/QhullVertexSet.h>

#include <exception>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

HullTriangles convexHullTriangles(const std::vector<Eigen::Vector3d>& points,
                                  const std::string& label) {
  std::vector<double> coordinates;
  coordinates.reserve(3 * points.size());
  for (const Eigen::Vector3d& v : points)
    coordinates.insert(coordinates.end(), {v.x(), v.y(), v.z()});

  HullTriangles hull;
  std::vector<bool> named(points.size(), false);
  std::ostringstream messages;  // qhull writes its diagnostics here instead of stderr
  orgQhull::Qhull qhull;
  qhull.setErrorStream(&messages);
  qhull.setOutputStream(&messages);
  // Qt: triangulated output, so every facet has exactly three vertices.
  qhull.runQhull(label.c_str(), 3, static_cast<int>(points.size()), coordinates.data(), "Qt");
  for (const orgQhull::QhullFacet& facet : qhull.facetList()) {
    if (!facet.isGood()) continue;
    const orgQhull::QhullVertexSet facet_vertices = facet.vertices();
    if (facet_vertices.size() != 3) continue;
    Eigen::Vector3i tri;
    for (int k = 0; k < 3; ++k) {
      tri[k] = facet_vertices[k].point().id();
      if (!named[static_cast<std::size_t>(tri[k])]) {
        named[static_cast<std::size_t>(tri[k])] = true;
        hull.vertices.push_back(tri[k]);
      }
    }
    const double* plane = facet.hyperplane().coordinates();
    const Eigen::Vector3d normal(plane[0], plane[1], plane[2]);
    const Eigen::Vector3d area_vector =
        (points[tri[1]] - points[tri[0]]).cross(points[tri[2]] - points[tri[0]]);
    if (area_vector.dot(normal) < 0.0) std::swap(tri[1], tri[2]);
    hull.triangles.push_back(tri);
  }
  return hull;
}

Polyhedron Polyhedron::convexHull() const {
  const std::string what = "convex hull";
  if (vertices_.size() < 4) {
    throw InputError(source_, what,
                     "needs at least 4 vertices, the mesh has " + std::to_string(vertices_.size()));
  }
  std::vector<Eigen::Vector3i> triangles;
  try {
    triangles = convexHullTriangles(vertices_, source_).triangles;
  } catch (const std::exception& e) {
    std::string detail = e.what();
    if (detail.size() > 400) detail = detail.substr(0, 400) + "...";
    throw InputError(source_, what, "qhull failed (flat or degenerate point set?): " + detail);
  }
  if (triangles.empty()) throw InputError(source_, what, "qhull returned no facets");
  const std::string hull_source = source_.empty() ? what : source_ + " (convex hull)";
  return fromTriangles(vertices_, triangles, hull_source);
}

}  // namespace handey
