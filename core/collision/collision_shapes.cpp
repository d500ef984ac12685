// Making the shapes of the collision world: boxes, convex polytopes and triangle meshes as FCL
// shapes with their bounding boxes and spheres, the enclosing hulls of the convex pre-test,
// detailed meshes cut into pieces, and the grid that buckets the many boxes of the sensed
// occupancy.

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/convex.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include "core/collision/collision_world_internal.hpp"
#include "core/geometry/convex_hull.hpp"

namespace handey::detail {
namespace {

// Bodies with more geoms than this get a GeomGrid.
constexpr size_t kGridGeoms = 24;

void setSphere(Geom& g, const std::vector<Eigen::Vector3d>& points_owner) {
  g.sphere_center = g.obb.center;
  double r = 0.0;
  for (const Eigen::Vector3d& p : points_owner) r = std::max(r, (p - g.sphere_center).norm());
  g.sphere_radius = r;
}

// A polyhedron whose six planar faces are three pairs of opposite, mutually orthogonal
// planes is a box: FCL's box is exact for it and far faster than a mesh.
bool detectBox(const Polyhedron& poly, Eigen::Vector3d& size, Pose& frame) {
  if (!poly.isClosed() || poly.faces().size() != 6) return false;
  std::vector<int> used(6, 0);
  Eigen::Matrix3d axes;
  Eigen::Vector3d center, full;
  int found = 0;
  for (int i = 0; i < 6 && found < 3; ++i) {
    if (used[i]) continue;
    const Face& fi = poly.faces()[i];
    int opposite = -1;
    for (int j = i + 1; j < 6; ++j) {
      if (!used[j] && fi.normal.dot(poly.faces()[j].normal) < -1.0 + 1e-9) opposite = j;
    }
    if (opposite < 0) return false;
    used[i] = used[opposite] = 1;
    const Face& fj = poly.faces()[opposite];
    // The planes are n.x = d_i and -n.x = d_j, so n.x spans [-d_j, d_i].
    axes.col(found) = fi.normal;
    center[found] = 0.5 * (fi.offset - fj.offset);
    full[found] = fi.offset + fj.offset;
    ++found;
  }
  if (found != 3) return false;
  for (int a = 0; a < 3; ++a) {
    for (int b = a + 1; b < 3; ++b) {
      if (std::abs(axes.col(a).dot(axes.col(b))) > 1e-9) return false;
    }
  }
  if ((full.array() <= 0.0).any()) return false;
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2), center[2] = -center[2];
  frame = Pose::Identity();
  frame.linear() = axes;
  frame.translation() = axes * center;
  size = full;
  return true;
}

bool isConvex(const Polyhedron& poly) {
  if (!poly.isClosed() || poly.faces().empty()) return false;
  const double tolerance = 1e-6 * std::max(poly.bounds().diagonal().norm(), 1e-9);
  for (const Face& f : poly.faces()) {
    for (const Eigen::Vector3d& v : poly.vertices()) {
      if (f.normal.dot(v) > f.offset + tolerance) return false;
    }
  }
  return true;
}

std::shared_ptr<const fcl::CollisionGeometryd> makeConvex(const Polyhedron& poly) {
  auto vertices =
      std::make_shared<std::vector<fcl::Vector3d>>(poly.vertices().begin(), poly.vertices().end());
  auto faces = std::make_shared<std::vector<int>>();
  faces->reserve(poly.triangles().size() * 4);
  for (const Eigen::Vector3i& t : poly.triangles()) {
    faces->push_back(3);
    faces->push_back(t[0]);
    faces->push_back(t[1]);
    faces->push_back(t[2]);
  }
  auto convex =
      std::make_shared<fcl::Convexd>(vertices, static_cast<int>(poly.triangles().size()), faces);
  convex->computeLocalAABB();
  return convex;
}

// The convex hull of some points (its triangles alone: a Polyhedron would extract faces and
// edges nobody needs here), pushed out by a margin (1 um) far above the rounding of qhull and the
// tolerance of the intersection test, so that it surely encloses them (a hull that missed a
// sliver of the mesh would make the pre-test answer "free" wrongly); null when qhull cannot
// make one (flat points): the mesh is then tested without it.
std::shared_ptr<const Hull> enclosingHull(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return nullptr;
  Eigen::AlignedBox3d bounds;
  for (const Eigen::Vector3d& p : points) bounds.extend(p);
  HullTriangles facets;
  try {
    facets = convexHullTriangles(points);
  } catch (const std::exception&) {
    return nullptr;  // flat or degenerate points
  }
  // The hull's own points only, numbered in the order qhull names them.
  std::vector<Eigen::Vector3d> hv;
  std::vector<int> index(points.size(), -1);
  for (const int id : facets.vertices) {
    index[static_cast<size_t>(id)] = static_cast<int>(hv.size());
    hv.push_back(points[static_cast<size_t>(id)]);
  }
  std::vector<Eigen::Vector3i> triangles;
  triangles.reserve(facets.triangles.size());
  for (const Eigen::Vector3i& t : facets.triangles) {
    triangles.emplace_back(index[static_cast<size_t>(t[0])], index[static_cast<size_t>(t[1])],
                           index[static_cast<size_t>(t[2])]);
  }
  if (triangles.empty() || hv.size() < 4) return nullptr;
  auto hull = std::make_shared<Hull>();
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& v : hv) center += v;
  center /= static_cast<double>(hv.size());
  // The planes of the hull's own triangles (exact, unlike fitted planar faces), as distances
  // from the interior point. Scaling about that point moves each plane out by (scale - 1)
  // times its distance: the nearest plane sets the scale that moves every one by >= margin.
  double nearest = std::numeric_limits<double>::infinity();
  std::vector<std::pair<int, int>> edges;
  for (const Eigen::Vector3i& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      edges.emplace_back(t[k], t[(k + 1) % 3]);
      edges.emplace_back(t[(k + 1) % 3], t[k]);
    }
    const Eigen::Vector3d n = (hv[t[1]] - hv[t[0]]).cross(hv[t[2]] - hv[t[0]]);
    if (n.norm() == 0.0) continue;
    const Eigen::Vector3d unit = n.normalized();
    const double height = unit.dot(hv[t[0]] - center);
    nearest = std::min(nearest, height);
    hull->planes.emplace_back(unit.x(), unit.y(), unit.z(), height);
  }
  // Ten times the tolerance of convexMayMeet: shapes that touch have hulls overlapping by
  // more than it. Nearly flat points get no hull (the scale would blow it up; their bounding
  // box is about as tight).
  const double margin = 1e-6 * (1.0 + bounds.diagonal().norm());
  if (!(nearest > 100.0 * margin)) return nullptr;
  const double scale = 1.0 + margin / nearest;
  for (Eigen::Vector4d& plane : hull->planes) {
    plane[3] = plane.head<3>().dot(center) + scale * plane[3];  // n.x <= d in the shape frame
  }
  for (const Eigen::Vector3d& v : hv) hull->vertices.push_back(center + scale * (v - center));
  hull->interior = center;
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  hull->first.assign(hv.size() + 1, 0);
  for (const auto& [from, to] : edges) ++hull->first[from + 1];
  for (size_t v = 0; v < hv.size(); ++v) hull->first[v + 1] += hull->first[v];
  for (const auto& [from, to] : edges) hull->neighbours.push_back(to);  // sorted by `from`
  return hull;
}

// Meshes of at least twice kPieceTriangles triangles are cut into at most kMaxPieces pieces
// of at least kPieceTriangles (the pairs of pieces are all tried: more would cost more in
// culling than they save in traversal), and those of at least twice kLeafTriangles again into
// at most kMaxChildren, whose trees are small enough for a near miss to cost little.
constexpr size_t kPieceTriangles = 96;
constexpr size_t kMaxPieces = 16;
constexpr size_t kLeafTriangles = 16;
constexpr size_t kMaxChildren = 8;

std::vector<MeshPiece> cutIntoPieces(const std::vector<Eigen::Vector3d>& verts,
                                     const std::vector<Eigen::Vector3i>& tris, size_t min_size,
                                     size_t max_count, int level);

// One piece from some triangles of a mesh: their own vertices, the triangles renumbered
// (exactly the mesh's triangles: no welding, nothing dropped).
MeshPiece makePiece(const std::vector<Eigen::Vector3d>& verts,
                    const std::vector<Eigen::Vector3i>& tris, int level) {
  std::vector<Eigen::Vector3d> own;
  std::vector<Eigen::Vector3i> renumbered;
  std::map<int, int> index;
  for (const Eigen::Vector3i& t : tris) {
    Eigen::Vector3i r;
    for (int k = 0; k < 3; ++k) {
      const auto [it, fresh] = index.emplace(t[k], static_cast<int>(own.size()));
      if (fresh) own.push_back(verts[t[k]]);
      r[k] = it->second;
    }
    renumbered.push_back(r);
  }
  MeshPiece m;
  m.hull = enclosingHull(own);
  m.obb = fitObb(own);
  m.sphere_center = m.obb.center;
  for (const Eigen::Vector3d& v : own) {
    m.sphere_radius = std::max(m.sphere_radius, (v - m.sphere_center).norm());
  }
  if (level == 0 && tris.size() >= 2 * kLeafTriangles) {
    m.children = cutIntoPieces(own, renumbered, kLeafTriangles, kMaxChildren, level + 1);
    return m;
  }
  m.bvh = makeBvh(own, renumbered);
  return m;
}

// Cuts the triangles at the median of their centroids along the longest extent, recursively,
// into pieces of at least min_size triangles, at most max_count of them.
std::vector<MeshPiece> cutIntoPieces(const std::vector<Eigen::Vector3d>& verts,
                                     const std::vector<Eigen::Vector3i>& tris, size_t min_size,
                                     size_t max_count, int level) {
  const size_t target = std::max(min_size, (tris.size() + max_count - 1) / max_count);
  std::vector<Eigen::Vector3d> centroids;
  centroids.reserve(tris.size());
  for (const Eigen::Vector3i& t : tris) {
    centroids.push_back((verts[t[0]] + verts[t[1]] + verts[t[2]]) / 3.0);
  }
  std::vector<int> order(tris.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::vector<MeshPiece> pieces;
  std::vector<std::pair<size_t, size_t>> todo{{0, order.size()}};  // ranges of `order`
  while (!todo.empty()) {
    const auto [begin, end] = todo.back();
    todo.pop_back();
    if (end - begin <= target) {
      std::vector<Eigen::Vector3i> piece;
      for (size_t i = begin; i < end; ++i) piece.push_back(tris[order[i]]);
      if (!piece.empty()) pieces.push_back(makePiece(verts, piece, level));
      continue;
    }
    Eigen::AlignedBox3d box;
    for (size_t i = begin; i < end; ++i) box.extend(centroids[order[i]]);
    Eigen::Index axis = 0;
    box.diagonal().maxCoeff(&axis);
    const size_t mid = begin + (end - begin) / 2;
    std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                     [&](int x, int y) { return centroids[x][axis] < centroids[y][axis]; });
    todo.emplace_back(begin, mid);
    todo.emplace_back(mid, end);
  }
  return pieces;
}

}  // namespace

std::shared_ptr<const GeomGrid> makeGeomGrid(const std::vector<Obb>& obbs) {
  if (obbs.size() <= kGridGeoms) return nullptr;
  Eigen::AlignedBox3d all;
  std::vector<Eigen::AlignedBox3d> bounds;
  for (const Obb& o : obbs) {
    const Eigen::Vector3d h = o.rotation.cwiseAbs() * o.half;
    bounds.emplace_back(o.center - h, o.center + h);
    all.extend(bounds.back());
  }
  auto grid = std::make_shared<GeomGrid>();
  grid->origin = all.min().head<2>();
  const Eigen::Vector2d extent = all.sizes().head<2>();
  grid->nx = std::clamp(static_cast<int>(std::ceil(extent.x() / grid->cell)), 1, 512);
  grid->ny = std::clamp(static_cast<int>(std::ceil(extent.y() / grid->cell)), 1, 512);
  grid->cell = std::max({grid->cell, extent.x() / grid->nx, extent.y() / grid->ny});
  grid->cells.resize(static_cast<size_t>(grid->nx) * grid->ny);
  grid->top.assign(grid->cells.size(), -std::numeric_limits<double>::infinity());
  for (size_t j = 0; j < bounds.size(); ++j) {
    const Eigen::Vector2d lo = (bounds[j].min().head<2>() - grid->origin) / grid->cell;
    const Eigen::Vector2d hi = (bounds[j].max().head<2>() - grid->origin) / grid->cell;
    const int i0 = std::clamp(static_cast<int>(std::floor(lo.x())), 0, grid->nx - 1);
    const int i1 = std::clamp(static_cast<int>(std::floor(hi.x())), 0, grid->nx - 1);
    const int k0 = std::clamp(static_cast<int>(std::floor(lo.y())), 0, grid->ny - 1);
    const int k1 = std::clamp(static_cast<int>(std::floor(hi.y())), 0, grid->ny - 1);
    for (int k = k0; k <= k1; ++k) {
      for (int i = i0; i <= i1; ++i) {
        const size_t c = static_cast<size_t>(k) * grid->nx + i;
        grid->cells[c].push_back(static_cast<int>(j));
        grid->top[c] = std::max(grid->top[c], bounds[j].max().z());
      }
    }
  }
  return grid;
}

void finishObject(Object& object) {
  if (object.geoms.empty()) return;
  Eigen::AlignedBox3d box;
  for (const Geom& g : object.geoms) {
    box.extend(g.sphere_center - Eigen::Vector3d::Constant(g.sphere_radius));
    box.extend(g.sphere_center + Eigen::Vector3d::Constant(g.sphere_radius));
  }
  object.sphere_center = box.center();
  double r = 0.0;
  for (const Geom& g : object.geoms) {
    r = std::max(r, (g.sphere_center - object.sphere_center).norm() + g.sphere_radius);
  }
  object.sphere_radius = r;
}

Geom boxGeom(const Eigen::Vector3d& size, const Pose& local) {
  Geom g;
  g.shape = std::make_shared<fcl::Boxd>(size);
  g.local = local;
  g.obb.rotation = local.linear();
  g.obb.center = local.translation();
  g.obb.half = 0.5 * size;
  g.sphere_center = g.obb.center;
  g.sphere_radius = g.obb.half.norm();
  g.probe = local * g.obb.half;
  return g;
}

// Geometry of a polyhedron placed at `local` in its owner frame: an FCL box when it is one,
// a convex shape when convex (or when hulls are asked for), a BVH of OBBRSS otherwise (with
// its enclosing hull for the pre-test when `hull_pretest`).
Geom polyGeom(const PolyhedronPtr& poly, const Pose& local, bool use_hull, bool hull_pretest) {
  Eigen::Vector3d size;
  Pose box_frame;
  if (detectBox(*poly, size, box_frame)) return boxGeom(size, local * box_frame);
  Geom g;
  g.local = local;
  std::vector<Eigen::Vector3d> points;
  points.reserve(poly->vertices().size());
  for (const Eigen::Vector3d& v : poly->vertices()) points.push_back(local * v);
  if (isConvex(*poly)) {
    g.shape = makeConvex(*poly);
    if (hull_pretest) g.hull = enclosingHull(poly->vertices());
  } else if (use_hull) {
    const Polyhedron hull = poly->convexHull();
    g.shape = makeConvex(hull);
    if (hull_pretest) g.hull = enclosingHull(hull.vertices());
  } else {
    g.mesh = true;
    if (poly->isClosed()) g.hollow = poly;
    if (hull_pretest) g.hull = enclosingHull(poly->vertices());
    if (hull_pretest && poly->triangles().size() >= 2 * kPieceTriangles) {
      g.pieces = std::make_shared<const std::vector<MeshPiece>>(
          cutIntoPieces(poly->vertices(), poly->triangles(), kPieceTriangles, kMaxPieces, 0));
      g.lazy = std::make_shared<const LazyBvh>(poly->vertices(), poly->triangles());
    } else {
      g.shape = makeBvh(*poly);
    }
  }
  g.obb = fitObb(points);
  setSphere(g, points);
  g.probe = points.front();
  return g;
}

void appendCorners(const Pose& owner, const Obb& box, std::vector<Eigen::Vector3d>& out) {
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? box.half.x() : -box.half.x(),
                                 (c & 2) ? box.half.y() : -box.half.y(),
                                 (c & 4) ? box.half.z() : -box.half.z());
    out.push_back(owner * (box.center + box.rotation * corner));
  }
}

}  // namespace handey::detail
