#include "core/geometry/polygon.hpp"

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <utility>

namespace handey {
namespace {

namespace bg = boost::geometry;
using BgPoint = bg::model::d2::point_xy<double>;
using BgPolygon = bg::model::polygon<BgPoint>;

BgPolygon toBoost(const std::vector<Loop2>& loops) {
  BgPolygon polygon;
  for (std::size_t l = 0; l < loops.size(); ++l) {
    BgPolygon::ring_type ring;
    ring.reserve(loops[l].size() + 1);
    for (const Eigen::Vector2d& q : loops[l]) ring.emplace_back(q.x(), q.y());
    if (l == 0) {
      polygon.outer() = std::move(ring);
    } else {
      polygon.inners().push_back(std::move(ring));
    }
  }
  bg::correct(polygon);  // orientation and closure as Boost.Geometry wants them
  return polygon;
}

}  // namespace

bool pointInPolygon(const std::vector<Loop2>& loops, const Eigen::Vector2d& p,
                    PolygonBoundary boundary) {
  if (loops.empty() || loops[0].size() < 3) return false;
  const BgPolygon polygon = toBoost(loops);
  const BgPoint point(p.x(), p.y());
  return boundary == PolygonBoundary::Inside ? bg::covered_by(point, polygon)
                                             : bg::within(point, polygon);
}

}  // namespace handey
