#pragma once
// The collision world's model as the files of the collision module share it (internal: only
// core/collision/*.cpp include it): the shapes of the moving objects and bodies with the bounds
// of the broad phase, the model itself (CollisionWorld::Impl), and the helpers that more than
// one file calls. collision_shapes.cpp makes the shapes, convex_pretest.cpp tests two placed
// shapes, collision_world.cpp builds the world and keeps a handle's state, collision_queries.cpp
// answers one configuration, segment_check.cpp bounds displacements and samples segments,
// collision_pieces.cpp checks pieces of a caller's making (collision_pieces.hpp).

#include <fcl/geometry/collision_geometry.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/collision/fcl_internal.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/obb.hpp"
#include "core/geometry/polyhedron.hpp"

namespace handey::detail {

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

// A part that can be held: its geometry in the part frame and where its body sits among the
// static bodies (left out of the environment while held).
struct PartModel {
  Object object;
  int static_index = -1;
};

// ---- Making shapes (collision_shapes.cpp) -------------------------------------------------

/// The grid of a body's geoms (their world boxes `obbs`) when they are many, as the sensed
/// occupancy's are; null for a few, which are all visited.
std::shared_ptr<const GeomGrid> makeGeomGrid(const std::vector<Obb>& obbs);
/// Sets the object's bounding sphere from its geoms' (once its geoms are in).
void finishObject(Object& object);
/// A box of full size `size` placed at `local` in its owner frame.
Geom boxGeom(const Eigen::Vector3d& size, const Pose& local);
// Geometry of a polyhedron placed at `local` in its owner frame: an FCL box when it is one,
// a convex shape when convex (or when hulls are asked for), a BVH of OBBRSS otherwise (with
// its enclosing hull for the pre-test when `hull_pretest`).
Geom polyGeom(const PolyhedronPtr& poly, const Pose& local, bool use_hull, bool hull_pretest);
/// Appends the eight corners of `box` (in its owner frame), placed by `owner`.
void appendCorners(const Pose& owner, const Obb& box, std::vector<Eigen::Vector3d>& out);

// ---- Cheap bounds, inline: every check calls them many times, from several files -------

inline bool spheresApart(const Eigen::Vector3d& ca, double ra, const Eigen::Vector3d& cb,
                         double rb) {
  return (ca - cb).squaredNorm() > (ra + rb) * (ra + rb);
}

// True when the sphere misses the box (a cheaper rejection than the separating-axis test, and
// a tight one for big flat bodies such as a table, whose bounding sphere is useless).
inline bool sphereMissesObb(const Eigen::Vector3d& center, double radius, const Obb& box) {
  const Eigen::Vector3d local = box.rotation.transpose() * (center - box.center);
  const Eigen::Vector3d outside = (local.cwiseAbs() - box.half).cwiseMax(0.0);
  return outside.squaredNorm() > radius * radius;
}

inline double distanceToAxis(const Eigen::Vector3d& p, const Eigen::Vector3d& axis) {
  return (p - p.dot(axis) * axis).norm();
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

// ---- Two placed shapes (convex_pretest.cpp) ----------------------------------------------

/// Whether two geoms meet, placed by their owners' poses (obb_a, obb_b: their world boxes):
/// culled by the bounding spheres and boxes, then by the convex pre-test of their hulls, then
/// the exact test (piece by piece for a cut mesh), and for a closed mesh whether the other lies
/// wholly inside it.
bool geomsCollide(const Geom& a, const Pose& owner_a, const Obb& obb_a, const Geom& b,
                  const Pose& owner_b, const Obb& obb_b);
/// The exact distance between two placed geoms, 0 when they meet.
double geomsDistance(const Geom& a, const Pose& owner_a, const Geom& b, const Pose& owner_b);

// ---- Segments (segment_check.cpp, collision_pieces.cpp) ----------------------------------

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

inline int segmentSteps(double bound, double resolution) {
  // A bound beyond a million steps means a nonsensical segment; cap so the call returns.
  return static_cast<int>(std::clamp(std::ceil(bound / resolution), 1.0, 1e6));
}

// The straight joint-space segment q_a -> q_b, `bound` being how far any point moves along it:
// sampled at query.resolution of that motion in sampleSegment's order, test(q, report) true
// on a collision; the report of the first one, where it is, or none.
template <class Test>
SegmentReport sampleStraight(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b, double bound,
                             const SegmentQuery& query, Test&& test) {
  SegmentReport out;
  const Eigen::VectorXd dq = q_b - q_a;
  out.displacement_bound = bound;
  const int steps = segmentSteps(bound, query.resolution);
  out.steps = steps;
  thread_local Eigen::VectorXd q;
  CollisionReport hit_report;
  const int hit = sampleSegment(steps, query, out, hit_report, [&](int k, CollisionReport& r) {
    q = q_a + (static_cast<double>(k) / steps) * dq;
    return test(static_cast<const Eigen::VectorXd&>(q), r);
  });
  if (hit >= 0) {
    out.collision = true;
    out.t = static_cast<double>(hit) / steps;
    out.q = q_a + out.t * dq;
    out.report = std::move(hit_report);
  }
  return out;
}

}  // namespace handey::detail

namespace handey {

struct CollisionWorld::Impl {
  ArmModelPtr arm;
  Gripper gripper;
  CollisionWorldOptions options;

  // Moving objects: the links (index = link index), then the four gripper boxes. A gripper
  // box's owner frame is the box itself (its pose changes with the opening).
  std::vector<detail::Object> objects;
  int link_count = 0;
  int gripper_first = 0;  // index of the first gripper box in objects
  std::vector<detail::StaticBody> statics;
  std::vector<detail::PartModel> parts;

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
  static detail::StaticBody sensedStatic(const SensedOccupancy& sensed, const std::string& source);
  int sensed_static = -1;  // index in statics of the sensed occupancy
  void buildPairs();
  void buildLeverArms();
  void disable(const std::string& a, const std::string& b, const std::string& reason) {
    disabled.push_back({a, b, reason});
  }

  // The body at index s as the handle's state has it: moved or re-sensed, or as built.
  const detail::StaticBody& bodyAt(const CollisionWorld::Bodies* bodies, int s) const;
  static std::shared_ptr<const CollisionWorld::Bodies> withChanged(
      const std::shared_ptr<const CollisionWorld::Bodies>& bodies, size_t count, int s,
      std::shared_ptr<const detail::StaticBody> body);

  // Per-query scratch kept per thread so that checks do not allocate.
  struct Frame {
    const CollisionWorld::Bodies* bodies = nullptr;  // the querying handle's state
    std::vector<Pose> link_poses;
    std::vector<Pose> owners;            // per object (+ held at the end)
    std::vector<std::vector<Obb>> obbs;  // per object, per geom, world frame
    std::vector<char> ignored;           // per static body
    const detail::Object* held = nullptr;
    int held_static = -1;
  };

  void resolveHeld(const std::optional<HeldPart>& held, int& part_index) const;
  void resolveIgnored(const std::vector<std::string>& names, std::vector<char>& ignored) const;
  void place(const Eigen::VectorXd& q, double opening, int part_index, const Pose& in_tool,
             Frame& frame) const;
  bool checkPlaced(const Frame& frame, bool self, bool environment, bool all_pairs,
                   CollisionReport& report) const;
  void clearance(const Frame& frame, const CollisionQuery& query, CollisionReport& report) const;
  const detail::Object& objectAt(const Frame& frame, int o) const {
    return o < static_cast<int>(objects.size()) ? objects[o] : *frame.held;
  }
  bool objectPairCollides(const Frame& frame, int o1, int o2) const;
  bool objectStaticCollides(const Frame& frame, int o, int s) const;
  Eigen::VectorXd leverArms(int part_index, const Pose& in_tool) const;
  void checkQ(const Eigen::VectorXd& q, const std::string& field) const;
};

}  // namespace handey
