#include "core/relations/face_overlap.hpp"

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/multi_polygon.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>

namespace handey {
namespace {

namespace bg = boost::geometry;
using Point2 = bg::model::d2::point_xy<double>;
using Polygon2 = bg::model::polygon<Point2>;
using MultiPolygon2 = bg::model::multi_polygon<Polygon2>;

Polygon2 project(const Face& face, const Pose& pose, const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
  Polygon2 polygon;
  for (size_t l = 0; l < face.outline.size(); ++l) {
    bg::model::ring<Point2> ring;
    for (const Eigen::Vector3d& p : face.outline[l]) {
      const Eigen::Vector3d q = pose * p - origin;
      ring.push_back(Point2(q.dot(e1), q.dot(e2)));
    }
    if (l == 0) {
      polygon.outer() = ring;
    } else {
      polygon.inners().push_back(ring);
    }
  }
  bg::correct(polygon);  // orientation and closure as Boost.Geometry wants them
  return polygon;
}

}  // namespace

double faceOverlapArea(const Polyhedron& a, int face_a, const Pose& a_in_b, const Polyhedron& b,
                       int face_b) {
  const Face& fb = b.faces()[face_b];
  const Face& fa = a.faces()[face_a];
  if (fa.outline.empty() || fb.outline.empty()) return 0.0;
  const Eigen::Vector3d n = fb.normal;
  const Eigen::Vector3d e1 = n.unitOrthogonal();
  const Eigen::Vector3d e2 = n.cross(e1);
  const Polygon2 pa = project(fa, a_in_b, fb.centroid, e1, e2);
  const Polygon2 pb = project(fb, Pose::Identity(), fb.centroid, e1, e2);
  MultiPolygon2 overlap;
  try {
    bg::intersection(pa, pb, overlap);
  } catch (const std::exception&) {
    return 0.0;  // degenerate outlines: treat as not touching (the report warns)
  }
  return bg::area(overlap);
}

}  // namespace handey
