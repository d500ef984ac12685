// Whether two placed shapes meet, and how far apart they are: their bounding spheres and boxes
// first, then the convex pre-test (the enclosing hulls, or the convex shapes themselves, through
// libccd's MPR), the pieces of cut meshes culled the same way down to the exact FCL test of two
// leaves, and for a closed mesh whether the other shape lies wholly inside it.

#include <ccd/ccd.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <vector>

#include "core/collision/collision_world_internal.hpp"

namespace handey::detail {
namespace {

bool outsideHull(const Geom& g, const Eigen::Vector3d& p_shape) {
  if (!g.hull) return false;
  for (const Eigen::Vector4d& plane : g.hull->planes) {
    if (plane.head<3>().dot(p_shape) > plane[3]) return true;
  }
  return false;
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

}  // namespace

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

}  // namespace handey::detail
