// Placements of a real CAD part against a convex hull computed here, with qhull called
// directly and the coplanar facets merged, the polygons and margins worked out independently.
#include <gtest/gtest.h>
#include <libqhullcpp/Qhull.h>
#include <libqhullcpp/QhullFacet.h>
#include <libqhullcpp/QhullFacetList.h>
#include <libqhullcpp/QhullVertex.h>
#include <libqhullcpp/QhullVertexSet.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/geometry/polyhedron.hpp"
#include "core/planning/placements.hpp"
#include "tests/support/test_support.hpp"

namespace handey {
namespace {

struct Plane {
  Eigen::Vector3d normal;
  double offset;
  std::vector<Eigen::Vector3d> points;
};

// Andrew's monotone chain; counter-clockwise.
std::vector<Eigen::Vector2d> hull2d(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

TEST(PlacementsData, TheAngleBlockAgreesWithAnIndependentHull) {
  HANDEY_SHARED_DATA_OR_SKIP(path, "parts/trimesh/angle_block.STL");
  const Polyhedron part = Polyhedron::loadMesh(path);
  const std::vector<Placement> placements = computePlacements(part, path);

  // The centre of mass agrees with the published mass properties.
  HANDEY_SHARED_DATA_OR_SKIP(props_path, "parts/trimesh/mass_properties.json");
  std::ifstream props_in(props_path);
  const nlohmann::json props = nlohmann::json::parse(props_in);
  for (const auto& entry : props) {
    if (entry["filename"] != "angle_block.STL") continue;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(part.centerOfMass()[k], entry["center_mass"][k].get<double>(), 1e-4);
    }
  }

  std::vector<double> coordinates;
  for (const Eigen::Vector3d& v : part.vertices())
    coordinates.insert(coordinates.end(), {v.x(), v.y(), v.z()});
  std::ostringstream messages;
  orgQhull::Qhull qhull;
  qhull.setErrorStream(&messages);
  qhull.setOutputStream(&messages);
  qhull.runQhull("", 3, static_cast<int>(part.vertices().size()), coordinates.data(), "Qt");
  std::vector<Plane> planes;
  const double diagonal = part.bounds().diagonal().norm();
  for (const orgQhull::QhullFacet& facet : qhull.facetList()) {
    if (!facet.isGood()) continue;
    const double* h = facet.hyperplane().coordinates();
    const Eigen::Vector3d n(h[0], h[1], h[2]);
    const double offset = -facet.hyperplane().offset();  // qhull: n.x + offset = 0 on the plane
    auto same = std::find_if(planes.begin(), planes.end(), [&](const Plane& p) {
      return p.normal.dot(n) > std::cos(kCoplanarAngle) &&
             std::abs(p.offset - offset) < 1e-6 * diagonal;
    });
    if (same == planes.end()) {
      planes.push_back({n, offset, {}});
      same = planes.end() - 1;
    }
    for (const orgQhull::QhullVertex& v : facet.vertices()) {
      const double* c = v.point().coordinates();
      same->points.emplace_back(c[0], c[1], c[2]);
    }
  }
  ASSERT_EQ(placements.size(), planes.size());

  const Eigen::Vector3d com = part.centerOfMass();
  int stable = 0;
  for (const Plane& plane : planes) {
    // The placement with this plane.
    const auto it = std::find_if(placements.begin(), placements.end(), [&](const Placement& p) {
      return p.normal.dot(plane.normal) > std::cos(2 * kCoplanarAngle) &&
             std::abs(p.offset - plane.offset) < 1e-5 * diagonal;
    });
    ASSERT_NE(it, placements.end()) << "hull plane " << plane.normal.transpose();
    // The centre of mass projected into the plane's 2-D frame, against the polygon.
    const Eigen::Vector3d u = plane.normal.unitOrthogonal();
    const Eigen::Vector3d w = plane.normal.cross(u);
    std::vector<Eigen::Vector2d> flat;
    for (const Eigen::Vector3d& p : plane.points) flat.emplace_back(u.dot(p), w.dot(p));
    const std::vector<Eigen::Vector2d> polygon = hull2d(flat);
    const Eigen::Vector2d c(u.dot(com), w.dot(com));
    double margin = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < polygon.size(); ++k) {
      const Eigen::Vector2d a = polygon[k], b = polygon[(k + 1) % polygon.size()];
      const Eigen::Vector2d e = (b - a).normalized();
      margin = std::min(margin, e.x() * (c - a).y() - e.y() * (c - a).x());  // left of a->b
    }
    EXPECT_NEAR(it->margin, margin, 1e-5 * diagonal) << "placement " << it->index;
    EXPECT_EQ(it->stable, margin > 0.0) << "placement " << it->index;
    stable += margin > 0.0 ? 1 : 0;
  }
  EXPECT_GE(stable, 4);
  EXPECT_EQ(static_cast<int>(stablePlacements(part, path).size()), stable);
}

}  // namespace
}  // namespace handey
