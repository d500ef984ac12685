// Polyhedron primitives: box, extruded polygon, cylinder, sphere.

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/common/error.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double signedArea(const std::vector<Eigen::Vector2d>& polygon) {
  double area = 0.0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    area += cross2(polygon[i], polygon[(i + 1) % polygon.size()]);
  }
  return 0.5 * area;
}

// Segments ab and cd share a point (touching counts).
bool segmentsIntersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                       const Eigen::Vector2d& d, double eps) {
  const double d1 = cross2(b - a, c - a), d2 = cross2(b - a, d - a);
  const double d3 = cross2(d - c, a - c), d4 = cross2(d - c, b - c);
  if (((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) &&
      ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))) {
    return true;
  }
  auto on_segment = [eps](const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                          const Eigen::Vector2d& r, double side) {
    // r lies on segment pq when it is collinear (|side| small) and within its extent.
    return std::abs(side) <= eps && (r - p).dot(r - q) <= 0.0;
  };
  return on_segment(a, b, c, d1) || on_segment(a, b, d, d2) || on_segment(c, d, a, d3) ||
         on_segment(c, d, b, d4);
}

bool pointInTriangle(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                     const Eigen::Vector2d& c) {
  return cross2(b - a, p - a) >= 0.0 && cross2(c - b, p - b) >= 0.0 && cross2(a - c, p - c) >= 0.0;
}

// Ear clipping of a simple counter-clockwise polygon without collinear vertices. Returns
// triangles as index triples into `polygon`, counter-clockwise.
std::vector<Eigen::Vector3i> earClip(const std::vector<Eigen::Vector2d>& polygon) {
  std::vector<int> remaining(polygon.size());
  for (std::size_t i = 0; i < polygon.size(); ++i) remaining[i] = static_cast<int>(i);
  std::vector<Eigen::Vector3i> triangles;
  while (remaining.size() > 3) {
    const std::size_t m = remaining.size();
    std::size_t best = m;
    double best_cross = 0.0;
    for (std::size_t i = 0; i < m; ++i) {
      const int prev = remaining[(i + m - 1) % m], cur = remaining[i],
                next = remaining[(i + 1) % m];
      const Eigen::Vector2d &a = polygon[prev], &b = polygon[cur], &c = polygon[next];
      const double turn = cross2(b - a, c - b);
      if (turn <= 0.0) continue;  // reflex or straight: not an ear
      bool empty = true;
      for (std::size_t j = 0; j < m && empty; ++j) {
        const int other = remaining[j];
        if (other == prev || other == cur || other == next) continue;
        empty = !pointInTriangle(polygon[other], a, b, c);
      }
      if (!empty) continue;
      // Among the ears, clip the fattest first: it keeps the triangles well shaped.
      if (best == m || turn > best_cross) {
        best = i;
        best_cross = turn;
      }
    }
    if (best == m) best = 0;  // numerically stuck; cannot happen for a valid simple polygon
    triangles.emplace_back(remaining[(best + m - 1) % m], remaining[best],
                           remaining[(best + 1) % m]);
    remaining.erase(remaining.begin() + static_cast<std::ptrdiff_t>(best));
  }
  triangles.emplace_back(remaining[0], remaining[1], remaining[2]);
  return triangles;
}

void requirePositive(double value, const std::string& shape, const std::string& field) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw InputError(shape, field, "must be positive and finite, got " + std::to_string(value));
  }
}

}  // namespace

Polyhedron Polyhedron::box(const Eigen::Vector3d& size) {
  requirePositive(size.x(), "box", "size x");
  requirePositive(size.y(), "box", "size y");
  requirePositive(size.z(), "box", "size z");
  const Eigen::Vector3d h = size / 2.0;
  std::vector<Eigen::Vector3d> vertices;
  vertices.reserve(8);
  for (int i = 0; i < 8; ++i) {
    vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                          (i & 4) ? h.z() : -h.z());
  }
  // Two counter-clockwise (seen from outside) triangles per side.
  const std::vector<Eigen::Vector3i> triangles = {
      {0, 2, 3}, {0, 3, 1},  // -z
      {4, 5, 7}, {4, 7, 6},  // +z
      {0, 1, 5}, {0, 5, 4},  // -y
      {2, 6, 7}, {2, 7, 3},  // +y
      {0, 4, 6}, {0, 6, 2},  // -x
      {1, 3, 7}, {1, 7, 5},  // +x
  };
  return fromTriangles(vertices, triangles, "box");
}

Polyhedron Polyhedron::extrudedPolygon(const std::vector<Eigen::Vector2d>& polygon_in,
                                       double height) {
  const std::string shape = "extruded polygon";
  requirePositive(height, shape, "height");
  for (std::size_t i = 0; i < polygon_in.size(); ++i) {
    if (!polygon_in[i].allFinite()) {
      throw InputError(shape, "polygon", "point " + std::to_string(i) + " is not finite");
    }
  }
  double extent = 0.0;
  for (const Eigen::Vector2d& p : polygon_in) extent = std::max(extent, p.cwiseAbs().maxCoeff());
  const double eps = 1e-12 * std::max(extent, 1e-300);

  // Drop repeated and collinear points: they would only give zero-area cap triangles.
  std::vector<Eigen::Vector2d> polygon = polygon_in;
  bool changed = true;
  while (changed && polygon.size() >= 3) {
    changed = false;
    for (std::size_t i = 0; i < polygon.size() && polygon.size() >= 3; ++i) {
      const std::size_t m = polygon.size();
      const Eigen::Vector2d& a = polygon[(i + m - 1) % m];
      const Eigen::Vector2d& b = polygon[i];
      const Eigen::Vector2d& c = polygon[(i + 1) % m];
      const double scale = std::max((c - a).norm(), eps);
      if ((b - a).norm() <= eps || std::abs(cross2(b - a, c - b)) <= eps * scale) {
        polygon.erase(polygon.begin() + static_cast<std::ptrdiff_t>(i));
        changed = true;
        --i;
      }
    }
  }
  if (polygon.size() < 3) {
    throw InputError(shape, "polygon",
                     "needs at least 3 non-collinear points, got " +
                         std::to_string(polygon_in.size()) + " points");
  }
  const std::size_t n = polygon.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // neighbours share a point
      if (segmentsIntersect(polygon[i], polygon[(i + 1) % n], polygon[j], polygon[(j + 1) % n],
                            eps * extent)) {
        throw InputError(
            shape, "polygon",
            "is not simple: side " + std::to_string(i) + " meets side " + std::to_string(j));
      }
    }
  }

  const double area = signedArea(polygon);
  if (std::abs(area) <= eps * eps) throw InputError(shape, "polygon", "has zero area");
  if (area < 0.0) std::reverse(polygon.begin(), polygon.end());
  std::vector<Eigen::Vector3d> vertices;
  vertices.reserve(2 * n);
  for (const Eigen::Vector2d& p : polygon) vertices.emplace_back(p.x(), p.y(), 0.0);
  for (const Eigen::Vector2d& p : polygon) vertices.emplace_back(p.x(), p.y(), height);
  std::vector<Eigen::Vector3i> triangles;
  const int ni = static_cast<int>(n);
  for (const Eigen::Vector3i& t : earClip(polygon)) {
    triangles.emplace_back(t[0], t[2], t[1]);                 // bottom, facing -z
    triangles.emplace_back(t[0] + ni, t[1] + ni, t[2] + ni);  // top, facing +z
  }
  for (int i = 0; i < ni; ++i) {
    const int j = (i + 1) % ni;
    triangles.emplace_back(i, j, j + ni);
    triangles.emplace_back(i, j + ni, i + ni);
  }
  return fromTriangles(vertices, triangles, shape);
}

Polyhedron Polyhedron::cylinder(double radius, double length, int sides) {
  requirePositive(radius, "cylinder", "radius");
  requirePositive(length, "cylinder", "length");
  if (sides < 3) {
    throw InputError("cylinder", "sides", "needs at least 3 sides, got " + std::to_string(sides));
  }
  std::vector<Eigen::Vector2d> polygon;
  polygon.reserve(sides);
  for (int i = 0; i < sides; ++i) {
    const double angle = 2.0 * kPi * i / sides;
    polygon.emplace_back(radius * std::cos(angle), radius * std::sin(angle));
  }
  Pose shift = Pose::Identity();
  shift.translation().z() = -length / 2.0;
  Polyhedron prism = extrudedPolygon(polygon, length).transformed(shift);
  prism.source_ = "cylinder";
  return prism;
}

Polyhedron Polyhedron::sphere(double radius, int subdivisions) {
  requirePositive(radius, "sphere", "radius");
  if (subdivisions < 0 || subdivisions > 7) {
    throw InputError("sphere", "subdivisions",
                     "must be in [0, 7], got " + std::to_string(subdivisions));
  }
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                           {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                           {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (Eigen::Vector3d& v : vertices) v.normalize();
  std::vector<Eigen::Vector3i> triangles = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto middle = [&](int a, int b) {
      const std::pair<int, int> key(std::min(a, b), std::max(a, b));
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      vertices.push_back((vertices[a] + vertices[b]).normalized());
      const int index = static_cast<int>(vertices.size()) - 1;
      midpoint.emplace(key, index);
      return index;
    };
    std::vector<Eigen::Vector3i> finer;
    finer.reserve(triangles.size() * 4);
    for (const Eigen::Vector3i& tri : triangles) {
      const int ab = middle(tri[0], tri[1]), bc = middle(tri[1], tri[2]),
                ca = middle(tri[2], tri[0]);
      finer.emplace_back(tri[0], ab, ca);
      finer.emplace_back(tri[1], bc, ab);
      finer.emplace_back(tri[2], ca, bc);
      finer.emplace_back(ab, bc, ca);
    }
    triangles = std::move(finer);
  }
  for (Eigen::Vector3d& v : vertices) v *= radius;
  return fromTriangles(vertices, triangles, "sphere");
}

}  // namespace handey
