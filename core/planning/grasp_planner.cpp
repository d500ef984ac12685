#include "core/planning/grasp_planner.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>

#include "core/collision/mesh_collision.hpp"
#include "core/common/contract.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/geometry/obb.hpp"
#include "core/geometry/polygon.hpp"
#include "core/robot/gripper.hpp"

namespace handey {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Faces whose normals are this close to opposite count as parallel: face normals come from
// grouping triangles within kCoplanarAngle, so a few times that covers rounded mesh files.
constexpr double kParallelAngle = 3.0 * kCoplanarAngle;
// The fingers are shrunk by this much on their inner side so that pads resting on the faces
// do not count as collisions (metres).
constexpr double kPadClearance = 0.0005;
// Samples per coarse window of the grasping range: a window is decided at once when an
// inflated gripper is free at its centre or a shrunk one collides there, else split.
constexpr int kWindow = 9;
constexpr int kBoxCount = 4;

using Vec2 = Eigen::Vector2d;

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Orientation of c relative to the line a->b: +1 left, -1 right, 0 on it.
int orientation(const Vec2& a, const Vec2& b, const Vec2& c) {
  const double value = cross2(b - a, c - a);
  if (value > 0.0) return 1;
  if (value < 0.0) return -1;
  return 0;
}

bool onSegment(const Vec2& a, const Vec2& b, const Vec2& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

// Closed segments [a, b] and [c, d] share a point (touching counts).
bool segmentsIntersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const int o1 = orientation(a, b, c), o2 = orientation(a, b, d);
  const int o3 = orientation(c, d, a), o4 = orientation(c, d, b);
  if (o1 != o2 && o3 != o4) return true;
  if (o1 == 0 && onSegment(a, b, c)) return true;
  if (o2 == 0 && onSegment(a, b, d)) return true;
  if (o3 == 0 && onSegment(c, d, a)) return true;
  if (o4 == 0 && onSegment(c, d, b)) return true;
  return false;
}

// Point inside (or on) a convex counter-clockwise quadrilateral.
bool inConvexQuad(const std::array<Vec2, 4>& quad, const Vec2& p) {
  for (int i = 0; i < 4; ++i) {
    if (orientation(quad[static_cast<size_t>(i)], quad[static_cast<size_t>((i + 1) % 4)], p) < 0) {
      return false;
    }
  }
  return true;
}

// A face outline in 2-D coordinates of its plane.
struct FacePlane {
  Eigen::Vector3d u, v;      // in-plane axes
  std::vector<Loop2> loops;  // outline[0] first, then the holes
  double beyond = 0.0;       // how far the part's vertices reach outside this face's plane
};

// The quad lies within the polygon: no boundary segment touches it and its centre is inside
// (so the whole quad is on one side of the boundary, the inner one). Exact on the given
// coordinates; the caller shrinks the quad by the model tolerance.
bool quadInPolygon(const std::vector<Loop2>& loops, const std::array<Vec2, 4>& quad) {
  for (const auto& loop : loops) {
    const size_t n = loop.size();
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      if (inConvexQuad(quad, loop[i])) return false;
      for (int k = 0; k < 4; ++k) {
        if (segmentsIntersect(loop[j], loop[i], quad[static_cast<size_t>(k)],
                              quad[static_cast<size_t>((k + 1) % 4)])) {
          return false;
        }
      }
    }
  }
  const Vec2 centre = 0.25 * (quad[0] + quad[1] + quad[2] + quad[3]);
  return pointInPolygon(loops, centre);
}

std::vector<FacePlane> facePlanes(const Polyhedron& part) {
  std::vector<FacePlane> planes;
  planes.reserve(part.faces().size());
  for (const Face& face : part.faces()) {
    FacePlane plane;
    const Eigen::Vector3d& n = face.normal;
    plane.u = n.unitOrthogonal();
    plane.v = n.cross(plane.u);
    for (const Loop& loop : face.outline) {
      std::vector<Vec2> flat;
      flat.reserve(loop.size());
      for (const Eigen::Vector3d& p : loop) flat.emplace_back(plane.u.dot(p), plane.v.dot(p));
      plane.loops.push_back(std::move(flat));
    }
    double beyond = -std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : part.vertices())
      beyond = std::max(beyond, n.dot(p) - face.offset);
    plane.beyond = beyond;
    planes.push_back(std::move(plane));
  }
  return planes;
}

// A body the gripper is tested against, with a box around it for a cheap first test.
struct GraspBody {
  std::string name;
  std::unique_ptr<CollisionMesh> mesh;
  Pose pose;
  Obb box;  // in the world
  bool is_part = false;
};

Obb worldObb(const Polyhedron& shape, const Pose& pose) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(shape.vertices().size());
  for (const Eigen::Vector3d& p : shape.vertices()) points.push_back(pose * p);
  return fitObb(points);
}

// One gripper box at the grasp's opening.
struct GripperPiece {
  Pose pose_in_g;  // centre of the box in G
  Eigen::Vector3d size;
  std::unique_ptr<CollisionMesh> exact;
};

// The boxes grown and shrunk for one window size (null where shrinking leaves nothing).
struct MarginSet {
  std::array<std::unique_ptr<CollisionMesh>, 4> inflated, shrunk;
  std::array<Eigen::Vector3d, 4> inflated_size, shrunk_size;
};

enum class Level { Exact, Inflated, Shrunk };

class RangeSampler {
 public:
  RangeSampler(const GraspRequest& request, const Gripper& gripper, std::vector<GraspBody>* bodies)
      : request_(request), gripper_(gripper), bodies_(*bodies) {
    count_ = std::max(1, static_cast<int>(std::ceil(2.0 * kPi / request.range_step - 1e-9)));
    clearance_ = std::min(kPadClearance, 0.5 * gripper.spec().finger.y());
  }

  int count() const { return count_; }
  double thetaAt(int k) const { return -kPi + k * request_.range_step; }

  // Free samples of the grasp's range; `hits` (if given) counts, per body, the samples it
  // blocks (every body is then tested at every blocked sample).
  std::vector<char> sample(const Grasp& grasp, const std::vector<FacePlane>& planes,
                           std::map<std::string, int>* hits) {
    prepareBoxes(grasp, planes);
    std::vector<char> free(static_cast<size_t>(count_), 0);
    for (int start = 0; start < count_; start += kWindow) {
      decide(grasp, start, std::min(count_, start + kWindow), &free, hits);
    }
    return free;
  }

 private:
  // Decides samples [start, end): a gripper grown by the sweep of the window is free at its
  // centre (all free), or one shrunk by it collides there (all blocked), or the centre is
  // tested alone and the halves on either side are decided the same way.
  void decide(const Grasp& grasp, int start, int end, std::vector<char>* free,
              std::map<std::string, int>* hits) {
    if (start >= end) return;
    const int centre = (start + end - 1) / 2;
    if (end - start > 2) {
      current_ = &margins(centre - start, end - 1 - centre);
      if (!collides(grasp, thetaAt(centre), Level::Inflated, nullptr)) {
        for (int k = start; k < end; ++k) (*free)[static_cast<size_t>(k)] = 1;
        return;
      }
      std::map<std::string, int> blocked;
      if (collides(grasp, thetaAt(centre), Level::Shrunk, hits != nullptr ? &blocked : nullptr)) {
        for (const auto& [name, n] : blocked) (*hits)[name] += n * (end - start);
        return;
      }
    }
    std::map<std::string, int> blocked;
    if (!collides(grasp, thetaAt(centre), Level::Exact, hits != nullptr ? &blocked : nullptr)) {
      (*free)[static_cast<size_t>(centre)] = 1;
    }
    for (const auto& [name, n] : blocked) (*hits)[name] += n;
    decide(grasp, start, centre, free, hits);
    decide(grasp, centre + 1, end, free, hits);
  }

  void prepareBoxes(const Grasp& grasp, const std::vector<FacePlane>& planes) {
    const double opening = grasp.width;
    skip_part_[static_cast<size_t>(Gripper::kForceSensor)] = false;
    skip_part_[static_cast<size_t>(Gripper::kCrossPiece)] = false;
    // +y of G is the axis, so the left finger rests on the opposite face. A finger cannot
    // touch the part at any rotation when the part stays behind the face it rests on.
    skip_part_[static_cast<size_t>(Gripper::kFingerLeft)] =
        planes[static_cast<size_t>(grasp.opposite_face)].beyond < 0.5 * clearance_;
    skip_part_[static_cast<size_t>(Gripper::kFingerRight)] =
        planes[static_cast<size_t>(grasp.face)].beyond < 0.5 * clearance_;
    for (int i = 0; i < kBoxCount; ++i) {
      GripperPiece& box = boxes_[static_cast<size_t>(i)];
      box.pose_in_g = gripper_.boxPose(i, opening);
      box.size = gripper_.boxSize(i);
      if (i == Gripper::kFingerLeft || i == Gripper::kFingerRight) {
        const double side = i == Gripper::kFingerLeft ? 1.0 : -1.0;
        box.size.y() -= clearance_;
        box.pose_in_g.translation().y() += side * 0.5 * clearance_;
      }
      // Sizes do not depend on the opening, so the meshes are built once.
      if (!box.exact) {
        box.exact = std::make_unique<CollisionMesh>(
            std::make_shared<const Polyhedron>(Polyhedron::box(box.size)));
      }
    }
  }

  // Boxes grown and shrunk for a window reaching `before` samples below its centre and
  // `after` above: rotation about the y axis through the grip point moves a point at
  // distance r from it by at most 2 r sin(angle / 2), within the x-z plane of G. Only x and z
  // of G matter for r, and they do not depend on the opening, so each set is built once.
  const MarginSet& margins(int before, int after) {
    const int steps = std::max(before, after);
    auto found = margin_sets_.find(steps);
    if (found != margin_sets_.end()) return found->second;
    MarginSet& set = margin_sets_[steps];
    const double half_angle = steps * request_.range_step;
    const double grip_z = gripper_.gripPoint().translation().z();
    for (size_t i = 0; i < boxes_.size(); ++i) {
      const GripperPiece& box = boxes_[i];
      double r_max = 0.0;
      for (int sx = -1; sx <= 1; sx += 2) {
        for (int sz = -1; sz <= 1; sz += 2) {
          const double x = box.pose_in_g.translation().x() + sx * 0.5 * box.size.x();
          const double z = box.pose_in_g.translation().z() + sz * 0.5 * box.size.z() - grip_z;
          r_max = std::max(r_max, std::hypot(x, z));
        }
      }
      const double margin = 2.0 * r_max * std::sin(0.5 * half_angle) * (1.0 + 1e-9) + 1e-12;
      const Eigen::Vector3d grow(2.0 * margin, 0.0, 2.0 * margin);
      set.inflated_size[i] = box.size + grow;
      set.inflated[i] = std::make_unique<CollisionMesh>(
          std::make_shared<const Polyhedron>(Polyhedron::box(set.inflated_size[i])));
      set.shrunk_size[i] = box.size - grow;
      if ((set.shrunk_size[i].array() > 0.0).all()) {
        set.shrunk[i] = std::make_unique<CollisionMesh>(
            std::make_shared<const Polyhedron>(Polyhedron::box(set.shrunk_size[i])));
      }
    }
    return set;
  }

  // Whether the gripper at theta touches any body; `blocked` (if given) gets 1 for each
  // body it touches (all bodies tested), otherwise the first contact answers.
  bool collides(const Grasp& grasp, double theta, Level level,
                std::map<std::string, int>* blocked) {
    const Pose g_world = request_.part_pose * grasp.gripperPose(theta, gripper_.spec());
    bool any = false;
    for (const GraspBody& body : bodies_) {
      for (size_t i = 0; i < boxes_.size(); ++i) {
        if (body.is_part && skip_part_[i]) continue;
        const GripperPiece& box = boxes_[i];
        const CollisionMesh* mesh = box.exact.get();
        Eigen::Vector3d size = box.size;
        if (level == Level::Inflated) {
          mesh = current_->inflated[i].get();
          size = current_->inflated_size[i];
        } else if (level == Level::Shrunk) {
          mesh = current_->shrunk[i].get();
          size = current_->shrunk_size[i];
        }
        if (mesh == nullptr) continue;
        const Pose box_world = g_world * box.pose_in_g;
        const Obb obb{box_world.linear(), box_world.translation(), 0.5 * size};
        if (obbDisjoint(obb, body.box)) continue;
        if (mesh->collides(box_world, *body.mesh, body.pose)) {
          any = true;
          if (blocked == nullptr) return true;
          (*blocked)[body.name] = 1;
          break;
        }
      }
    }
    return any;
  }

  const GraspRequest& request_;
  const Gripper& gripper_;
  std::vector<GraspBody>& bodies_;
  int count_ = 0;
  double clearance_ = 0.0;
  std::array<GripperPiece, kBoxCount> boxes_;
  std::array<bool, kBoxCount> skip_part_{};
  std::map<int, MarginSet> margin_sets_;
  const MarginSet* current_ = nullptr;
};

std::vector<AngleInterval> intervalsOf(const std::vector<char>& free, double step) {
  const int n = static_cast<int>(free.size());
  std::vector<AngleInterval> out;
  if (std::all_of(free.begin(), free.end(), [](char f) { return f != 0; })) {
    out.push_back({-kPi, kPi});
    return out;
  }
  for (int k = 0; k < n;) {
    if (!free[static_cast<size_t>(k)]) {
      ++k;
      continue;
    }
    int end = k;
    while (end + 1 < n && free[static_cast<size_t>(end + 1)]) ++end;
    out.push_back({-kPi + k * step, -kPi + end * step});
    k = end + 1;
  }
  // A run through theta = pi continues the one starting at -pi.
  if (out.size() >= 2 && free.front() && free.back()) {
    out.front().lo = out.back().lo;
    out.front().hi += 2.0 * kPi;
    out.pop_back();
    std::rotate(out.begin(), out.end() - 1, out.end());
  }
  return out;
}

void validate(const GraspRequest& request) {
  HANDEY_REQUIRE(request.part != nullptr, "no part given to the grasp planner");
  request.part->requireClosed("part");
  HANDEY_THROW_UNLESS(!request.part->faces().empty(), request.part->source(), "part",
                      "the part has no faces");
  HANDEY_THROW_UNLESS(isFinite(request.part_pose), request.part->source(), "part_pose",
                      "pose of the part is not finite");
  HANDEY_THROW_UNLESS(
      std::isfinite(request.gripper.opening_max) && request.gripper.opening_max > 0.0, "",
      "gripper.opening",
      "opening_max must be positive, got " + shortNumber(request.gripper.opening_max));
  HANDEY_THROW_UNLESS(std::isfinite(request.edge_offset), "", "edge_offset",
                      "must be finite, got " + shortNumber(request.edge_offset));
  HANDEY_THROW_UNLESS(
      std::isfinite(request.range_step) && request.range_step > 0.0 && request.range_step <= kPi,
      "", "range_step", "must lie in (0, pi], got " + shortNumber(request.range_step));
  for (size_t i = 0; i < request.obstacles.size(); ++i) {
    const GraspObstacle& obstacle = request.obstacles[i];
    const std::string field = "obstacles[" + std::to_string(i) + "]";
    HANDEY_THROW_UNLESS(obstacle.shape != nullptr, "", field,
                        "obstacle '" + obstacle.name + "' has no shape");
    HANDEY_THROW_UNLESS(isFinite(obstacle.pose), "", field + ".pose",
                        "pose of obstacle '" + obstacle.name + "' is not finite");
  }
}

}  // namespace

const char* toString(GraspRejection reason) {
  switch (reason) {
    case GraspRejection::None:
      return "";
    case GraspRejection::NoOppositeFace:
      return "no opposite face";
    case GraspRejection::NoMutualVisibility:
      return "no mutual visibility";
    case GraspRejection::TooWide:
      return "too wide";
    case GraspRejection::TooNarrow:
      return "too narrow";
    case GraspRejection::RangeEmpty:
      return "range empty";
    case GraspRejection::BlocksAssembly:
      return "blocks the assembly";
    case GraspRejection::NoIk:
      return "no IK";
  }
  return "";
}

bool AngleInterval::contains(double theta) const {
  double t = std::remainder(theta, 2.0 * kPi);  // in [-pi, pi]
  if (t >= lo && t <= hi) return true;
  t += 2.0 * kPi;
  return t >= lo && t <= hi;
}

Pose Grasp::gripperPose(double theta_about_axis, const GripperSpec& gripper) const {
  const Eigen::Vector3d y = axis;
  const Eigen::Vector3d z =
      std::cos(theta_about_axis) * approach + std::sin(theta_about_axis) * y.cross(approach);
  Pose pose = Pose::Identity();
  pose.linear().col(0) = y.cross(z);
  pose.linear().col(1) = y;
  pose.linear().col(2) = z;
  const double grip_z =
      gripper.force_sensor.z() + gripper.cross_piece.z() + gripper.finger.z() - gripper.grip_depth;
  const Eigen::Vector3d centre = point + 0.5 * width * axis;
  pose.translation() = centre - grip_z * z;
  return pose;
}

double Grasp::rangeSize() const {
  double total = 0.0;
  for (const AngleInterval& interval : range) total += interval.hi - interval.lo;
  return total;
}

GraspReport planGrasps(const GraspRequest& request) {
  const auto t0 = std::chrono::steady_clock::now();
  validate(request);
  const Gripper gripper(request.gripper);
  const GripperSpec& spec = gripper.spec();
  const Polyhedron& part = *request.part;
  const double tolerance = 1e-6 * part.bounds().diagonal().norm() + 1e-12;
  const double offset = request.edge_offset > 0.0 ? request.edge_offset : 0.6 * spec.grip_depth;
  const double full_half_width = std::max(0.5 * spec.finger.x() - tolerance, 0.0);
  const double pad_half_depth = std::max(0.5 * spec.grip_depth - tolerance, 0.0);
  const std::vector<FacePlane> planes = facePlanes(part);
  const double cos_parallel = std::cos(kParallelAngle);

  std::vector<GraspBody> bodies;
  bodies.push_back({request.part_name, std::make_unique<CollisionMesh>(request.part),
                    request.part_pose, worldObb(part, request.part_pose), true});
  for (const GraspObstacle& obstacle : request.obstacles) {
    bodies.push_back({obstacle.name, std::make_unique<CollisionMesh>(obstacle.shape), obstacle.pose,
                      worldObb(*obstacle.shape, obstacle.pose), false});
  }
  RangeSampler sampler(request, gripper, &bodies);
  // Without the bodies of the final assembly: a grasp free among the rest but not among them
  // is one that blocks the assembly.
  std::vector<GraspBody> plain_bodies;
  bool has_assembly = false;
  plain_bodies.push_back({request.part_name, std::make_unique<CollisionMesh>(request.part),
                          request.part_pose, worldObb(part, request.part_pose), true});
  for (const GraspObstacle& obstacle : request.obstacles) {
    has_assembly |= obstacle.assembly;
    if (obstacle.assembly) continue;
    plain_bodies.push_back({obstacle.name, std::make_unique<CollisionMesh>(obstacle.shape),
                            obstacle.pose, worldObb(*obstacle.shape, obstacle.pose), false});
  }
  RangeSampler plain_sampler(request, gripper, &plain_bodies);

  std::vector<Grasp> valid;
  std::vector<Grasp> rejected;
  StageStatus stopped = StageStatus::Ok;
  for (const Edge& edge : part.edges()) {
    if (request.stop.stopNow()) {
      stopped = request.stop.status();
      break;
    }
    if (!edge.convex || edge.length() <= tolerance) continue;
    const Eigen::Vector3d along = (edge.p1 - edge.p0).normalized();
    for (const int face_index : {edge.face_a, edge.face_b}) {
      const Face& face = part.faces()[static_cast<size_t>(face_index)];
      const Eigen::Vector3d& n = face.normal;
      // face_a lies to the left of p0->p1 seen from outside it; face_b to the right.
      const Eigen::Vector3d approach =
          (face_index == edge.face_a ? n.cross(along) : along.cross(n)).normalized();
      const Eigen::Vector3d middle = 0.5 * (edge.p0 + edge.p1);
      double across_face = 0.0;  // how far the face reaches from the edge along the approach
      for (const Loop& loop : face.outline) {
        for (const Eigen::Vector3d& v : loop)
          across_face = std::max(across_face, approach.dot(v - middle));
      }
      struct Depth {
        double depth, pad_lo;
        bool centred, shallow;
      };
      std::vector<Depth> offsets = {{offset, -pad_half_depth, false, false}};
      // Halfway across the face from the edge, when that is deeper than the default.
      if (request.centred && 0.5 * across_face > offset + tolerance) {
        offsets.push_back({0.5 * across_face, -pad_half_depth, true, false});
      }
      // A face too short for the finger tips to stay kFingertipClearance short of its far
      // side (the side a low part lying flat rests on): the point raised that much, the pad
      // cut at the edge, if enough of it is left on the face.
      const double tips = spec.grip_depth;  // from the grip point to the finger tips
      if ((request.floor_z || request.shallow) &&
          offset + tips + kFingertipClearance > across_face + tolerance) {
        const double depth = across_face - tips - kFingertipClearance;
        const double margin = std::max(10.0 * tolerance, 2e-4);
        const double lo = -std::min(pad_half_depth, depth - margin);
        if (depth > margin && pad_half_depth - lo >= kMinPadContact) {
          offsets.push_back({depth, lo, false, true});
        }
      }
      // Along the edge: its middle, and toward either end on an edge long enough for the
      // point to move by at least the finger's half width.
      std::vector<double> shifts = {0.0};
      if (request.along_edge) {
        const double shift = 0.5 * edge.length() - full_half_width - 0.1 * spec.grip_depth;
        if (shift >= full_half_width) {
          shifts.push_back(shift);
          shifts.push_back(-shift);
        }
      }
      for (const double shift : shifts)
        for (const Depth& d : offsets) {
          const double depth_in_face = d.depth;
          const double pad_lo = d.pad_lo, pad_hi = pad_half_depth;
          Grasp grasp;
          grasp.edge = edge.index;
          grasp.face = face_index;
          grasp.axis = -n;
          grasp.approach = approach;
          grasp.centred = d.centred;
          grasp.shallow = d.shallow;
          grasp.pad_lo = pad_lo;
          grasp.pad_hi = pad_hi;
          grasp.along_edge = shift;
          grasp.point = middle + shift * along + depth_in_face * grasp.approach;
          const auto reject = [&](GraspRejection reason, std::string detail) {
            grasp.reason = reason;
            grasp.detail = std::move(detail);
            rejected.push_back(grasp);
          };

          // The pad: the finger's width across the approach, the grip depth along it.
          const Eigen::Vector3d across = n.cross(grasp.approach);
          const double sx[4] = {-1, 1, 1, -1}, sz[4] = {-1, -1, 1, 1};
          const auto padCorners = [&](double half_width) {
            std::array<Eigen::Vector3d, 4> corners;
            for (size_t k = 0; k < 4; ++k) {
              corners[k] = grasp.point + (sx[k] < 0 ? pad_lo : pad_hi) * grasp.approach +
                           sz[k] * half_width * across;
            }
            return corners;
          };
          const auto padIn = [&](int index, const std::array<Eigen::Vector3d, 4>& corners) {
            const FacePlane& plane = planes[static_cast<size_t>(index)];
            std::array<Vec2, 4> quad;
            for (size_t k = 0; k < 4; ++k) {
              quad[k] = Vec2(plane.u.dot(corners[k]), plane.v.dot(corners[k]));
            }
            // The corners turn counter-clockwise about n; seen about the opposite normal they
            // run clockwise, and inConvexQuad wants counter-clockwise.
            if (cross2(quad[1] - quad[0], quad[2] - quad[1]) < 0.0)
              std::reverse(quad.begin(), quad.end());
            return quadInPolygon(plane.loops, quad);
          };

          // Opposite faces: antiparallel, behind this face, nearest first.
          std::vector<std::pair<double, int>> opposite;
          for (const Face& other : part.faces()) {
            const double cosine = other.normal.dot(n);
            if (cosine > -cos_parallel) continue;
            const double depth = (other.normal.dot(grasp.point) - other.offset) / cosine;
            if (depth > tolerance) opposite.emplace_back(depth, other.index);
          }
          std::sort(opposite.begin(), opposite.end());
          if (opposite.empty()) {
            reject(GraspRejection::NoOppositeFace,
                   "no face antiparallel to face " + std::to_string(face_index));
            continue;
          }
          // The pad as wide as the finger, or, on a face narrower than it, narrower down to
          // kMinPadWidth (the finger overhangs the face); and the opposite faces it fits on: the
          // nearest, and the farthest too (a U or an L gripped across its gap).
          double pad_half_width = full_half_width;
          std::vector<std::pair<int, double>> choices;  // (opposite face, width)
          bool on_face = false;
          const double least_half = std::min(full_half_width, 0.5 * kMinPadWidth);
          for (const double half : {full_half_width, 0.7 * full_half_width, least_half}) {
            if (half < least_half - 1e-12) continue;
            const std::array<Eigen::Vector3d, 4> pad = padCorners(half);
            if (!padIn(face_index, pad)) continue;
            on_face = true;
            for (const auto& [depth, index] : opposite) {
              const Face& other = part.faces()[static_cast<size_t>(index)];
              std::array<Eigen::Vector3d, 4> projected;
              const double cosine = other.normal.dot(n);
              for (size_t k = 0; k < 4; ++k) {
                projected[k] = pad[k] - ((other.normal.dot(pad[k]) - other.offset) / cosine) * n;
              }
              if (!padIn(index, projected)) continue;
              if (choices.size() < 2) {
                choices.emplace_back(index, depth);
              } else {
                choices.back() = {index, depth};
              }
            }
            if (!choices.empty()) {
              pad_half_width = half;
              grasp.pad_width = 2.0 * half;
              break;
            }
          }
          if (!on_face) {
            reject(GraspRejection::NoMutualVisibility,
                   "the finger pad leaves face " + std::to_string(face_index));
            continue;
          }
          if (choices.empty()) {
            reject(GraspRejection::NoMutualVisibility,
                   "the finger pad projected along the normal fits in no opposite face");
            continue;
          }
          for (const auto& [found, width] : choices) {
            grasp.opposite_face = found;
            grasp.width = width;
            grasp.range.clear();
            grasp.reason = GraspRejection::None;
            grasp.detail.clear();
            grasp.valid = false;
            if (grasp.width > spec.opening_max) {
              reject(GraspRejection::TooWide, "width " + shortNumber(grasp.width) +
                                                  " > opening_max " +
                                                  shortNumber(spec.opening_max));
              continue;
            }
            if (grasp.width < spec.opening_min) {
              reject(GraspRejection::TooNarrow, "width " + shortNumber(grasp.width) +
                                                    " < opening_min " +
                                                    shortNumber(spec.opening_min));
              continue;
            }

            std::map<std::string, int> hits;
            std::vector<char> free = sampler.sample(grasp, planes, &hits);
            // The pad turns with the gripper about the axis: a free rotation counts only where the
            // turned pad still lies on both faces (mutual visibility at that rotation). Returns how
            // many free rotations were free before.
            const Face& opposite_face = part.faces()[static_cast<size_t>(found)];
            const double opposite_cos = opposite_face.normal.dot(n);
            const auto keepWherePadFits = [&, found = found](std::vector<char>& samples) {
              int was_free = 0;
              for (int k = 0; k < sampler.count(); ++k) {
                if (!samples[static_cast<size_t>(k)]) continue;
                ++was_free;
                const Eigen::Matrix3d turn =
                    Eigen::AngleAxisd(sampler.thetaAt(k), grasp.axis).toRotationMatrix();
                const Eigen::Vector3d a = turn * grasp.approach;
                const Eigen::Vector3d c = n.cross(a);
                std::array<Eigen::Vector3d, 4> turned, projected;
                for (size_t q = 0; q < 4; ++q) {
                  turned[q] =
                      grasp.point + (sx[q] < 0 ? pad_lo : pad_hi) * a + sz[q] * pad_half_width * c;
                  projected[q] =
                      turned[q] - ((opposite_face.normal.dot(turned[q]) - opposite_face.offset) /
                                   opposite_cos) *
                                      n;
                }
                if (!padIn(face_index, turned) || !padIn(found, projected)) {
                  samples[static_cast<size_t>(k)] = 0;
                }
              }
              return was_free;
            };
            const int free_before_pad = keepWherePadFits(free);
            // Resting on something: the gripper stays kFingertipClearance above it at every
            // rotation kept.
            if (request.floor_z) {
              const double open = std::min(spec.opening_max, grasp.width + 0.01);
              const std::array<GripperBox, 4> boxes = gripper.boxes(open);
              for (int k = 0; k < sampler.count(); ++k) {
                if (!free[static_cast<size_t>(k)]) continue;
                const Pose g = request.part_pose * grasp.gripperPose(sampler.thetaAt(k), spec);
                double lowest = std::numeric_limits<double>::infinity();
                for (const GripperBox& box : boxes) {
                  const Pose b = g * box.pose;
                  const Eigen::Vector3d half = 0.5 * box.size;
                  lowest = std::min(lowest, b.translation().z() -
                                                b.linear().row(2).cwiseAbs().dot(half.transpose()));
                }
                if (lowest < *request.floor_z + kFingertipClearance - 1e-9) {
                  free[static_cast<size_t>(k)] = 0;
                  ++hits["the fingertip clearance above the support"];
                }
              }
            }
            grasp.range = intervalsOf(free, request.range_step);
            if (grasp.range.empty()) {
              std::string worst;
              int most = -1;
              for (const auto& [name, n_hits] : hits) {
                if (n_hits > most) {
                  most = n_hits;
                  worst = name;
                }
              }
              int free_without_pad = free_before_pad;
              if (has_assembly) {
                std::map<std::string, int> plain_hits;
                std::vector<char> plain_free = plain_sampler.sample(grasp, planes, &plain_hits);
                free_without_pad = keepWherePadFits(plain_free);
                if (std::find(plain_free.begin(), plain_free.end(), 1) != plain_free.end()) {
                  // Free without the assembly: name the assembly body that blocks the most.
                  std::string blocker;
                  int blocks = -1;
                  for (const GraspObstacle& o : request.obstacles) {
                    if (!o.assembly) continue;
                    const auto it = hits.find(o.name);
                    if (it != hits.end() && it->second > blocks) {
                      blocks = it->second;
                      blocker = o.name;
                    }
                  }
                  reject(GraspRejection::BlocksAssembly, blocker);
                  continue;
                }
                worst.clear();
                most = -1;
                for (const auto& [name, n_hits] : plain_hits) {
                  if (n_hits > most) {
                    most = n_hits;
                    worst = name;
                  }
                }
              }
              if (free_without_pad > 0) {
                reject(GraspRejection::NoMutualVisibility,
                       "at every free rotation the turned finger pad leaves a face");
                continue;
              }
              reject(GraspRejection::RangeEmpty, worst);
              continue;
            }

            // Most downward approach first; the first reachable one is the grasp's rotation.
            std::vector<std::pair<double, int>> order;
            for (int k = 0; k < sampler.count(); ++k) {
              if (!free[static_cast<size_t>(k)]) continue;
              const Pose g_world = request.part_pose * grasp.gripperPose(sampler.thetaAt(k), spec);
              order.emplace_back(g_world.linear().col(2).z(), k);
            }
            std::sort(order.begin(), order.end());
            bool reached = false;
            for (const auto& [z, k] : order) {
              const double theta = sampler.thetaAt(k);
              if (!request.reachable ||
                  request.reachable(request.part_pose * grasp.gripperPose(theta, spec))) {
                grasp.theta = theta;
                grasp.approach_z = z;
                reached = true;
                break;
              }
            }
            if (!reached) {
              reject(GraspRejection::NoIk, "no rotation of the grasping range is reachable");
              continue;
            }
            grasp.valid = true;
            valid.push_back(grasp);
          }
        }
    }
  }

  // A finger pad narrower than the finger or cut at the edge holds less: such grasps come after
  // the full ones, each kind most downward approach first.
  const auto weaker = [&](const Grasp& g) {
    return g.pad_width < 2.0 * full_half_width - 1e-9 || g.shallow;
  };
  std::stable_sort(valid.begin(), valid.end(), [&](const Grasp& a, const Grasp& b) {
    if (weaker(a) != weaker(b)) return weaker(b);
    return a.approach_z < b.approach_z;
  });
  GraspReport report;
  report.valid_count = static_cast<int>(valid.size());
  report.grasps = std::move(valid);
  report.grasps.insert(report.grasps.end(), rejected.begin(), rejected.end());
  for (const Grasp& g : rejected) {
    std::string why = toString(g.reason);
    if (!g.detail.empty()) why += ": " + g.detail;
    report.stage.rejections.push_back(
        {"grasp", "edge " + std::to_string(g.edge) + " face " + std::to_string(g.face),
         std::move(why)});
  }
  if (stopped != StageStatus::Ok)
    report.stage.finish(stopped,
                        "stopped before every edge of " + request.part_name + " was tried");
  else if (report.valid_count == 0)
    report.stage.finish(StageStatus::NoSolution, "no valid grasp of " + request.part_name +
                                                     " among " + std::to_string(rejected.size()) +
                                                     " candidates");
  else
    report.stage.finish(StageStatus::Ok);
  report.stage.timing.total_ms = msSince(t0);
  return report;
}

std::vector<Grasp> graspsToTry(const GraspReport& report, int limit) {
  std::vector<Grasp> out;
  for (const Grasp& g : report.grasps) {
    if (static_cast<int>(out.size()) >= limit) break;
    if (g.valid) out.push_back(g);
  }
  return out;
}

}  // namespace handey
