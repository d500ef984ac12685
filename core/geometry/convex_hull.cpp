// Polyhedron::convexHull through qhull's C++ interface.

#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullFacet.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertex.h>
#include <libqhullcpp/QhullVertexSet.h>

#include <exception>
#include <sstream>
#include <string>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {

Polyhedron Polyhedron::convexHull() const {
  const std::string what = "convex hull";
  if (vertices_.size() < 4) {
    throw InputError(source_, what,
                     "needs at least 4 vertices, the mesh has " + std::to_string(vertices_.size()));
  }
  std::vector<double> coordinates;
  coordinates.reserve(3 * vertices_.size());
  for (const Eigen::Vector3d& v : vertices_)
    coordinates.insert(coordinates.end(), {v.x(), v.y(), v.z()});

  std::vector<Eigen::Vector3i> triangles;
  std::ostringstream messages;  // qhull writes its diagnostics here instead of stderr
  try {
    orgQhull::Qhull qhull;
    qhull.setErrorStream(&messages);
    qhull.setOutputStream(&messages);
    // Qt: triangulated output, so every facet has exactly three vertices.
    qhull.runQhull(source_.c_str(), 3, static_cast<int>(vertices_.size()), coordinates.data(),
                   "Qt");
    for (const orgQhull::QhullFacet& facet : qhull.facetList()) {
      if (!facet.isGood()) continue;
      const orgQhull::QhullVertexSet facet_vertices = facet.vertices();
      if (facet_vertices.size() != 3) continue;
      Eigen::Vector3i tri(facet_vertices[0].point().id(), facet_vertices[1].point().id(),
                          facet_vertices[2].point().id());
      const double* plane = facet.hyperplane().coordinates();
      const Eigen::Vector3d normal(plane[0], plane[1], plane[2]);
      const Eigen::Vector3d area_vector =
          (vertices_[tri[1]] - vertices_[tri[0]]).cross(vertices_[tri[2]] - vertices_[tri[0]]);
      if (area_vector.dot(normal) < 0.0) std::swap(tri[1], tri[2]);
      triangles.push_back(tri);
    }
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
