#include "core/collision/collision_world.hpp"

#include <ccd/ccd.h>
#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <tuple>
#include <utility>

#include "core/collision/fcl_internal.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/geometry/convex_hull.hpp"
#include "core/geometry/obb.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

using detail::Bvh;
using detail::makeBvh;

// A convex polytope enclosing some geometry (shape frame), for the pre-tests: its vertices
// with their neighbours along the hull's edges (the support search walks them), a point
// inside, and its planes n.x <= d as (n, d).
struct Hull {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<int> first;  // neighbours of vertex v: neighbours[first[v] .. first[v + 1])
  std::vector<int> neighbours;
  Eigen::Vector3d interior = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector4d> planes;
};

// The tree of a whole mesh that is cut into pieces, built on first use: only distances need it
// (the pieces answer collisions), and building it is a third of a detailed arm's first world.
// It keeps its own copy of the triangles (the cached shapes must not keep the polyhedron alive).
class LazyBvh {
 public:
  LazyBvh(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles)
      : vertices_(std::move(vertices)), triangles_(std::move(triangles)) {}
  const fcl::CollisionGeometryd* get() const {
    std::call_once(once_, [this] { bvh_ = makeBvh(vertices_, triangles_); });
    return bvh_.get();
  }

 private:
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  mutable std::once_flag once_;
  mutable std::shared_ptr<const Bvh> bvh_;
};

// One FCL shape of a moving object or a body, with the bounding volumes of the broad phase.
struct Geom {
  // Null for a mesh cut into pieces: its tree is `lazy`'s (see wholeShape()).
  std::shared_ptr<const fcl::CollisionGeometryd> shape;
  std::shared_ptr<const LazyBvh> lazy;
  bool mesh = false;              // a triangle tree (tested by its surface), not a convex solid
  Pose local = Pose::Identity();  // FCL shape frame in the owner frame
  Obb obb;                        // owner frame
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();  // owner frame
  double sphere_radius = 0.0;
  // FCL tests a convex shape as a solid but a triangle mesh by its surface only: a body lying
  // entirely inside a closed non-convex mesh needs the point-containment test below.
  PolyhedronPtr hollow;  // the mesh (in the shape frame) when the shape is a non-convex BVH
  Eigen::Vector3d probe = Eigen::Vector3d::Zero();  // a surface point, owner frame
  // The hull enclosing the shape: for a mesh it is tested first (when it misses the other
  // shape, or its hull, so does the mesh, which is then never traversed) and its planes decide
  // cheaply that a point is outside the mesh; for a convex polytope it is the shape itself,
  // cheaper to search than FCL's. Null for a box, for flat points (no hull) and without
  // CollisionWorldOptions::hull_pretest.
  std::shared_ptr<const Hull> hull;
  // A detailed mesh cut into pieces (struct MeshPiece), so that a near miss is settled by the
  // hulls of the few pieces close to the other shape instead of a deep traversal of the whole
  // tree; null for small meshes.
  std::shared_ptr<const std::vector<struct MeshPiece>> pieces;
};

// Some triangles of a mesh (shape frame) with their enclosing hull and bounds, and either
// their own tree (a leaf) or finer pieces. The pieces' triangles are the mesh's, so its surface
// meets another shape iff a leaf's does.
struct MeshPiece {
  std::shared_ptr<const fcl::CollisionGeometryd> bvh;  // leaves only
  std::shared_ptr<const Hull> hull;                    // null: too flat, never pruned by it
  Obb obb;
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();
  double sphere_radius = 0.0;
  std::vector<MeshPiece> children;
};

// A moving object (a link, a gripper box, a part when held) or a modelled body.
struct Object {
  std::string name;
  std::vector<Geom> geoms;
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();  // owner frame, encloses the geoms
  double sphere_radius = -1.0;                              // < 0: no geometry
  bool empty() const { return geoms.empty(); }
};

// The geoms of a body made of many small boxes (the sensed occupancy) bucketed by their world
// footprint, so that a moving object visits only the boxes under it, not all of them.
struct GeomGrid {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  double cell = 0.04;
  int nx = 0, ny = 0;
  std::vector<std::vector<int>> cells;  // geom indices per cell, row-major (y, then x)
  std::vector<double> top;              // highest point of the geoms of each cell
};

struct StaticBody {
  Object object;  // owner frame = the body frame
  Pose pose = Pose::Identity();
  std::vector<Obb> world_obbs;  // one per geom
  Eigen::Vector3d world_center = Eigen::Vector3d::Zero();
  bool part = false;
  std::shared_ptr<const GeomGrid> grid;  // null: few geoms, all are visited
};

// Bodies with more geoms than this get a GeomGrid.
constexpr size_t kGridGeoms = 24;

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

// Calls f(j) for the geoms j of the body that a sphere (world) may touch, all of them for a
// body without grid, until f returns true; returns whether it did.
template <class F>
bool forGeomsNear(const StaticBody& body, const Eigen::Vector3d& center, double radius, F&& f) {
  const size_t n = body.object.geoms.size();
  if (!body.grid || !std::isfinite(radius)) {
    for (size_t j = 0; j < n; ++j) {
      if (f(j)) return true;
    }
    return false;
  }
  const GeomGrid& g = *body.grid;
  const double x0 = (center.x() - radius - g.origin.x()) / g.cell;
  const double x1 = (center.x() + radius - g.origin.x()) / g.cell;
  const double y0 = (center.y() - radius - g.origin.y()) / g.cell;
  const double y1 = (center.y() + radius - g.origin.y()) / g.cell;
  if (x1 < 0.0 || y1 < 0.0 || x0 >= g.nx || y0 >= g.ny) return false;
  const int i0 = std::max(0, static_cast<int>(std::floor(x0)));
  const int i1 = std::min(g.nx - 1, static_cast<int>(std::floor(x1)));
  const int k0 = std::max(0, static_cast<int>(std::floor(y0)));
  const int k1 = std::min(g.ny - 1, static_cast<int>(std::floor(y1)));
  // Each geom once per call, though it lies in several cells.
  thread_local std::vector<unsigned> seen;
  thread_local unsigned generation = 0;
  if (seen.size() < n) seen.resize(n, 0);
  if (++generation == 0) {
    std::fill(seen.begin(), seen.end(), 0);
    generation = 1;
  }
  const double bottom = center.z() - radius;
  for (int k = k0; k <= k1; ++k) {
    for (int i = i0; i <= i1; ++i) {
      const size_t c = static_cast<size_t>(k) * g.nx + i;
      if (g.top[c] < bottom) continue;
      for (int j : g.cells[c]) {
        if (seen[static_cast<size_t>(j)] == generation) continue;
        seen[static_cast<size_t>(j)] = generation;
        if (f(static_cast<size_t>(j))) return true;
      }
    }
  }
  return false;
}

// A part that can be held: its geometry in the part frame and where its body sits among the
// static bodies (left out of the environment while held).
struct PartModel {
  Object object;
  int static_index = -1;
};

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

void setSphere(Geom& g, const std::vector<Eigen::Vector3d>& points_owner) {
  g.sphere_center = g.obb.center;
  double r = 0.0;
  for (const Eigen::Vector3d& p : points_owner) r = std::max(r, (p - g.sphere_center).norm());
  g.sphere_radius = r;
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

bool outsideHull(const Geom& g, const Eigen::Vector3d& p_shape) {
  if (!g.hull) return false;
  for (const Eigen::Vector4d& plane : g.hull->planes) {
    if (plane.head<3>().dot(p_shape) > plane[3]) return true;
  }
  return false;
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

bool spheresApart(const Eigen::Vector3d& ca, double ra, const Eigen::Vector3d& cb, double rb) {
  return (ca - cb).squaredNorm() > (ra + rb) * (ra + rb);
}

// True when the sphere misses the box (a cheaper rejection than the separating-axis test, and
// a tight one for big flat bodies such as a table, whose bounding sphere is useless).
bool sphereMissesObb(const Eigen::Vector3d& center, double radius, const Obb& box) {
  const Eigen::Vector3d local = box.rotation.transpose() * (center - box.center);
  const Eigen::Vector3d outside = (local.cwiseAbs() - box.half).cwiseMax(0.0);
  return outside.squaredNorm() > radius * radius;
}

// One side of a convex pre-test: an enclosing hull, or an FCL shape (a box or polytope tests
// as itself; any other kind, a mesh without hull, cannot prune).
struct ConvexSide {
  const Hull* hull = nullptr;
  const fcl::CollisionGeometryd* shape = nullptr;
};

// A convex shape placed in the world, for libccd: FCL's own dispatch, traversal node and
// libccd objects cost more than the test itself on small hulls.
struct CcdShape {
  const Hull* hull = nullptr;
  const fcl::Convexd* convex = nullptr;  // both null: a box of half sizes `half`
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  mutable int last = 0;  // the previous support vertex: successive directions are close
};

bool toCcdShape(const ConvexSide& side, const Pose& pose, CcdShape& out) {
  Eigen::Vector3d interior = Eigen::Vector3d::Zero();  // MPR needs a point inside
  if (side.hull) {
    out.hull = side.hull;
    interior = side.hull->interior;
  } else if (side.shape && side.shape->getNodeType() == fcl::GEOM_CONVEX) {
    out.convex = static_cast<const fcl::Convexd*>(side.shape);
    interior = out.convex->getInteriorPoint();
  } else if (side.shape && side.shape->getNodeType() == fcl::GEOM_BOX) {
    out.half = 0.5 * static_cast<const fcl::Boxd*>(side.shape)->side;
  } else {
    return false;
  }
  out.rotation = pose.linear();
  out.translation = pose.translation();
  out.center = pose * interior;
  return true;
}

constexpr size_t kScanVertices = 64;

void ccdSupport(const void* object, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const CcdShape& s = *static_cast<const CcdShape*>(object);
  const Eigen::Vector3d d =
      s.rotation.transpose() * Eigen::Vector3d(dir->v[0], dir->v[1], dir->v[2]);
  Eigen::Vector3d p;
  if (s.hull && s.hull->vertices.size() <= kScanVertices) {
    // A plain scan: cheaper than a walk (whose branches mispredict) on small hulls.
    const std::vector<Eigen::Vector3d>& v = s.hull->vertices;
    size_t best = 0;
    double best_dot = d.dot(v[0]);
    for (size_t i = 1; i < v.size(); ++i) {
      const double dot = d.dot(v[i]);
      if (dot > best_dot) best = i, best_dot = dot;
    }
    p = v[best];
  } else if (s.hull) {
    // Uphill along the hull's edges from the previous answer: on a convex polytope a vertex
    // with no better neighbour is a best one.
    const Hull& h = *s.hull;
    int v = s.last;
    double best = d.dot(h.vertices[v]);
    for (bool moved = true; moved;) {
      moved = false;
      const int from = v;
      for (int k = h.first[from]; k < h.first[from + 1]; ++k) {
        const double dot = d.dot(h.vertices[h.neighbours[k]]);
        if (dot > best) best = dot, v = h.neighbours[k], moved = true;
      }
    }
    s.last = v;
    p = h.vertices[v];
  } else if (s.convex) {
    p = s.convex->findExtremeVertex(d);
  } else {
    p = (d.array() >= 0.0).select(s.half, -s.half);
  }
  const Eigen::Vector3d w = s.rotation * p + s.translation;
  out->v[0] = w.x();
  out->v[1] = w.y();
  out->v[2] = w.z();
}

void ccdCenter(const void* object, ccd_vec3_t* center) {
  const Eigen::Vector3d& c = static_cast<const CcdShape*>(object)->center;
  center->v[0] = c.x();
  center->v[1] = c.y();
  center->v[2] = c.z();
}

// False only when two convex shapes (solids) are apart: libccd's MPR, as FCL runs it, with a
// tolerance (1e-7 m) far below the hulls' margin, so that shapes that touch have hulls that
// overlap by much more than it. True (may meet) when a side cannot be tested so.
bool convexMayMeet(const ConvexSide& a, const Pose& pa, const ConvexSide& b, const Pose& pb) {
  CcdShape sa, sb;
  if (!toCcdShape(a, pa, sa) || !toCcdShape(b, pb, sb)) return true;
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = ccdSupport;
  ccd.support2 = ccdSupport;
  ccd.center1 = ccdCenter;
  ccd.center2 = ccdCenter;
  ccd.max_iterations = 500;
  ccd.mpr_tolerance = 1e-7;
  return ccdMPRIntersect(&sa, &sb, &ccd) != 0;
}

bool isMesh(const Geom& g) { return g.mesh; }

const fcl::CollisionGeometryd* wholeShape(const Geom& g) {
  return g.shape ? g.shape.get() : g.lazy->get();
}

// One piece of a shape in the world for the piece tests: a mesh piece, or the whole shape when
// it is not cut (its hull is the shape itself when convex).
struct PlacedPiece {
  const fcl::CollisionGeometryd* shape = nullptr;  // the exact shape of a leaf
  ConvexSide hull;                                 // what encloses it
  const MeshPiece* piece = nullptr;  // null: the whole shape, with `obb` and `center` given
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
  Obb obb;
  bool obb_placed = false;
};

PlacedPiece placePiece(const MeshPiece& m, const Pose& shape_pose) {
  PlacedPiece p;
  p.shape = m.bvh.get();
  p.hull.hull = m.hull.get();
  p.piece = &m;
  p.center = shape_pose * m.sphere_center;
  p.radius = m.sphere_radius;
  return p;
}

void placePieces(const Geom& g, const Pose& shape_pose, const Obb& obb_world,
                 std::vector<PlacedPiece>& out) {
  out.clear();
  if (!g.pieces) {
    PlacedPiece p;
    p.shape = g.shape.get();
    p.hull = {g.hull.get(), isMesh(g) ? nullptr : g.shape.get()};  // a convex shape encloses itself
    p.center = obb_world.center;
    p.radius = g.sphere_radius;
    p.obb = obb_world;
    p.obb_placed = true;
    out.push_back(p);
    return;
  }
  for (const MeshPiece& m : *g.pieces) out.push_back(placePiece(m, shape_pose));
}

// False when the bounds or the hulls of two placed pieces prove them apart.
bool piecesMayMeet(PlacedPiece& x, const Pose& tx, PlacedPiece& y, const Pose& ty) {
  if (spheresApart(x.center, x.radius, y.center, y.radius)) return false;
  if (!x.obb_placed) x.obb = transformObb(tx, x.piece->obb), x.obb_placed = true;
  if (!y.obb_placed) y.obb = transformObb(ty, y.piece->obb), y.obb_placed = true;
  if (sphereMissesObb(x.center, x.radius, y.obb) || sphereMissesObb(y.center, y.radius, x.obb) ||
      obbDisjoint(x.obb, y.obb)) {
    return false;
  }
  return convexMayMeet(x.hull, tx, y.hull, ty);
}

// Two pieces that may meet: the finer pieces of the bigger one against the other, down to
// the exact test of two leaves.
bool placedPiecesMeet(const PlacedPiece& x, const Pose& tx, const PlacedPiece& y, const Pose& ty) {
  const bool split_x = x.piece && !x.piece->children.empty();
  const bool split_y = y.piece && !y.piece->children.empty();
  if (!split_x && !split_y) {
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(x.shape, tx, y.shape, ty, request, result);
    return result.isCollision();
  }
  if (split_x && (!split_y || x.radius >= y.radius)) {
    PlacedPiece other = y;
    for (const MeshPiece& m : x.piece->children) {
      PlacedPiece c = placePiece(m, tx);
      if (piecesMayMeet(c, tx, other, ty) && placedPiecesMeet(c, tx, other, ty)) return true;
    }
    return false;
  }
  PlacedPiece other = x;
  for (const MeshPiece& m : y.piece->children) {
    PlacedPiece c = placePiece(m, ty);
    if (piecesMayMeet(other, tx, c, ty) && placedPiecesMeet(other, tx, c, ty)) return true;
  }
  return false;
}

// Whether the surfaces (the solids, for convex shapes) of two placed shapes meet: the exact FCL
// test, piece against piece when either is cut, each pair culled first by its spheres, boxes
// and hulls.
bool surfacesMeet(const Geom& a, const Pose& ta, const Obb& obb_a, const Geom& b, const Pose& tb,
                  const Obb& obb_b) {
  if (!a.pieces && !b.pieces) {
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(a.shape.get(), ta, b.shape.get(), tb, request, result);
    return result.isCollision();
  }
  thread_local std::vector<PlacedPiece> pa, pb;
  placePieces(a, ta, obb_a, pa);
  placePieces(b, tb, obb_b, pb);
  for (PlacedPiece& x : pa) {
    for (PlacedPiece& y : pb) {
      if (piecesMayMeet(x, ta, y, tb) && placedPiecesMeet(x, ta, y, tb)) return true;
    }
  }
  return false;
}

bool geomsCollide(const Geom& a, const Pose& owner_a, const Obb& obb_a, const Geom& b,
                  const Pose& owner_b, const Obb& obb_b) {
  if (sphereMissesObb(owner_a * a.sphere_center, a.sphere_radius, obb_b)) return false;
  if (sphereMissesObb(owner_b * b.sphere_center, b.sphere_radius, obb_a)) return false;
  if (obbDisjoint(obb_a, obb_b)) return false;
  const Pose ta = owner_a * a.local;
  const Pose tb = owner_b * b.local;
  // Each hull encloses its mesh (and a convex shape is its own hull): apart hulls, apart
  // shapes, with no mesh traversed and no point-containment test.
  if (((isMesh(a) && a.hull) || (isMesh(b) && b.hull)) &&
      !convexMayMeet({a.hull.get(), a.shape.get()}, ta, {b.hull.get(), b.shape.get()}, tb)) {
    return false;
  }
  if (surfacesMeet(a, ta, obb_a, b, tb, obb_b)) return true;
  // No surface contact: one may still lie wholly inside the other closed mesh. A point of
  // the inner one must then be inside the outer one's bounding box and hull, which is rarely
  // true, before the costly winding number.
  if (b.hollow) {
    const Eigen::Vector3d p = owner_a * a.probe;
    if (obbContains(obb_b, p)) {
      const Eigen::Vector3d local = tb.inverse() * p;
      if (!outsideHull(b, local) && b.hollow->contains(local)) return true;
    }
  }
  if (a.hollow) {
    const Eigen::Vector3d p = owner_b * b.probe;
    if (obbContains(obb_a, p)) {
      const Eigen::Vector3d local = ta.inverse() * p;
      if (!outsideHull(a, local) && a.hollow->contains(local)) return true;
    }
  }
  return false;
}

double geomsDistance(const Geom& a, const Pose& owner_a, const Geom& b, const Pose& owner_b) {
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  const double d = fcl::distance(wholeShape(a), Pose(owner_a * a.local), wholeShape(b),
                                 Pose(owner_b * b.local), request, result);
  return std::max(0.0, d);
}

double distanceToAxis(const Eigen::Vector3d& p, const Eigen::Vector3d& axis) {
  return (p - p.dot(axis) * axis).norm();
}

}  // namespace

struct CollisionWorld::Impl {
  ArmModelPtr arm;
  Gripper gripper;
  CollisionWorldOptions options;

  // Moving objects: the links (index = link index), then the four gripper boxes. A gripper
  // box's owner frame is the box itself (its pose changes with the opening).
  std::vector<Object> objects;
  int link_count = 0;
  int gripper_first = 0;  // index of the first gripper box in objects
  std::vector<StaticBody> statics;
  std::vector<PartModel> parts;

  // Pair tables: self pairs over `objects`; env_enabled[o * statics + s].
  std::vector<std::pair<int, int>> self_pairs;
  std::vector<char> env_enabled;
  std::vector<int> held_partners;  // objects checked against the held part
  std::vector<CollisionWorld::DisabledPair> disabled;
  std::vector<std::string> warnings;

  // Lever-arm ingredients (see leverArms()).
  std::vector<double> own_reach;  // per link: max |p| of its points from its origin
  std::vector<double> own_axis;   // per joint j: max distance of link j+1's points to axis j

  Impl(ArmModelPtr a, Gripper g, const CollisionWorldOptions& o)
      : arm(std::move(a)), gripper(std::move(g)), options(o) {}

  int toolLinkObject() const { return link_count - 1; }

  // `like`: a world of the same arm whose link shapes are reused (null: built).
  void build(const Scene& scene, const Impl* like = nullptr);
  void buildStatics(const Scene& scene);
  static StaticBody sensedStatic(const SensedOccupancy& sensed, const std::string& source);
  int sensed_static = -1;  // index in statics of the sensed occupancy
  void buildPairs();
  void buildLeverArms();
  void disable(const std::string& a, const std::string& b, const std::string& reason) {
    disabled.push_back({a, b, reason});
  }

  // The body at index s as the handle's state has it: moved or re-sensed, or as built.
  const StaticBody& bodyAt(const CollisionWorld::Bodies* bodies, int s) const;
  static std::shared_ptr<const CollisionWorld::Bodies> withChanged(
      const std::shared_ptr<const CollisionWorld::Bodies>& bodies, size_t count, int s,
      std::shared_ptr<const StaticBody> body);

  // Per-query scratch kept per thread so that checks do not allocate.
  struct Frame {
    const CollisionWorld::Bodies* bodies = nullptr;  // the querying handle's state
    std::vector<Pose> link_poses;
    std::vector<Pose> owners;            // per object (+ held at the end)
    std::vector<std::vector<Obb>> obbs;  // per object, per geom, world frame
    std::vector<char> ignored;           // per static body
    const Object* held = nullptr;
    int held_static = -1;
  };

  void resolveHeld(const std::optional<HeldPart>& held, int& part_index) const;
  void resolveIgnored(const std::vector<std::string>& names, std::vector<char>& ignored) const;
  void place(const Eigen::VectorXd& q, double opening, int part_index, const Pose& in_tool,
             Frame& frame) const;
  bool checkPlaced(const Frame& frame, bool self, bool environment, bool all_pairs,
                   CollisionReport& report) const;
  void clearance(const Frame& frame, const CollisionQuery& query, CollisionReport& report) const;
  const Object& objectAt(const Frame& frame, int o) const {
    return o < static_cast<int>(objects.size()) ? objects[o] : *frame.held;
  }
  bool objectPairCollides(const Frame& frame, int o1, int o2) const;
  bool objectStaticCollides(const Frame& frame, int o, int s) const;
  Eigen::VectorXd leverArms(int part_index, const Pose& in_tool) const;
  void checkQ(const Eigen::VectorXd& q, const std::string& field) const;
};

// The state half of a world: the bodies that moved (or the sensed occupancy that was
// replaced) since the model was built, one entry per static body, null where unchanged. Shared
// between copies of a handle until one of them changes it (copy on write).
struct CollisionWorld::Bodies {
  std::vector<std::shared_ptr<const StaticBody>> changed;
};

const StaticBody& CollisionWorld::Impl::bodyAt(const CollisionWorld::Bodies* bodies, int s) const {
  if (bodies != nullptr && bodies->changed[static_cast<size_t>(s)]) {
    return *bodies->changed[static_cast<size_t>(s)];
  }
  return statics[static_cast<size_t>(s)];
}

namespace {

Eigen::Vector3d sphereCenterWorld(const Pose& owner, const Object& o) {
  return owner * o.sphere_center;
}

}  // namespace

void CollisionWorld::Impl::checkQ(const Eigen::VectorXd& q, const std::string& field) const {
  HANDEY_THROW_UNLESS(
      q.size() == arm->dof(), "", field,
      "expected " + std::to_string(arm->dof()) + " joint values, got " + std::to_string(q.size()));
  for (int i = 0; i < q.size(); ++i) {
    HANDEY_THROW_UNLESS(std::isfinite(q[i]), "", field + "[" + std::to_string(i) + "]",
                        "joint value is not finite: " + shortNumber(q[i], 12));
  }
}

void CollisionWorld::Impl::build(const Scene& scene, const Impl* like) {
  HANDEY_REQUIRE(arm != nullptr, "no arm model given");
  const auto& links = arm->links();
  link_count = static_cast<int>(links.size());
  // The trees and hulls of a detailed arm's links are most of a world's construction: a world
  // of another scene for the same arm takes them from one already built.
  const bool reuse = like != nullptr && like->arm == arm &&
                     like->options.link_convex_hulls == options.link_convex_hulls &&
                     like->options.hull_pretest == options.hull_pretest;
  for (const Link& link : links) {
    Object object;
    object.name = link.name;
    if (reuse) {
      object = like->objects[objects.size()];
      objects.push_back(std::move(object));
      continue;
    }
    for (const LinkGeometry& lg : link.collision) {
      if (!lg.shape || lg.shape->triangles().empty()) continue;
      object.geoms.push_back(
          polyGeom(lg.shape, lg.origin, options.link_convex_hulls, options.hull_pretest));
    }
    finishObject(object);
    objects.push_back(std::move(object));
  }
  gripper_first = static_cast<int>(objects.size());
  for (int i = 0; i < 4; ++i) {
    Object object;
    object.name = Gripper::kBoxNames[static_cast<size_t>(i)];
    // Without a gripper the boxes stay as empty objects, so indices keep their meaning and
    // every pair with them is skipped.
    if (options.with_gripper) {
      object.geoms.push_back(boxGeom(gripper.boxSize(i), Pose::Identity()));
    }
    finishObject(object);
    objects.push_back(std::move(object));
  }
  buildStatics(scene);
  buildPairs();
  buildLeverArms();
}

void CollisionWorld::Impl::buildStatics(const Scene& scene) {
  for (const Body& body : scene.bodies()) {
    if (body.role == BodyRole::Clutter) continue;  // the planner does not know it exists
    StaticBody s;
    s.object.name = body.name;
    s.pose = body.pose;
    s.part = body.role == BodyRole::Part;
    HANDEY_THROW_UNLESS(isFinite(body.pose), scene.source, "bodies." + body.name + ".pose",
                        "pose is not finite");
    if (body.shape.kind == Shape::Kind::Box) {
      HANDEY_THROW_UNLESS((body.shape.box.array() > 0.0).all() && body.shape.box.allFinite(),
                          scene.source, "bodies." + body.name + ".shape.box",
                          "box size must be positive");
      s.object.geoms.push_back(boxGeom(
          body.shape.box + Eigen::Vector3d::Constant(2.0 * std::max(0.0, options.box_margin)),
          Pose::Identity()));
    } else {
      HANDEY_THROW_UNLESS(body.geometry && !body.geometry->triangles().empty(), scene.source,
                          "bodies." + body.name + ".shape",
                          "body '" + body.name + "' has no geometry");
      s.object.geoms.push_back(
          polyGeom(body.geometry, Pose::Identity(), false, options.hull_pretest));
    }
    finishObject(s.object);
    for (const Geom& g : s.object.geoms) s.world_obbs.push_back(transformObb(s.pose, g.obb));
    s.world_center = s.pose * s.object.sphere_center;
    statics.push_back(std::move(s));
    if (body.role == BodyRole::Part) {
      PartModel part;
      part.object = statics.back().object;
      part.static_index = static_cast<int>(statics.size()) - 1;
      parts.push_back(std::move(part));
      // Lying in the world, with a margin (the held part, copied above, stays exact).
      if (options.part_margin > 0.0 && body.geometry && !body.geometry->vertices().empty()) {
        Eigen::AlignedBox3d bounds;
        for (const Eigen::Vector3d& v : body.geometry->vertices()) bounds.extend(v);
        Pose centre = Pose::Identity();
        centre.translation() = bounds.center();
        StaticBody& lying = statics.back();
        lying.object.geoms.push_back(
            boxGeom(bounds.sizes() + Eigen::Vector3d::Constant(2.0 * options.part_margin), centre));
        finishObject(lying.object);
        lying.world_obbs.clear();
        for (const Geom& g : lying.object.geoms)
          lying.world_obbs.push_back(transformObb(lying.pose, g.obb));
        lying.world_center = lying.pose * lying.object.sphere_center;
      }
    }
  }
  // What the sensor saw, always present (perhaps empty) so that pair tables keep their size
  // when it is replaced.
  sensed_static = static_cast<int>(statics.size());
  statics.push_back(sensedStatic(scene.sensed, scene.source));
}

StaticBody CollisionWorld::Impl::sensedStatic(const SensedOccupancy& sensed,
                                              const std::string& source) {
  StaticBody s;
  s.object.name = kSensedBodyName;
  for (size_t k = 0; k < sensed.boxes.size(); ++k) {
    const Eigen::Matrix<double, 6, 1>& b = sensed.boxes[k];
    const Eigen::Vector3d lo = b.head<3>(), hi = b.tail<3>();
    HANDEY_THROW_UNLESS(b.allFinite() && (hi.array() > lo.array()).all(), source,
                        "sensed.boxes[" + std::to_string(k) + "]",
                        "a sensed box must be finite with max above min");
    Pose local = Pose::Identity();
    local.translation() = 0.5 * (lo + hi);
    s.object.geoms.push_back(boxGeom(hi - lo, local));
  }
  finishObject(s.object);
  for (const Geom& g : s.object.geoms) s.world_obbs.push_back(transformObb(s.pose, g.obb));
  s.world_center = s.object.sphere_center;
  s.grid = makeGeomGrid(s.world_obbs);
  return s;
}

void CollisionWorld::Impl::buildPairs() {
  const int n_objects = static_cast<int>(objects.size());
  const int n_statics = static_cast<int>(statics.size());
  const int dof = arm->dof();
  const int tool = toolLinkObject();

  // Link pairs named by the model (adjacent links and SRDF pairs); any URDF link merged into
  // one of ours counts as that link.
  std::vector<char> model_disabled(static_cast<size_t>(link_count * link_count), 0);
  for (const auto& [a, b] : arm->disabledPairs()) {
    int ia = arm->linkIndex(a), ib = arm->linkIndex(b);
    if (ia < 0 || ib < 0) {
      for (int k = 0; k < link_count; ++k) {
        if (arm->links()[k].name == a) ia = k;
        if (arm->links()[k].name == b) ib = k;
      }
    }
    if (ia < 0 || ib < 0 || ia == ib) continue;
    model_disabled[ia * link_count + ib] = model_disabled[ib * link_count + ia] = 1;
  }
  // Pairs the caller names: link-link ones join the model's, link-body ones are kept for the
  // environment table below.
  std::vector<std::pair<int, int>> option_link_body;  // (link index, static index)
  auto staticIndex = [&](const std::string& name) {
    for (int s = 0; s < n_statics; ++s) {
      if (statics[s].object.name == name) return s;
    }
    return -1;
  };
  for (const auto& [a, b] : options.disabled_pairs) {
    const int ia = arm->linkIndex(a), ib = arm->linkIndex(b);
    if (ia >= 0 && ib >= 0) {
      if (ia != ib) model_disabled[ia * link_count + ib] = model_disabled[ib * link_count + ia] = 1;
    } else if (ia >= 0 && staticIndex(b) >= 0) {
      option_link_body.emplace_back(ia, staticIndex(b));
    } else if (ib >= 0 && staticIndex(a) >= 0) {
      option_link_body.emplace_back(ib, staticIndex(a));
    }
  }

  // Configurations that move only joint j (the others at 0), to find pairs touching at every
  // angle of the single joint between them.
  const int samples = std::max(2, options.always_touching_samples);
  auto jointSamples = [&](int j) {
    std::vector<Eigen::VectorXd> qs;
    const Joint& joint = arm->joints()[j];
    for (int k = 0; k < samples; ++k) {
      Eigen::VectorXd q = Eigen::VectorXd::Zero(dof);
      q[j] = joint.lower + (joint.upper - joint.lower) * k / (samples - 1);
      qs.push_back(q);
    }
    return qs;
  };
  Frame frame;
  auto touchesAlways = [&](const std::vector<Eigen::VectorXd>& qs,
                           const std::vector<double>& openings, int o, int s_or_o,
                           bool with_static) {
    for (const Eigen::VectorXd& q : qs) {
      for (double w : openings) {
        place(q, w, -1, Pose::Identity(), frame);
        const bool hit = with_static ? objectStaticCollides(frame, o, s_or_o)
                                     : objectPairCollides(frame, o, s_or_o);
        if (!hit) return false;
      }
    }
    return true;
  };

  for (int a = 0; a < n_objects; ++a) {
    for (int b = a + 1; b < n_objects; ++b) {
      if (objects[a].empty() || objects[b].empty()) continue;
      const bool a_link = a < link_count, b_link = b < link_count;
      const std::string& na = objects[a].name;
      const std::string& nb = objects[b].name;
      if (a_link && b_link) {
        if (b == a + 1) {
          disable(na, nb, "adjacent links");
          continue;
        }
        if (model_disabled[a * link_count + b]) {
          disable(na, nb, "disabled by the arm model (SRDF) or the caller");
          continue;
        }
      } else if (!a_link && !b_link) {
        disable(na, nb, "parts of the gripper");
        continue;
      } else {
        const int link = a_link ? a : b;
        const int box = a_link ? b : a;
        if (link == tool) {
          disable(na, nb, "gripper mounted on the tool link");
          continue;
        }
        if (link == tool - 1 && dof >= 1 &&
            touchesAlways(jointSamples(dof - 1), {gripper.openingMin(), gripper.openingMax()}, box,
                          link, false)) {
          disable(na, nb, "touching at every angle of joint " + arm->joints()[dof - 1].name);
          warnings.push_back("gripper box " + objects[box].name + " touches link " +
                             objects[link].name +
                             " at every angle of the last joint; the pair "
                             "is not checked");
          continue;
        }
      }
      self_pairs.emplace_back(a, b);
    }
  }

  env_enabled.assign(static_cast<size_t>(n_objects) * static_cast<size_t>(n_statics), 1);
  for (int o = 0; o < n_objects; ++o) {
    for (int s = 0; s < n_statics; ++s) {
      const std::string& no = objects[o].name;
      const std::string& ns = statics[s].object.name;
      if (objects[o].empty()) {
        env_enabled[o * n_statics + s] = 0;
        continue;
      }
      if (s == sensed_static) {
        // Seen in the V-area: every moving object but the root, which never moves there.
        env_enabled[o * n_statics + s] = o != 0;
        continue;
      }
      if (o == 0) {
        // The root link never moves: the answer is the same at every configuration.
        env_enabled[o * n_statics + s] = 0;
        place(Eigen::VectorXd::Zero(dof), gripper.openingMax(), -1, Pose::Identity(), frame);
        if (objectStaticCollides(frame, o, s)) {
          disable(no, ns, "root link touches the body (it never moves)");
          warnings.push_back("root link " + no + " intersects body " + ns +
                             "; the pair is not checked");
        } else {
          disable(no, ns, "root link does not move");
        }
        continue;
      }
      if (o == 1 && dof >= 1 &&
          touchesAlways(jointSamples(0), {gripper.openingMax()}, o, s, true)) {
        env_enabled[o * n_statics + s] = 0;
        disable(no, ns, "touching at every angle of joint " + arm->joints()[0].name);
        warnings.push_back("link " + no + " intersects body " + ns +
                           " at every angle of the first joint; the pair is not checked");
      }
    }
  }

  for (const auto& [link, body] : option_link_body) {
    if (!env_enabled[link * n_statics + body]) continue;
    env_enabled[link * n_statics + body] = 0;
    disable(objects[link].name, statics[body].object.name, "allowed by the caller");
  }

  // The held part sits between the fingers by definition; everything else is checked.
  for (int o = 0; o < n_objects; ++o) {
    if (objects[o].empty()) continue;
    if (o == gripper_first + Gripper::kFingerLeft || o == gripper_first + Gripper::kFingerRight) {
      continue;
    }
    held_partners.push_back(o);
  }
}

void CollisionWorld::Impl::buildLeverArms() {
  const int dof = arm->dof();
  own_reach.assign(static_cast<size_t>(link_count), 0.0);
  own_axis.assign(static_cast<size_t>(dof), 0.0);
  auto pointsOfLink = [&](int k) {
    std::vector<Eigen::Vector3d> points;
    for (const LinkGeometry& lg : arm->links()[k].collision) {
      if (!lg.shape) continue;
      for (const Eigen::Vector3d& v : lg.shape->vertices()) points.push_back(lg.origin * v);
    }
    if (k == link_count - 1) {
      // The gripper at both ends of its range: distance to an axis is convex, so the corners
      // at the extreme openings bound every opening between.
      const Pose g = arm->toolOffset() * gripper.mountPose();
      for (double w : {gripper.openingMin(), gripper.openingMax()}) {
        for (int b = 0; b < 4; ++b) {
          const Pose box = g * gripper.boxPose(b, w);
          const Eigen::Vector3d h = 0.5 * gripper.boxSize(b);
          for (int c = 0; c < 8; ++c) {
            const Eigen::Vector3d corner((c & 1) ? h.x() : -h.x(), (c & 2) ? h.y() : -h.y(),
                                         (c & 4) ? h.z() : -h.z());
            points.push_back(box * corner);
          }
        }
      }
    }
    return points;
  };
  for (int k = 1; k < link_count; ++k) {
    const std::vector<Eigen::Vector3d> points = pointsOfLink(k);
    const Eigen::Vector3d& axis = arm->joints()[k - 1].axis;
    for (const Eigen::Vector3d& p : points) {
      own_reach[k] = std::max(own_reach[k], p.norm());
      own_axis[k - 1] = std::max(own_axis[k - 1], distanceToAxis(p, axis));
    }
  }
}

Eigen::VectorXd CollisionWorld::Impl::leverArms(int part_index, const Pose& in_tool) const {
  const int dof = arm->dof();
  const auto& joints = arm->joints();
  std::vector<double> reach(own_reach);
  std::vector<double> axis_dist(own_axis);
  if (part_index >= 0 && dof >= 1) {
    const Object& part = parts[part_index].object;
    const Eigen::Vector3d c = arm->toolOffset() * in_tool * part.sphere_center;
    reach[dof] = std::max(reach[dof], c.norm() + part.sphere_radius);
    axis_dist[dof - 1] =
        std::max(axis_dist[dof - 1], distanceToAxis(c, joints[dof - 1].axis) + part.sphere_radius);
  }
  // reach[k] bounds |p| (from link k's origin) of every point on links k..end; link k + 1's
  // origin sits at joints[k].origin.translation() in link k's frame.
  for (int k = dof - 1; k >= 1; --k) {
    reach[k] = std::max(reach[k], joints[k].origin.translation().norm() + reach[k + 1]);
  }
  Eigen::VectorXd r(dof);
  for (int j = 0; j < dof; ++j) {
    double value = axis_dist[j];
    if (j + 1 < dof) {
      const Eigen::Vector3d t = joints[j + 1].origin.translation();
      value = std::max(value, distanceToAxis(t, joints[j].axis) + reach[j + 2]);
    }
    r[j] = value;
  }
  return r;
}

void CollisionWorld::Impl::resolveHeld(const std::optional<HeldPart>& held, int& part_index) const {
  part_index = -1;
  if (!held) return;
  for (size_t p = 0; p < parts.size(); ++p) {
    if (parts[p].object.name == held->name) {
      part_index = static_cast<int>(p);
      break;
    }
  }
  HANDEY_THROW_UNLESS(part_index >= 0, "", "held",
                      "'" + held->name + "' is not a part of the scene");
  HANDEY_THROW_UNLESS(isFinite(held->in_tool), "", "held.in_tool",
                      "pose of the held part is not finite");
}

void CollisionWorld::Impl::resolveIgnored(const std::vector<std::string>& names,
                                          std::vector<char>& ignored) const {
  ignored.assign(statics.size(), 0);
  for (const std::string& name : names) {
    bool found = false;
    for (size_t s = 0; s < statics.size(); ++s) {
      if (statics[s].object.name == name) ignored[s] = 1, found = true;
    }
    HANDEY_THROW_UNLESS(found, "", "ignore_bodies", "unknown or unmodelled body '" + name + "'");
  }
}

void CollisionWorld::Impl::place(const Eigen::VectorXd& q, double opening, int part_index,
                                 const Pose& in_tool, Frame& frame) const {
  arm->linkPoses(q, frame.link_poses);
  const int n_objects = static_cast<int>(objects.size());
  frame.owners.resize(objects.size() + 1);
  frame.obbs.resize(objects.size() + 1);
  for (int k = 0; k < link_count; ++k) frame.owners[k] = frame.link_poses[k];
  const Pose tool = frame.link_poses.back() * arm->toolOffset();
  const Pose g = tool * gripper.mountPose();
  const double w = gripper.clampOpening(opening);
  for (int b = 0; b < 4; ++b) frame.owners[gripper_first + b] = g * gripper.boxPose(b, w);
  frame.held = nullptr;
  frame.held_static = -1;
  if (part_index >= 0) {
    frame.held = &parts[part_index].object;
    frame.held_static = parts[part_index].static_index;
    frame.owners[n_objects] = tool * in_tool;
  }
  for (int o = 0; o <= n_objects; ++o) {
    const Object* object = o < n_objects ? &objects[o] : frame.held;
    std::vector<Obb>& obbs = frame.obbs[o];
    obbs.clear();
    if (!object) continue;
    for (const Geom& geom : object->geoms) obbs.push_back(transformObb(frame.owners[o], geom.obb));
  }
}

bool CollisionWorld::Impl::objectPairCollides(const Frame& frame, int o1, int o2) const {
  const Object& a = objectAt(frame, o1);
  const Object& b = objectAt(frame, o2);
  const Pose& pa = frame.owners[o1];
  const Pose& pb = frame.owners[o2];
  if (spheresApart(sphereCenterWorld(pa, a), a.sphere_radius, sphereCenterWorld(pb, b),
                   b.sphere_radius)) {
    return false;
  }
  for (size_t i = 0; i < a.geoms.size(); ++i) {
    for (size_t j = 0; j < b.geoms.size(); ++j) {
      if (geomsCollide(a.geoms[i], pa, frame.obbs[o1][i], b.geoms[j], pb, frame.obbs[o2][j])) {
        return true;
      }
    }
  }
  return false;
}

bool CollisionWorld::Impl::objectStaticCollides(const Frame& frame, int o, int s) const {
  const Object& a = objectAt(frame, o);
  const StaticBody& body = bodyAt(frame.bodies, s);
  const Pose& pa = frame.owners[o];
  const Eigen::Vector3d ca = sphereCenterWorld(pa, a);
  if (spheresApart(ca, a.sphere_radius, body.world_center, body.object.sphere_radius)) {
    return false;
  }
  return forGeomsNear(body, ca, a.sphere_radius, [&](size_t j) {
    // The object's sphere against each box of the body: tight for big flat bodies.
    if (sphereMissesObb(ca, a.sphere_radius, body.world_obbs[j])) return false;
    for (size_t i = 0; i < a.geoms.size(); ++i) {
      if (geomsCollide(a.geoms[i], pa, frame.obbs[o][i], body.object.geoms[j], body.pose,
                       body.world_obbs[j])) {
        return true;
      }
    }
    return false;
  });
}

bool CollisionWorld::Impl::checkPlaced(const Frame& frame, bool self, bool environment,
                                       bool all_pairs, CollisionReport& report) const {
  const int n_objects = static_cast<int>(objects.size());
  const int n_statics = static_cast<int>(statics.size());
  const int held = n_objects;
  auto hit = [&](int o, const std::string& other) {
    report.collision = true;
    report.pairs.emplace_back(objectAt(frame, o).name, other);
    return !all_pairs;
  };
  if (environment) {
    auto staticUsable = [&](int s) { return !frame.ignored[s] && s != frame.held_static; };
    // The gripper and held part first: they are where contact usually happens.
    for (int o = n_objects; o >= 0; --o) {
      if (o == held && !frame.held) continue;
      for (int s = 0; s < n_statics; ++s) {
        if (!staticUsable(s)) continue;
        if (o != held && !env_enabled[o * n_statics + s]) continue;
        if (objectStaticCollides(frame, o, s) && hit(o, statics[s].object.name)) return true;
      }
    }
  }
  if (self) {
    if (frame.held) {
      for (int o : held_partners) {
        if (objectPairCollides(frame, held, o) && hit(held, objects[o].name)) return true;
      }
    }
    for (const auto& [a, b] : self_pairs) {
      if (objectPairCollides(frame, a, b) && hit(a, objects[b].name)) return true;
    }
  }
  return report.collision;
}

void CollisionWorld::Impl::clearance(const Frame& frame, const CollisionQuery& query,
                                     CollisionReport& report) const {
  const int n_objects = static_cast<int>(objects.size());
  const int n_statics = static_cast<int>(statics.size());
  const int held = n_objects;
  struct Candidate {
    double bound;
    int o;      // moving object
    int other;  // object index, or static index when is_static
    bool is_static;
    int gi, gj;
  };
  std::vector<Candidate> candidates;
  const double limit = query.clearance_limit;
  auto consider = [&](int o, int other, bool is_static) {
    const Object& a = objectAt(frame, o);
    const Object& b = is_static ? bodyAt(frame.bodies, other).object : objectAt(frame, other);
    const Pose& pb = is_static ? bodyAt(frame.bodies, other).pose : frame.owners[other];
    const double sphere_gap =
        (sphereCenterWorld(frame.owners[o], a) - pb * b.sphere_center).norm() - a.sphere_radius -
        b.sphere_radius;
    if (sphere_gap >= limit) return;
    const auto pairWith = [&](size_t j) {
      for (size_t i = 0; i < a.geoms.size(); ++i) {
        const Obb& obb_b =
            is_static ? bodyAt(frame.bodies, other).world_obbs[j] : frame.obbs[other][j];
        const double bound = std::max({0.0, sphere_gap, obbGap(frame.obbs[o][i], obb_b)});
        if (bound < limit) {
          candidates.push_back(
              {bound, o, other, is_static, static_cast<int>(i), static_cast<int>(j)});
        }
      }
      return false;
    };
    if (is_static) {
      forGeomsNear(bodyAt(frame.bodies, other), sphereCenterWorld(frame.owners[o], a),
                   a.sphere_radius + limit, pairWith);
    } else {
      for (size_t j = 0; j < b.geoms.size(); ++j) pairWith(j);
    }
  };
  if (query.environment) {
    for (int o = 0; o <= n_objects; ++o) {
      if (o == held && !frame.held) continue;
      for (int s = 0; s < n_statics; ++s) {
        if (frame.ignored[s] || s == frame.held_static) continue;
        if (o != held && !env_enabled[o * n_statics + s]) continue;
        consider(o, s, true);
      }
    }
  }
  if (query.self) {
    if (frame.held) {
      for (int o : held_partners) consider(held, o, false);
    }
    for (const auto& [a, b] : self_pairs) consider(a, b, false);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& x, const Candidate& y) { return x.bound < y.bound; });
  double best = limit;
  for (const Candidate& c : candidates) {
    if (c.bound >= best) break;  // every later pair is at least this far apart
    const Object& a = objectAt(frame, c.o);
    const Geom& ga = a.geoms[c.gi];
    const Geom& gb = c.is_static ? bodyAt(frame.bodies, c.other).object.geoms[c.gj]
                                 : objectAt(frame, c.other).geoms[c.gj];
    const Pose& pb = c.is_static ? bodyAt(frame.bodies, c.other).pose : frame.owners[c.other];
    const double d = geomsDistance(ga, frame.owners[c.o], gb, pb);
    if (d < best) {
      best = d;
      report.closest_pair = {
          a.name, c.is_static ? statics[c.other].object.name : objectAt(frame, c.other).name};
    }
  }
  report.clearance = best;
}

// ---------------------------------------------------------------------------------------

CollisionWorld::CollisionWorld(ArmModelPtr arm, Gripper gripper, const Scene& scene,
                               const CollisionWorldOptions& options) {
  auto impl = std::make_shared<Impl>(std::move(arm), std::move(gripper), options);
  impl->build(scene);
  impl_ = std::move(impl);
}

CollisionWorld::CollisionWorld(const CollisionWorld& like, const Scene& scene,
                               const CollisionWorldOptions& options) {
  auto impl = std::make_shared<Impl>(like.impl_->arm, like.impl_->gripper, options);
  impl->build(scene, like.impl_.get());
  impl_ = std::move(impl);
}

CollisionWorld::~CollisionWorld() = default;
CollisionWorld::CollisionWorld(const CollisionWorld&) = default;
CollisionWorld& CollisionWorld::operator=(const CollisionWorld&) = default;
CollisionWorld::CollisionWorld(CollisionWorld&&) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&&) noexcept = default;

const ArmModel& CollisionWorld::arm() const { return *impl_->arm; }
const ArmModelPtr& CollisionWorld::armPtr() const { return impl_->arm; }
const Gripper& CollisionWorld::gripper() const { return impl_->gripper; }

CollisionReport CollisionWorld::check(const Eigen::VectorXd& q, double opening,
                                      const std::optional<HeldPart>& held,
                                      const CollisionQuery& query) const {
  impl_->checkQ(q, "q");
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  int part_index = -1;
  impl_->resolveHeld(held, part_index);
  impl_->resolveIgnored(query.ignore_bodies, frame.ignored);
  impl_->place(q, opening, part_index, held ? held->in_tool : Pose::Identity(), frame);
  CollisionReport report;
  impl_->checkPlaced(frame, query.self, query.environment, query.all_pairs, report);
  if (query.want_clearance) {
    if (report.collision) {
      report.clearance = 0.0;
      report.closest_pair = report.pairs.front();
    } else {
      impl_->clearance(frame, query, report);
    }
  }
  return report;
}

namespace {

// Samples k = 0..steps of a segment in checkSegment's order (both ends, then breadth-first
// bisection), stopping at the first collision; with `earliest` the unchecked samples before
// the hit are then scanned in order. test(k, report) is true on a collision. Returns the
// colliding sample or -1.
template <class Test>
int sampleSegment(int steps, const SegmentQuery& query, SegmentReport& out,
                  CollisionReport& hit_report, Test&& test) {
  thread_local std::vector<char> done;
  thread_local std::vector<std::pair<int, int>> queue;
  done.assign(static_cast<size_t>(steps) + 1, 0);
  queue.clear();
  int hit = -1;
  auto record = [&](int k) {
    done[k] = 1;
    ++out.checked;
    CollisionReport report;
    if (!test(k, report)) return false;
    hit = k;
    hit_report = std::move(report);
    return true;
  };
  bool stop = false;
  if (query.check_endpoints) stop = record(0) || record(steps);
  queue.emplace_back(0, steps);
  for (size_t head = 0; !stop && head < queue.size(); ++head) {
    const auto [lo, hi] = queue[head];
    if (hi - lo < 2) continue;
    const int mid = lo + (hi - lo) / 2;
    if (record(mid)) break;
    queue.emplace_back(lo, mid);
    queue.emplace_back(mid, hi);
  }
  if (hit >= 0 && query.earliest) {
    for (int k = query.check_endpoints ? 0 : 1; k < hit; ++k) {
      if (done[k]) continue;
      if (record(k)) break;
    }
  }
  return hit;
}

int segmentSteps(double bound, double resolution) {
  // A bound beyond a million steps means a nonsensical segment; cap so the call returns.
  return static_cast<int>(std::clamp(std::ceil(bound / resolution), 1.0, 1e6));
}

}  // namespace

SegmentReport CollisionWorld::checkSegment(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b,
                                           double opening, const std::optional<HeldPart>& held,
                                           const SegmentQuery& query) const {
  impl_->checkQ(q_a, "q_a");
  impl_->checkQ(q_b, "q_b");
  HANDEY_THROW_UNLESS(std::isfinite(query.resolution) && query.resolution > 0.0, "", "resolution",
                      "must be positive, got " + shortNumber(query.resolution, 12));
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  int part_index = -1;
  impl_->resolveHeld(held, part_index);
  impl_->resolveIgnored(query.ignore_bodies, frame.ignored);
  const Pose in_tool = held ? held->in_tool : Pose::Identity();
  gripper().clampOpening(opening);  // throws on NaN before any work

  SegmentReport out;
  const Eigen::VectorXd dq = q_b - q_a;
  out.displacement_bound = impl_->leverArms(part_index, in_tool).dot(dq.cwiseAbs());
  const int steps = segmentSteps(out.displacement_bound, query.resolution);
  out.steps = steps;
  CollisionReport hit_report;
  const int hit = sampleSegment(steps, query, out, hit_report, [&](int k, CollisionReport& r) {
    const Eigen::VectorXd q = q_a + (static_cast<double>(k) / steps) * dq;
    impl_->place(q, opening, part_index, in_tool, frame);
    return impl_->checkPlaced(frame, query.self, query.environment, false, r);
  });
  if (hit >= 0) {
    out.collision = true;
    out.t = static_cast<double>(hit) / steps;
    out.q = q_a + out.t * dq;
    out.report = std::move(hit_report);
  }
  return out;
}

Eigen::VectorXd CollisionWorld::leverArms(const std::optional<HeldPart>& held) const {
  int part_index = -1;
  impl_->resolveHeld(held, part_index);
  return impl_->leverArms(part_index, held ? held->in_tool : Pose::Identity());
}

double CollisionWorld::displacementBound(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b,
                                         const std::optional<HeldPart>& held) const {
  impl_->checkQ(q_a, "q_a");
  impl_->checkQ(q_b, "q_b");
  return leverArms(held).dot((q_b - q_a).cwiseAbs());
}

void CollisionWorld::setBodyPose(const std::string& body, const Pose& pose_world) {
  HANDEY_THROW_UNLESS(isFinite(pose_world), "", "pose", "pose of '" + body + "' is not finite");
  const Impl& w = *impl_;
  for (int s = 0; s < static_cast<int>(w.statics.size()); ++s) {
    if (s == w.sensed_static || w.statics[static_cast<size_t>(s)].object.name != body) continue;
    auto moved = std::make_shared<StaticBody>(w.bodyAt(bodies_.get(), s));
    moved->pose = pose_world;
    for (size_t j = 0; j < moved->object.geoms.size(); ++j) {
      moved->world_obbs[j] = transformObb(moved->pose, moved->object.geoms[j].obb);
    }
    moved->world_center = moved->pose * moved->object.sphere_center;
    bodies_ = Impl::withChanged(bodies_, w.statics.size(), s, std::move(moved));
    return;
  }
  throw InputError("", "body", "unknown or unmodelled body '" + body + "'");
}

std::shared_ptr<const CollisionWorld::Bodies> CollisionWorld::Impl::withChanged(
    const std::shared_ptr<const Bodies>& bodies, size_t count, int s,
    std::shared_ptr<const StaticBody> body) {
  // Copy on write: other handles of the same model keep seeing what they saw.
  auto changed = bodies ? std::make_shared<Bodies>(*bodies) : std::make_shared<Bodies>();
  changed->changed.resize(count);
  changed->changed[static_cast<size_t>(s)] = std::move(body);
  return changed;
}

std::vector<std::string> CollisionWorld::bodyNames() const {
  std::vector<std::string> names;
  for (int s = 0; s < static_cast<int>(impl_->statics.size()); ++s) {
    if (s != impl_->sensed_static) names.push_back(impl_->statics[s].object.name);
  }
  return names;
}

bool CollisionWorld::hasBody(const std::string& name) const {
  for (int s = 0; s < static_cast<int>(impl_->statics.size()); ++s) {
    if (s != impl_->sensed_static && impl_->statics[s].object.name == name) return true;
  }
  return false;
}

void CollisionWorld::setSensed(const SensedOccupancy& sensed) {
  bodies_ =
      Impl::withChanged(bodies_, impl_->statics.size(), impl_->sensed_static,
                        std::make_shared<StaticBody>(Impl::sensedStatic(sensed, std::string())));
}

int CollisionWorld::sensedBoxCount() const {
  return static_cast<int>(impl_->bodyAt(bodies_.get(), impl_->sensed_static).object.geoms.size());
}

const std::vector<CollisionWorld::DisabledPair>& CollisionWorld::disabledPairs() const {
  return impl_->disabled;
}

bool CollisionWorld::isDisabled(const std::string& a, const std::string& b) const {
  for (const DisabledPair& p : impl_->disabled) {
    if ((p.a == a && p.b == b) || (p.a == b && p.b == a)) return true;
  }
  return false;
}

const std::vector<std::string>& CollisionWorld::warnings() const { return impl_->warnings; }

// ---- The approximate arm (ProxyArm) ------------------------------------------------------

namespace {

// Slots of a proxy: links 0..last_link (slot == link index), then one per box.
struct ProxyFrame {
  std::vector<Pose> link_poses;
  std::vector<Pose> owners;            // per slot
  std::vector<std::vector<Obb>> obbs;  // per slot, per geom, world frame
  std::vector<char> ignored;           // per static body
};

bool placedCollide(const Object& a, const Pose& pa, const std::vector<Obb>& obbs_a, const Object& b,
                   const Pose& pb, const std::vector<Obb>& obbs_b) {
  const Eigen::Vector3d ca = pa * a.sphere_center;
  if (spheresApart(ca, a.sphere_radius, pb * b.sphere_center, b.sphere_radius)) return false;
  for (size_t j = 0; j < b.geoms.size(); ++j) {
    if (sphereMissesObb(ca, a.sphere_radius, obbs_b[j])) continue;
    for (size_t i = 0; i < a.geoms.size(); ++i) {
      if (geomsCollide(a.geoms[i], pa, obbs_a[i], b.geoms[j], pb, obbs_b[j])) return true;
    }
  }
  return false;
}

void appendCorners(const Pose& owner, const Obb& box, std::vector<Eigen::Vector3d>& out) {
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? box.half.x() : -box.half.x(),
                                 (c & 2) ? box.half.y() : -box.half.y(),
                                 (c & 4) ? box.half.z() : -box.half.z());
    out.push_back(owner * (box.center + box.rotation * corner));
  }
}

// The least overlap of two boxes over the 15 separating axes: how far one must move to leave
// the other (0 when they are apart).
double obbPenetration(const Obb& a, const Obb& b) {
  std::vector<Eigen::Vector3d> axes;
  for (int k = 0; k < 3; ++k) {
    axes.push_back(a.rotation.col(k));
    axes.push_back(b.rotation.col(k));
    for (int l = 0; l < 3; ++l) {
      const Eigen::Vector3d c = a.rotation.col(k).cross(b.rotation.col(l));
      if (c.norm() > 1e-9) axes.push_back(c.normalized());
    }
  }
  const Eigen::Vector3d d = b.center - a.center;
  double least = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& axis : axes) {
    const double ra = (a.rotation.transpose() * axis).cwiseAbs().dot(a.half);
    const double rb = (b.rotation.transpose() * axis).cwiseAbs().dot(b.half);
    least = std::min(least, ra + rb - std::abs(axis.dot(d)));
  }
  return std::max(0.0, least);
}

}  // namespace

struct ProxyArm::Impl {
  const void* world = nullptr;        // the CollisionWorld::Impl that made it
  std::shared_ptr<const void> model;  // keeps that model (the slots point into it) alive
  int last_link = 0;
  std::vector<ProxyBox> boxes;
  std::vector<Object> box_objects;
  std::vector<const Object*> slot_object;
  std::vector<int> slot_link;    // the link whose frame the slot follows
  std::vector<Pose> slot_local;  // pose of the slot's owner frame in that link's frame
  std::vector<std::string> slot_name;
  std::vector<char> env;         // [slot * statics + s]
  std::vector<char> static_out;  // per static body: left out (a part a box stands for)
  std::vector<std::pair<int, int>> self_pairs;  // slots
  Eigen::VectorXd lever;
  int slots() const { return static_cast<int>(slot_object.size()); }
};

ProxyArm::ProxyArm() : impl_(std::make_unique<Impl>()) {}
ProxyArm::~ProxyArm() = default;
int ProxyArm::lastLink() const { return impl_->last_link; }
const std::vector<ProxyBox>& ProxyArm::boxes() const { return impl_->boxes; }
const Eigen::VectorXd& ProxyArm::leverArms() const { return impl_->lever; }
std::vector<std::pair<std::string, std::string>> ProxyArm::selfPairs() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [a, b] : impl_->self_pairs) {
    out.emplace_back(impl_->slot_name[a], impl_->slot_name[b]);
  }
  return out;
}

ProxyArmPtr CollisionWorld::makeProxy(int last_link, const std::vector<ProxyBox>& boxes) const {
  const Impl& w = *impl_;
  const int n_objects = static_cast<int>(w.objects.size());
  const int n_statics = static_cast<int>(w.statics.size());
  const int dof = w.arm->dof();
  HANDEY_THROW_UNLESS(last_link >= 0 && last_link < w.link_count, "", "last_link",
                      "link index out of range [0, " + std::to_string(w.link_count - 1) +
                          "]: " + std::to_string(last_link));
  std::shared_ptr<ProxyArm> proxy(new ProxyArm());
  ProxyArm::Impl& p = *proxy->impl_;
  p.world = &w;
  p.model = impl_;
  p.last_link = last_link;
  p.boxes = boxes;

  // What each box stands for: object indices (links, gripper boxes) and part indices.
  struct Stood {
    std::vector<int> objects, parts;
    bool all = false;  // stands_for empty
  };
  std::vector<Stood> stood(boxes.size());
  p.static_out.assign(static_cast<size_t>(n_statics), 0);
  for (size_t b = 0; b < boxes.size(); ++b) {
    const ProxyBox& box = boxes[b];
    const std::string field = "boxes[" + std::to_string(b) + "]";
    HANDEY_THROW_UNLESS(box.link >= 0 && box.link <= last_link, "", field + ".link",
                        "link index out of range [0, " + std::to_string(last_link) +
                            "]: " + std::to_string(box.link));
    HANDEY_THROW_UNLESS(box.size.allFinite() && (box.size.array() > 0.0).all(), "", field + ".size",
                        "box size must be positive, got " + shortNumber(box.size.x(), 12) + " " +
                            shortNumber(box.size.y(), 12) + " " + shortNumber(box.size.z(), 12));
    HANDEY_THROW_UNLESS(isFinite(box.pose), "", field + ".pose", "pose is not finite");
    stood[b].all = box.stands_for.empty();
    for (const std::string& name : box.stands_for) {
      bool found = false;
      for (int o = 0; o < n_objects && !found; ++o) {
        if (w.objects[o].name == name) stood[b].objects.push_back(o), found = true;
      }
      for (size_t q = 0; q < w.parts.size() && !found; ++q) {
        if (w.parts[q].object.name == name) {
          stood[b].parts.push_back(static_cast<int>(q));
          p.static_out[w.parts[q].static_index] = 1;
          found = true;
        }
      }
      HANDEY_THROW_UNLESS(found, "", field + ".stands_for", "unknown moving object '" + name + "'");
    }
    Object object;
    object.name = box.name;
    object.geoms.push_back(boxGeom(box.size, Pose::Identity()));
    finishObject(object);
    p.box_objects.push_back(std::move(object));
  }
  for (int k = 0; k <= last_link; ++k) {
    p.slot_object.push_back(&w.objects[k]);
    p.slot_link.push_back(k);
    p.slot_local.push_back(Pose::Identity());
    p.slot_name.push_back(w.objects[k].name);
  }
  for (size_t b = 0; b < boxes.size(); ++b) {
    p.slot_object.push_back(&p.box_objects[b]);
    p.slot_link.push_back(boxes[b].link);
    p.slot_local.push_back(boxes[b].pose);
    p.slot_name.push_back(boxes[b].name);
  }
  const int n_slots = p.slots();

  // The full model's self pairs as a table, the held part's partners as a flag per object.
  std::vector<char> self_table(static_cast<size_t>(n_objects * n_objects), 0);
  for (const auto& [a, b] : w.self_pairs)
    self_table[a * n_objects + b] = self_table[b * n_objects + a] = 1;
  std::vector<char> held_partner(static_cast<size_t>(n_objects), 0);
  for (int o : w.held_partners) held_partner[o] = 1;
  auto checkedAgainstObject = [&](const Stood& s, int other) {
    for (int o : s.objects) {
      if (self_table[o * n_objects + other]) return true;
    }
    for (size_t q = 0; q < s.parts.size(); ++q) {
      if (held_partner[other]) return true;
    }
    return false;
  };

  p.env.assign(static_cast<size_t>(n_slots) * static_cast<size_t>(n_statics), 0);
  for (int k = 0; k <= last_link; ++k) {
    for (int s = 0; s < n_statics; ++s) p.env[k * n_statics + s] = w.env_enabled[k * n_statics + s];
  }
  for (size_t b = 0; b < boxes.size(); ++b) {
    const int slot = last_link + 1 + static_cast<int>(b);
    for (int s = 0; s < n_statics; ++s) {
      bool on = stood[b].all || !stood[b].parts.empty();
      for (int o : stood[b].objects) on = on || w.env_enabled[o * n_statics + s];
      p.env[slot * n_statics + s] = on;
    }
  }

  for (const auto& [a, b] : w.self_pairs) {
    if (a <= last_link && b <= last_link) p.self_pairs.emplace_back(a, b);
  }
  for (size_t b = 0; b < boxes.size(); ++b) {
    const int slot = last_link + 1 + static_cast<int>(b);
    const int own = boxes[b].link;
    for (int k = 0; k <= last_link; ++k) {
      if (k == own || w.objects[k].empty()) continue;  // rigidly joined to its own link
      const bool on = stood[b].all ? std::abs(k - own) >= 2 : checkedAgainstObject(stood[b], k);
      if (on) p.self_pairs.emplace_back(slot, k);
    }
    for (size_t c = 0; c < b; ++c) {
      if (boxes[c].link == own) continue;
      bool on = false;
      if (stood[b].all || stood[c].all) {
        on = std::abs(boxes[c].link - own) >= 2;
      } else {
        for (int o : stood[c].objects) on = on || checkedAgainstObject(stood[b], o);
        for (size_t q = 0; q < stood[c].parts.size(); ++q) {
          for (int o : stood[b].objects) on = on || held_partner[o];
        }
      }
      if (on) p.self_pairs.emplace_back(slot, last_link + 1 + static_cast<int>(c));
    }
  }

  // Lever arms as in Impl::leverArms, over links 1..last_link and the boxes.
  const auto& joints = w.arm->joints();
  std::vector<double> own_reach(static_cast<size_t>(last_link) + 2, 0.0);
  std::vector<double> own_axis(static_cast<size_t>(std::max(dof, 1)), 0.0);
  for (int k = 1; k <= last_link; ++k) {
    own_reach[k] = w.own_reach[k];
    own_axis[k - 1] = w.own_axis[k - 1];
  }
  for (const ProxyBox& box : boxes) {
    if (box.link == 0) continue;  // the root never moves
    Obb obb;
    obb.half = 0.5 * box.size;
    std::vector<Eigen::Vector3d> corners;
    appendCorners(box.pose, obb, corners);
    for (const Eigen::Vector3d& c : corners) {
      own_reach[box.link] = std::max(own_reach[box.link], c.norm());
      own_axis[box.link - 1] =
          std::max(own_axis[box.link - 1], distanceToAxis(c, joints[box.link - 1].axis));
    }
  }
  std::vector<double> reach(static_cast<size_t>(last_link) + 2, 0.0);
  for (int k = last_link; k >= 1; --k) {
    reach[k] = own_reach[k];
    if (k < last_link) {
      reach[k] = std::max(reach[k], joints[k].origin.translation().norm() + reach[k + 1]);
    }
  }
  p.lever = Eigen::VectorXd::Zero(dof);
  for (int j = 0; j < last_link; ++j) {
    double value = own_axis[j];
    if (j + 1 < last_link) {
      value = std::max(
          value, distanceToAxis(joints[j + 1].origin.translation(), joints[j].axis) + reach[j + 2]);
    }
    p.lever[j] = value;
  }
  return proxy;
}

CollisionReport CollisionWorld::checkProxy(const Eigen::VectorXd& q, const ProxyArm& proxy,
                                           const CollisionQuery& query) const {
  const Impl& w = *impl_;
  const ProxyArm::Impl& p = *proxy.impl_;
  HANDEY_REQUIRE(p.world == &w, "the proxy was made by another collision world");
  w.checkQ(q, "q");
  thread_local ProxyFrame frame;
  w.resolveIgnored(query.ignore_bodies, frame.ignored);
  // Poses of the slots: links as they are, boxes on their links.
  w.arm->linkPoses(q, frame.link_poses);
  const int n_slots = p.slots();
  frame.owners.resize(static_cast<size_t>(n_slots));
  frame.obbs.resize(static_cast<size_t>(n_slots));
  for (int i = 0; i < n_slots; ++i) {
    frame.owners[i] =
        i <= p.last_link ? frame.link_poses[i] : frame.link_poses[p.slot_link[i]] * p.slot_local[i];
    std::vector<Obb>& obbs = frame.obbs[i];
    obbs.clear();
    for (const Geom& g : p.slot_object[i]->geoms)
      obbs.push_back(transformObb(frame.owners[i], g.obb));
  }
  const int n_statics = static_cast<int>(w.statics.size());
  auto usable = [&](int s) { return !frame.ignored[s] && !p.static_out[s]; };
  auto collides = [&](int a, int b) {
    return placedCollide(*p.slot_object[a], frame.owners[a], frame.obbs[a], *p.slot_object[b],
                         frame.owners[b], frame.obbs[b]);
  };
  auto collidesStatic = [&](int a, int s) {
    const StaticBody& body = w.bodyAt(bodies_.get(), s);
    if (!body.grid) {
      return placedCollide(*p.slot_object[a], frame.owners[a], frame.obbs[a], body.object,
                           body.pose, body.world_obbs);
    }
    const Object& oa = *p.slot_object[a];
    const Eigen::Vector3d ca = frame.owners[a] * oa.sphere_center;
    return forGeomsNear(body, ca, oa.sphere_radius, [&](size_t j) {
      if (sphereMissesObb(ca, oa.sphere_radius, body.world_obbs[j])) return false;
      for (size_t i = 0; i < oa.geoms.size(); ++i) {
        if (geomsCollide(oa.geoms[i], frame.owners[a], frame.obbs[a][i], body.object.geoms[j],
                         body.pose, body.world_obbs[j])) {
          return true;
        }
      }
      return false;
    });
  };

  CollisionReport report;
  auto hit = [&](const std::string& a, const std::string& b) {
    report.collision = true;
    report.pairs.emplace_back(a, b);
    return !query.all_pairs;
  };
  bool done = false;
  if (query.environment) {
    // The boxes first: they stand for the hand and the held part, where contact usually is.
    for (int a = n_slots - 1; a >= 0 && !done; --a) {
      if (p.slot_object[a]->empty()) continue;
      for (int s = 0; s < n_statics && !done; ++s) {
        if (!p.env[a * n_statics + s] || !usable(s)) continue;
        if (collidesStatic(a, s)) done = hit(p.slot_name[a], w.statics[s].object.name);
      }
    }
  }
  if (query.self) {
    for (size_t i = 0; i < p.self_pairs.size() && !done; ++i) {
      const auto [a, b] = p.self_pairs[i];
      if (collides(a, b)) done = hit(p.slot_name[a], p.slot_name[b]);
    }
  }
  if (!query.want_clearance) return report;
  if (report.collision) {
    report.clearance = 0.0;
    report.closest_pair = report.pairs.front();
    return report;
  }
  // Clearance: pairs by increasing lower bound (bounding spheres, then boxes), exact distances
  // until the bound exceeds the best distance found.
  struct Candidate {
    double bound;
    int a, other;
    bool is_static;
    int gi, gj;
  };
  std::vector<Candidate> candidates;
  const double limit = query.clearance_limit;
  auto consider = [&](int a, int other, bool is_static) {
    const Object& oa = *p.slot_object[a];
    const Object& ob = is_static ? w.bodyAt(bodies_.get(), other).object : *p.slot_object[other];
    if (oa.empty() || ob.empty()) return;
    const Pose& pb = is_static ? w.bodyAt(bodies_.get(), other).pose : frame.owners[other];
    const double sphere_gap = (frame.owners[a] * oa.sphere_center - pb * ob.sphere_center).norm() -
                              oa.sphere_radius - ob.sphere_radius;
    if (sphere_gap >= limit) return;
    const auto pairWith = [&](size_t j) {
      for (size_t i = 0; i < oa.geoms.size(); ++i) {
        const Obb& obb_b =
            is_static ? w.bodyAt(bodies_.get(), other).world_obbs[j] : frame.obbs[other][j];
        const double bound = std::max({0.0, sphere_gap, obbGap(frame.obbs[a][i], obb_b)});
        if (bound < limit) {
          candidates.push_back(
              {bound, a, other, is_static, static_cast<int>(i), static_cast<int>(j)});
        }
      }
      return false;
    };
    if (is_static) {
      forGeomsNear(w.bodyAt(bodies_.get(), other), frame.owners[a] * oa.sphere_center,
                   oa.sphere_radius + limit, pairWith);
    } else {
      for (size_t j = 0; j < ob.geoms.size(); ++j) pairWith(j);
    }
  };
  if (query.environment) {
    for (int a = 0; a < n_slots; ++a) {
      for (int s = 0; s < n_statics; ++s) {
        if (p.env[a * n_statics + s] && usable(s)) consider(a, s, true);
      }
    }
  }
  if (query.self) {
    for (const auto& [a, b] : p.self_pairs) consider(a, b, false);
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& x, const Candidate& y) { return x.bound < y.bound; });
  double best = limit;
  for (const Candidate& c : candidates) {
    if (c.bound >= best) break;
    const Object& oa = *p.slot_object[c.a];
    const Object& ob =
        c.is_static ? w.bodyAt(bodies_.get(), c.other).object : *p.slot_object[c.other];
    const Pose& pb = c.is_static ? w.bodyAt(bodies_.get(), c.other).pose : frame.owners[c.other];
    const double d = geomsDistance(oa.geoms[c.gi], frame.owners[c.a], ob.geoms[c.gj], pb);
    if (d < best) {
      best = d;
      report.closest_pair = {p.slot_name[c.a],
                             c.is_static ? w.statics[c.other].object.name : p.slot_name[c.other]};
    }
  }
  report.clearance = best;
  return report;
}

CollisionReport CollisionWorld::checkProxy(const Eigen::VectorXd& q, int last_link,
                                           const std::vector<ProxyBox>& boxes,
                                           const CollisionQuery& query) const {
  return checkProxy(q, *makeProxy(last_link, boxes), query);
}

SegmentReport CollisionWorld::checkProxySegment(const Eigen::VectorXd& q_a,
                                                const Eigen::VectorXd& q_b, const ProxyArm& proxy,
                                                const SegmentQuery& query) const {
  const Impl& w = *impl_;
  HANDEY_REQUIRE(proxy.impl_->world == &w, "the proxy was made by another collision world");
  w.checkQ(q_a, "q_a");
  w.checkQ(q_b, "q_b");
  HANDEY_THROW_UNLESS(std::isfinite(query.resolution) && query.resolution > 0.0, "", "resolution",
                      "must be positive, got " + shortNumber(query.resolution, 12));
  SegmentReport out;
  const Eigen::VectorXd dq = q_b - q_a;
  out.displacement_bound = proxy.impl_->lever.dot(dq.cwiseAbs());
  const int steps = segmentSteps(out.displacement_bound, query.resolution);
  out.steps = steps;
  CollisionQuery point;
  point.self = query.self;
  point.environment = query.environment;
  point.ignore_bodies = query.ignore_bodies;
  thread_local Eigen::VectorXd q;
  CollisionReport hit_report;
  const int hit = sampleSegment(steps, query, out, hit_report, [&](int k, CollisionReport& r) {
    q = q_a + (static_cast<double>(k) / steps) * dq;
    r = checkProxy(q, proxy, point);
    return r.collision;
  });
  if (hit >= 0) {
    out.collision = true;
    out.t = static_cast<double>(hit) / steps;
    out.q = q_a + out.t * dq;
    out.report = std::move(hit_report);
  }
  return out;
}

std::vector<std::string> CollisionWorld::distalObjects(int link,
                                                       const std::optional<HeldPart>& held) const {
  const Impl& w = *impl_;
  HANDEY_THROW_UNLESS(link >= 0 && link < w.link_count, "", "link",
                      "link index out of range: " + std::to_string(link));
  int part_index = -1;
  w.resolveHeld(held, part_index);
  std::vector<std::string> names;
  for (int o = link + 1; o < static_cast<int>(w.objects.size()); ++o) {
    if (!w.objects[o].empty()) names.push_back(w.objects[o].name);
  }
  if (part_index >= 0) names.push_back(w.parts[part_index].object.name);
  return names;
}

void CollisionWorld::distalCorners(const Eigen::VectorXd& q, int link, double opening,
                                   const std::optional<HeldPart>& held,
                                   std::vector<Eigen::Vector3d>& out) const {
  const Impl& w = *impl_;
  w.checkQ(q, "q");
  HANDEY_THROW_UNLESS(link >= 0 && link < w.link_count, "", "link",
                      "link index out of range: " + std::to_string(link));
  int part_index = -1;
  w.resolveHeld(held, part_index);
  const double width = w.gripper.clampOpening(opening);
  thread_local std::vector<Pose> poses;
  w.arm->linkPoses(q, poses);
  const Pose to_link = poses[link].inverse();
  for (int k = link + 1; k < w.link_count; ++k) {
    const Pose rel = to_link * poses[k];
    for (const Geom& g : w.objects[k].geoms) appendCorners(rel, g.obb, out);
  }
  const Pose tool = to_link * poses.back() * w.arm->toolOffset();
  const Pose mount = tool * w.gripper.mountPose();
  for (int b = 0; b < 4; ++b) {
    const Object& box = w.objects[w.gripper_first + b];
    if (box.empty()) continue;
    const Pose owner = mount * w.gripper.boxPose(b, width);
    for (const Geom& g : box.geoms) appendCorners(owner, g.obb, out);
  }
  if (part_index >= 0) {
    const Pose owner = tool * held->in_tool;
    for (const Geom& g : w.parts[part_index].object.geoms) appendCorners(owner, g.obb, out);
  }
}

SegmentReport CollisionWorld::checkDistalSelfSegment(const Eigen::VectorXd& q_a,
                                                     const Eigen::VectorXd& q_b, int link,
                                                     double opening,
                                                     const std::optional<HeldPart>& held,
                                                     const SegmentQuery& query) const {
  const Impl& w = *impl_;
  w.checkQ(q_a, "q_a");
  w.checkQ(q_b, "q_b");
  HANDEY_THROW_UNLESS(link >= 0 && link < w.link_count, "", "link",
                      "link index out of range: " + std::to_string(link));
  HANDEY_THROW_UNLESS(std::isfinite(query.resolution) && query.resolution > 0.0, "", "resolution",
                      "must be positive, got " + shortNumber(query.resolution, 12));
  int part_index = -1;
  w.resolveHeld(held, part_index);
  const Pose in_tool = held ? held->in_tool : Pose::Identity();
  w.gripper.clampOpening(opening);
  // Objects whose pose relative to `link` depends only on the joints beyond it.
  auto distal = [&](int o) { return o >= w.link_count || o >= link; };
  std::vector<std::pair<int, int>> pairs;
  for (const auto& [a, b] : w.self_pairs) {
    if (distal(a) && distal(b)) pairs.emplace_back(a, b);
  }
  const int held_object = static_cast<int>(w.objects.size());
  if (part_index >= 0 && query.self) {
    for (int o : w.held_partners) {
      if (distal(o)) pairs.emplace_back(held_object, o);
    }
  }
  if (!query.self) pairs.clear();

  SegmentReport out;
  const Eigen::VectorXd dq = q_b - q_a;
  out.displacement_bound = w.leverArms(part_index, in_tool).dot(dq.cwiseAbs());
  const int steps = segmentSteps(out.displacement_bound, query.resolution);
  out.steps = steps;
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  CollisionReport hit_report;
  const int hit = sampleSegment(steps, query, out, hit_report, [&](int k, CollisionReport& r) {
    const Eigen::VectorXd q = q_a + (static_cast<double>(k) / steps) * dq;
    w.place(q, opening, part_index, in_tool, frame);
    for (const auto& [a, b] : pairs) {
      if (w.objectPairCollides(frame, a, b)) {
        r.collision = true;
        r.pairs.emplace_back(w.objectAt(frame, a).name, w.objectAt(frame, b).name);
        return true;
      }
    }
    return false;
  });
  if (hit >= 0) {
    out.collision = true;
    out.t = static_cast<double>(hit) / steps;
    out.q = q_a + out.t * dq;
    out.report = std::move(hit_report);
  }
  return out;
}

CollisionWorld makeCollisionWorld(const Scene& scene, const CollisionWorldOptions& options) {
  return {loadSceneArm(scene), Gripper(scene.gripper), scene, options};
}

std::optional<SensedContact> CollisionWorld::sensedContact(
    const Eigen::VectorXd& q, double opening, const std::optional<HeldPart>& held) const {
  const Impl& w = *impl_;
  w.checkQ(q, "q");
  thread_local Impl::Frame frame;
  frame.bodies = bodies_.get();
  int part_index = -1;
  w.resolveHeld(held, part_index);
  w.place(q, opening, part_index, held ? held->in_tool : Pose::Identity(), frame);
  const StaticBody& body = w.bodyAt(bodies_.get(), w.sensed_static);
  const int n_objects = static_cast<int>(w.objects.size());
  std::optional<SensedContact> deepest;
  for (int o = 0; o <= n_objects; ++o) {
    if (o == n_objects && !frame.held) continue;
    if (o < n_objects && !w.env_enabled[o * static_cast<int>(w.statics.size()) + w.sensed_static])
      continue;
    const Object& a = w.objectAt(frame, o);
    const Pose& pa = frame.owners[o];
    const Eigen::Vector3d ca = pa * a.sphere_center;
    forGeomsNear(body, ca, a.sphere_radius, [&](size_t j) {
      if (sphereMissesObb(ca, a.sphere_radius, body.world_obbs[j])) return false;
      for (size_t i = 0; i < a.geoms.size(); ++i) {
        const Geom& g = a.geoms[i];
        if (!geomsCollide(g, pa, frame.obbs[o][i], body.object.geoms[j], body.pose,
                          body.world_obbs[j])) {
          continue;
        }
        const Obb& box = body.world_obbs[j];
        double depth = 0.0;
        if (!g.hull) {
          // A box (the gripper's, or a box body held): the exact penetration depth, the least
          // overlap over the separating axes.
          depth = obbPenetration(frame.obbs[o][i], box);
        } else {
          // A mesh: how deep its hull's deepest vertex lies in the box, or the box's deepest
          // corner in its hull.
          for (const Eigen::Vector3d& v : g.hull->vertices) {
            const Eigen::Vector3d local =
                box.rotation.transpose() * (pa * (g.local * v) - box.center);
            depth = std::max(depth, (box.half - local.cwiseAbs()).minCoeff());
          }
          std::vector<Eigen::Vector3d> corners;
          appendCorners(Pose::Identity(), box, corners);
          const Pose to_shape = (pa * g.local).inverse();
          for (const Eigen::Vector3d& c : corners) {
            const Eigen::Vector3d x = to_shape * c;
            double inside = std::numeric_limits<double>::infinity();
            for (const Eigen::Vector4d& plane : g.hull->planes) {
              inside = std::min(inside, plane[3] - plane.head<3>().dot(x));
            }
            depth = std::max(depth, inside);
          }
        }
        if (!deepest || depth > deepest->depth) {
          deepest = SensedContact{a.name, static_cast<int>(j), depth};
        }
      }
      return false;
    });
  }
  return deepest;
}

}  // namespace handey
