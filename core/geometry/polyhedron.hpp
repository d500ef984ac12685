#pragma once
// Polyhedral models of parts, obstacles and links: a welded triangle mesh plus its planar
// faces (maximal sets of edge-connected coplanar triangles) and the edges between faces.
//
// Numbering is deterministic: triangles keep the order of the mesh file (minus the ones
// welding collapsed), faces are numbered in the order of their lowest-numbered triangle, and
// edges are numbered by (lower face, higher face, lowest mesh-vertex index on the edge) in
// ascending order. The same file therefore always gives the same face and edge indices.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/common/pose.hpp"

namespace handey {

/// Coplanarity. A face grows from its largest triangle across shared mesh edges; a triangle
/// joins it when all three of its vertices lie within kCoplanarDistanceRel x (bounding-box
/// diagonal) of the face's current plane (area-weighted normal through the area centroid)
/// and its normal is within kCoplanarAngle of the face normal. The angle test is waived for
/// triangles thinner than (distance tolerance / kCoplanarAngle): their normals, computed from
/// rounded coordinates, are unreliable, and their tilt moves no vertex out of the distance
/// tolerance. A triangle never joins a face whose normal points the other way.
constexpr double kCoplanarAngle = 1e-3;        // radians (about 0.057 degrees)
constexpr double kCoplanarDistanceRel = 1e-6;  // times the model's bounding-box diagonal
/// Vertices closer than this (times the bounding-box diagonal) are welded into one.
constexpr double kWeldDistanceRel = 1e-7;

/// A closed loop of a face outline, in the model's frame.
using Loop = std::vector<Eigen::Vector3d>;

/// A planar face of the polyhedron.
struct Face {
  int index = -1;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();    ///< outward unit normal
  double offset = 0.0;                                 ///< plane: normal . x = offset
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< area centroid
  double area = 0.0;
  std::vector<int> triangles;  ///< indices into Polyhedron::triangles()
  /// outline[0] is the outer boundary, counter-clockwise seen from outside (right-hand rule
  /// about the normal); the others are holes, clockwise, ordered by their lowest mesh-vertex
  /// index. Vertices on a straight stretch of the boundary are left out, and every loop starts
  /// at its lowest-numbered mesh vertex.
  std::vector<Loop> outline;
};

/// A boundary between two planar faces (a maximal straight run of shared mesh edges). It runs
/// from p0 to p1 in the direction face_a's outline traverses it, so face_a lies to its left
/// seen from outside face_a.
struct Edge {
  int index = -1;
  int face_a = -1;  ///< lower face index
  int face_b = -1;  ///< higher face index
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  /// Interior angle of the solid at the edge, in (0, 2 pi): pi/2 for a cube edge.
  double dihedral = 0.0;
  bool convex = false;  ///< dihedral < pi
  double length() const { return (p1 - p0).norm(); }
};

/// An immutable polyhedral model. Cheap to share through std::shared_ptr<const Polyhedron>.
class Polyhedron {
 public:
  Polyhedron() = default;

  /// Builds from raw triangles, welding coincident vertices and dropping the triangles welding
  /// collapses (zero-area triangles with three distinct vertices are kept so that a closed
  /// mesh stays closed). Unused vertices are dropped; the others keep their order. A closed
  /// mesh that is inside out is turned outside in. `source` names the origin in error
  /// messages (a file path or a shape). Throws InputError for an out-of-range index or a
  /// non-finite vertex.
  static Polyhedron fromTriangles(const std::vector<Eigen::Vector3d>& vertices,
                                  const std::vector<Eigen::Vector3i>& triangles,
                                  const std::string& source = "");

  /// Loads any mesh assimp reads (STL, OBJ, PLY, DAE, ...), scaled. All meshes of the file are
  /// merged with their node transforms (COLLADA unit sizes apply; its up axis is ignored, as
  /// URDF meshes expect). Throws InputError naming the file when it is missing, empty,
  /// unreadable, has no triangles, or the scale is zero or not finite.
  static Polyhedron loadMesh(const std::string& path, double scale = 1.0);
  static Polyhedron loadMesh(const std::string& path, const Eigen::Vector3d& scale);

  /// Axis-aligned box of the given full size, centred on the origin.
  static Polyhedron box(const Eigen::Vector3d& size);
  /// Prism: a simple polygon in the xy-plane (counter-clockwise; a clockwise one is reversed)
  /// extruded along +z from z = 0 to z = height. The caps are ear-clipped, so the polygon may
  /// be non-convex. Throws InputError for fewer than 3 points, a self-intersecting or
  /// zero-area polygon, or a height that is not positive.
  static Polyhedron extrudedPolygon(const std::vector<Eigen::Vector2d>& polygon, double height);
  /// Cylinder about z, centred on the origin, approximated by a prism with `sides` sides.
  static Polyhedron cylinder(double radius, double length, int sides = 24);
  /// Sphere approximated by a subdivided icosahedron.
  static Polyhedron sphere(double radius, int subdivisions = 2);

  const std::string& source() const { return source_; }
  const std::vector<Eigen::Vector3d>& vertices() const { return vertices_; }
  const std::vector<Eigen::Vector3i>& triangles() const { return triangles_; }
  const std::vector<Face>& faces() const { return faces_; }
  const std::vector<Edge>& edges() const { return edges_; }
  /// Face index of each triangle.
  const std::vector<int>& triangleFace() const { return triangle_face_; }

  /// Every mesh edge is shared by exactly two triangles with opposite orientations.
  bool isClosed() const { return closed_; }
  /// Enclosed volume (signed-tetrahedra sum; meaningful when closed).
  double volume() const { return volume_; }
  /// Centre of mass of the solid at uniform density (meaningful when closed).
  const Eigen::Vector3d& centerOfMass() const { return center_of_mass_; }
  double surfaceArea() const { return surface_area_; }
  const Eigen::AlignedBox3d& bounds() const { return bounds_; }

  /// Convex hull of the vertices (qhull), as a closed polyhedron with its own faces.
  Polyhedron convexHull() const;
  /// A copy with every vertex moved by `pose` (faces and edges recomputed).
  Polyhedron transformed(const Pose& pose) const;

  /// Generalised winding number of the surface about `point`: 1 inside a closed outward mesh,
  /// 0 outside, fractional near open boundaries. Linear in the number of triangles.
  double windingNumber(const Eigen::Vector3d& point) const;
  /// The point is inside the solid (|winding number| > 1/2); meaningful when closed.
  bool contains(const Eigen::Vector3d& point) const;
  /// Mesh edges used by one triangle only, and edges used by more than two triangles or by two
  /// with the same orientation.
  int boundaryEdgeCount() const { return boundary_edge_count_; }
  int nonManifoldEdgeCount() const { return non_manifold_edge_count_; }
  /// Two triangles that share no vertex and cross or overlap (more than touch): the first
  /// such pair found, or nothing. A mesh that intersects itself (two overlapping shells in one
  /// file, a fold) encloses no well-defined solid: its volume and centre of mass count the
  /// overlap twice. Computed on demand (a grid of the triangles' boxes; about linear).
  std::optional<std::pair<int, int>> selfIntersection() const;
  /// Throws InputError(source(), "triangles", ...) naming the pair when selfIntersection()
  /// finds one (for the meshes whose volume and mass are used: parts, the faces command).
  void requireNoSelfIntersection(const std::string& what) const;

  /// Throws InputError naming `source()` unless the mesh is closed (needed for faces,
  /// volumes and grasps).
  void requireClosed(const std::string& what) const;

 private:
  void build();  // faces, edges, mass properties from vertices_ and triangles_
  void computeAdjacency();
  void computeMassProperties();
  void extractFaces(double distance_tolerance);
  void extractEdges(double distance_tolerance);
  std::vector<Loop> traceOutline(const Face& face, double distance_tolerance) const;

  std::string source_;
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  std::vector<Face> faces_;
  std::vector<Edge> edges_;
  std::vector<int> triangle_face_;
  bool closed_ = false;
  double volume_ = 0.0;
  double surface_area_ = 0.0;
  Eigen::Vector3d center_of_mass_ = Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d bounds_;
  std::vector<int> twin_;  // opposite half-edge (3 * triangle + corner), -1 where none
  int boundary_edge_count_ = 0;
  int non_manifold_edge_count_ = 0;
};

using PolyhedronPtr = std::shared_ptr<const Polyhedron>;

/// The point of triangle (a, b, c) closest to p (the Voronoi-region walk of Ericson's Real-Time
/// Collision Detection, 5.1.5).
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace handey
