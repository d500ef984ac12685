#include "core/task/task_generator.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include "core/collision/collision_world.hpp"
#include "core/collision/penetration.hpp"
#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/geometry/symmetry.hpp"
#include "core/perception/depth_map.hpp"
#include "core/planning/placements.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/task/solve_step.hpp"
#include "core/world/scene_file.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Polygon2 = std::vector<Vec2>;

// ---- randomness -----------------------------------------------------------------------------

std::uint64_t splitmix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(engine_);
  }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(engine_); }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  template <typename T>
  const T& pick(const std::vector<T>& v) {
    return v[static_cast<size_t>(integer(0, static_cast<int>(v.size()) - 1))];
  }

 private:
  std::mt19937_64 engine_;
};

Pose translation(const Vec3& t) {
  Pose p = Pose::Identity();
  p.translation() = t;
  return p;
}

Pose yawPose(double x, double y, double z, double yaw) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  p.translation() = Vec3(x, y, z);
  return p;
}

// ---- 2-D footprints -------------------------------------------------------------------------

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Convex hull, counter-clockwise (monotone chain).
Polygon2 hull2(Polygon2 points) {
  std::sort(points.begin(), points.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (points.size() < 3) return points;
  Polygon2 hull(2 * points.size());
  size_t k = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    while (k >= 2 && cross2(hull[k - 1] - hull[k - 2], points[i] - hull[k - 2]) <= 0) --k;
    hull[k++] = points[i];
  }
  for (size_t i = points.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross2(hull[k - 1] - hull[k - 2], points[i - 1] - hull[k - 2]) <= 0) --k;
    hull[k++] = points[i - 1];
  }
  hull.resize(k - 1);
  return hull;
}

Polygon2 footprint(const Polyhedron& shape, const Pose& pose) {
  Polygon2 points;
  for (const Vec3& v : shape.vertices()) points.push_back((pose * v).head<2>());
  return hull2(points);
}

Polygon2 boxFootprint(const AxisBox& box) {
  return {{box.min.x(), box.min.y()},
          {box.max.x(), box.min.y()},
          {box.max.x(), box.max.y()},
          {box.min.x(), box.max.y()}};
}

double pointSegment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double t =
      ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

bool separated(const Polygon2& a, const Polygon2& b) {
  // Separating axis among the edge normals of two convex polygons.
  for (const Polygon2* poly : {&a, &b}) {
    const Polygon2& p = *poly;
    for (size_t i = 0; i < p.size(); ++i) {
      const Vec2 edge = p[(i + 1) % p.size()] - p[i];
      const Vec2 normal(edge.y(), -edge.x());
      double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
      for (const Vec2& v : a) {
        amin = std::min(amin, normal.dot(v));
        amax = std::max(amax, normal.dot(v));
      }
      for (const Vec2& v : b) {
        bmin = std::min(bmin, normal.dot(v));
        bmax = std::max(bmax, normal.dot(v));
      }
      if (amax < bmin || bmax < amin) return true;
    }
  }
  return false;
}

// Distance between two convex polygons, 0 when they overlap.
double gap(const Polygon2& a, const Polygon2& b) {
  if (!separated(a, b)) return 0.0;
  double d = 1e300;
  for (size_t i = 0; i < a.size(); ++i) {
    for (const Vec2& p : b) d = std::min(d, pointSegment(p, a[i], a[(i + 1) % a.size()]));
  }
  for (size_t i = 0; i < b.size(); ++i) {
    for (const Vec2& p : a) d = std::min(d, pointSegment(p, b[i], b[(i + 1) % b.size()]));
  }
  return d;
}

bool inside(const Polygon2& poly, const AxisBox& box, double margin) {
  for (const Vec2& p : poly) {
    if (p.x() < box.min.x() + margin || p.x() > box.max.x() - margin ||
        p.y() < box.min.y() + margin || p.y() > box.max.y() - margin) {
      return false;
    }
  }
  return true;
}

Vec2 centroid(const Polygon2& poly) {
  Vec2 c = Vec2::Zero();
  for (const Vec2& p : poly) c += p;
  return c / static_cast<double>(std::max<size_t>(1, poly.size()));
}

// ---- meshes ---------------------------------------------------------------------------------

// A profile (u across, v up, v >= 0) as a solid: standing on the profile ("footprint": the
// profile is the outline seen from above, extruded `depth` up) or on its side ("side": the
// profile is what is seen from the front, extruded `depth` along y). Centred on the origin in
// x and y, resting on z = 0.
Polyhedron profileSolid(const Polygon2& profile, double depth, bool side) {
  Eigen::AlignedBox2d box;
  for (const Vec2& p : profile) box.extend(p);
  const Vec2 c = box.center();
  Polygon2 centred;
  for (const Vec2& p : profile) centred.push_back(side ? Vec2(p.x() - c.x(), p.y()) : Vec2(p - c));
  const Polyhedron raw = Polyhedron::extrudedPolygon(centred, depth);
  if (!side) return raw;
  // (u, v, e) -> (u, depth / 2 - e, v): a quarter turn about x.
  Pose turn = Pose::Identity();
  turn.linear() = Eigen::AngleAxisd(kPi / 2, Vec3::UnitX()).toRotationMatrix();
  turn.translation() = Vec3(0, depth / 2, 0);
  return raw.transformed(turn);
}

// A block of size (w, l, h) resting on z = 0, centred in x and y, with a square-walled pocket
// [x0, x1] x [y0, y1] open at the top, `depth` deep.
Polyhedron pocketBlock(double w, double l, double h, double x0, double x1, double y0, double y1,
                       double depth) {
  const double zf = h - depth;
  std::vector<Vec3> v;
  const auto add = [&](double x, double y, double z) {
    v.emplace_back(x, y, z);
    return static_cast<int>(v.size()) - 1;
  };
  const double ox[4] = {-w / 2, w / 2, w / 2, -w / 2}, oy[4] = {-l / 2, -l / 2, l / 2, l / 2};
  const double ix[4] = {x0, x1, x1, x0}, iy[4] = {y0, y0, y1, y1};
  int ob[4], ot[4], it[4], ib[4];
  for (int k = 0; k < 4; ++k) ob[k] = add(ox[k], oy[k], 0.0);
  for (int k = 0; k < 4; ++k) ot[k] = add(ox[k], oy[k], h);
  for (int k = 0; k < 4; ++k) it[k] = add(ix[k], iy[k], h);
  for (int k = 0; k < 4; ++k) ib[k] = add(ix[k], iy[k], zf);
  std::vector<Eigen::Vector3i> t;
  t.emplace_back(ob[0], ob[2], ob[1]);
  t.emplace_back(ob[0], ob[3], ob[2]);
  for (int k = 0; k < 4; ++k) {
    const int n = (k + 1) % 4;
    t.emplace_back(ob[k], ob[n], ot[n]);  // outer side
    t.emplace_back(ob[k], ot[n], ot[k]);
    t.emplace_back(ot[k], ot[n], it[n]);  // top, around the pocket
    t.emplace_back(ot[k], it[n], it[k]);
    t.emplace_back(ib[n], ib[k], it[k]);  // pocket wall, facing into the pocket
    t.emplace_back(ib[n], it[k], it[n]);
  }
  t.emplace_back(ib[0], ib[1], ib[2]);  // pocket floor
  t.emplace_back(ib[0], ib[2], ib[3]);
  return Polyhedron::fromTriangles(v, t, "pocket block");
}

Polyhedron boxOnTable(const Vec3& size) {
  return Polyhedron::box(size).transformed(translation(Vec3(0, 0, size.z() / 2)));
}

// ---- faces ----------------------------------------------------------------------------------

// The largest face with outward normal `dir` lying in the supporting plane of the solid in that
// direction (nothing of it beyond), or -1.
int supportingFace(const Polyhedron& shape, const Vec3& dir, double min_area = 0.0) {
  double extent = -1e300;
  for (const Vec3& v : shape.vertices()) extent = std::max(extent, dir.dot(v));
  int best = -1;
  for (const Face& f : shape.faces()) {
    if (f.normal.dot(dir) < 1.0 - 1e-9 || std::abs(f.offset - extent) > 1e-7) continue;
    if (f.area < min_area) continue;
    if (best < 0 || f.area > shape.faces()[static_cast<size_t>(best)].area) best = f.index;
  }
  return best;
}

// The face with outward normal `dir` through `point` (largest), or -1.
int faceThrough(const Polyhedron& shape, const Vec3& dir, const Vec3& point) {
  int best = -1;
  for (const Face& f : shape.faces()) {
    if (f.normal.dot(dir) < 1.0 - 1e-9 || std::abs(f.normal.dot(point) - f.offset) > 1e-7) continue;
    if (best < 0 || f.area > shape.faces()[static_cast<size_t>(best)].area) best = f.index;
  }
  return best;
}

// A face as a task feature: the centroid of its largest triangle (inside the face, whatever its
// shape) and its normal, in the solid's frame.
Feature featureOf(const Polyhedron& shape, int face) {
  Feature out;
  if (face < 0 || face >= static_cast<int>(shape.faces().size())) return out;  // zero normal
  const Face& f = shape.faces()[static_cast<size_t>(face)];
  double best = -1.0;
  for (int t : f.triangles) {
    const Eigen::Vector3i& tri = shape.triangles()[static_cast<size_t>(t)];
    const Vec3& a = shape.vertices()[static_cast<size_t>(tri[0])];
    const Vec3& b = shape.vertices()[static_cast<size_t>(tri[1])];
    const Vec3& c = shape.vertices()[static_cast<size_t>(tri[2])];
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (area > best) {
      best = area;
      out.point = (a + b + c) / 3.0;
    }
  }
  out.normal = f.normal;
  return out;
}

Relation relation(RelationType type, const Polyhedron& a, int face_a, const Polyhedron& b,
                  int face_b, Sense sense = Sense::Either) {
  Relation r;
  r.type = type;
  r.a = featureOf(a, face_a);
  r.b = featureOf(b, face_b);
  r.sense = sense;
  return r;
}

// Extent of a solid along a direction after a rotation: max over vertices of dir . (R v).
double extent(const Polyhedron& shape, const Eigen::Matrix3d& rotation, const Vec3& dir) {
  double e = -1e300;
  for (const Vec3& v : shape.vertices()) e = std::max(e, dir.dot(rotation * v));
  return e;
}

bool pointOnFace(const Polyhedron& shape, const Face& face, const Vec3& p) {
  if (std::abs(face.normal.dot(p) - face.offset) > 1e-7) return false;
  for (int t : face.triangles) {
    const Eigen::Vector3i& tri = shape.triangles()[static_cast<size_t>(t)];
    const Vec3* c[3] = {&shape.vertices()[static_cast<size_t>(tri[0])],
                        &shape.vertices()[static_cast<size_t>(tri[1])],
                        &shape.vertices()[static_cast<size_t>(tri[2])]};
    bool in = true;
    for (int k = 0; k < 3 && in; ++k) {
      const Vec3 inward = face.normal.cross(*c[(k + 1) % 3] - *c[k]);
      in = inward.dot(p - *c[k]) >= -1e-12;
    }
    if (in) return true;
  }
  return false;
}

}  // namespace

// ---- the workcells --------------------------------------------------------------------------

namespace {

// One arm's workcell: where the arm stands, its home, the V-area under the range finder, the
// regrasp area and where fixtures go, all within the arm's reach (checked when it is loaded).
struct ArmCell {
  std::string name;
  std::string urdf, urdf_written;  // absolute, and as a scene file would name it
  std::string srdf, srdf_written;
  std::map<std::string, std::string> packages;  // name -> absolute folder
  Pose base = Pose::Identity();
  std::vector<double> home;
  Vec3 pedestal = Vec3::Zero();  // box size, standing on the table under the base
  AxisBox v_area, regrasp_area;
  Vec3 camera = Vec3::Zero();  // optical centre, looking straight down
  AxisBox goal_region;         // where the fixture's centre may go
  AxisBox table;               // the table top's extent (z ignored)
  ArmModelPtr arm;
  IkSolverPtr ik;
  double reach = 0.0;  // bound on the grip point's distance from the arm's root (m)
};

GripperSpec bundledGripper() {
  GripperSpec g;  // models/scenes/figure1.scene.json
  g.mount_pose = Pose::Identity();
  g.opening_min = 0.0;
  g.opening_max = 0.08;
  g.finger = Vec3(0.02, 0.012, 0.06);
  g.cross_piece = Vec3(0.03, 0.12, 0.02);
  g.force_sensor = Vec3(0.06, 0.06, 0.03);
  g.grip_depth = 0.015;
  return g;
}

RangeFinderSpec rangeFinderAt(const Vec3& centre) {
  RangeFinderSpec rf;  // the figure-1 sensor, looking straight down (image right = world -y)
  rf.pose = poseFromXyzRpy(centre, Vec3(kPi, 0.0, -kPi / 2));
  rf.width = 640;
  rf.height = 480;
  rf.fx = rf.fy = 525.0;
  rf.cx = 319.5;
  rf.cy = 239.5;
  rf.min_range = 0.4;
  rf.max_range = 2.0;
  rf.noise_sigma = 0.0005;
  return rf;
}

AxisBox axisBox(double x0, double x1, double y0, double y1, double z0, double z1) {
  AxisBox b;
  b.min = Vec3(x0, y0, z0);
  b.max = Vec3(x1, y1, z1);
  return b;
}

std::string absolutePath(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::absolute(path, ec);
  return (ec ? fs::path(path) : p).lexically_normal().string();
}

// The arm's files, each named in the error when it is missing.
void requireFile(const std::string& path, const std::string& field, const std::string& arm) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw InputError(path, field,
                     "the " + arm + " arm's file is missing (the " +
                         std::string(field == "--models" ? "bundled models" : "external data") +
                         " folder is not where " + field + " says)");
  }
}

ArmCell makeCell(const std::string& name, const TaskGeneratorOptions& options) {
  ArmCell c;
  c.name = name;
  const std::string models = options.models_dir;
  const std::string shared = options.shared_data_dir;
  if (name == "puma") {
    // As models/scenes/figure1.scene.json sets it.
    c.urdf_written = (fs::path(models) / "robots/puma560/puma560.urdf").string();
    requireFile(c.urdf_written, "--models", "PUMA");
    c.base = translation(Vec3(0.0, 0.0, 0.5));
    c.home = {0.0, kPi / 2, -kPi / 2, 0.0, 0.0, 0.0};
    c.pedestal = Vec3(0.3, 0.3, 0.1);
    c.v_area = axisBox(0.38, 0.68, -0.22, 0.22, 0.0, 0.25);
    c.regrasp_area = axisBox(0.22, 0.46, -0.52, -0.32, 0.0, 0.25);
    c.camera = Vec3(0.53, 0.0, 1.1);
    c.goal_region = axisBox(0.30, 0.60, 0.34, 0.50, 0.0, 0.0);
  } else if (name == "ur5") {
    const fs::path root = fs::path(shared) / "robots/example-robot-data";
    c.urdf_written = (root / "robots/ur_description/urdf/ur5_robot.urdf").string();
    c.srdf_written = (root / "robots/ur_description/srdf/ur5.srdf").string();
    requireFile(c.urdf_written, "--shared-data", "UR5");
    requireFile(c.srdf_written, "--shared-data", "UR5");
    c.packages["example-robot-data"] = absolutePath(root.string());
    c.base = translation(Vec3(0.0, 0.0, 0.101));
    c.home = {0.0, -kPi / 2, 0.0, -kPi / 2, 0.0, 0.0};
    c.pedestal = Vec3(0.3, 0.3, 0.1);
    c.v_area = axisBox(0.32, 0.60, -0.20, 0.20, 0.0, 0.25);
    c.regrasp_area = axisBox(0.14, 0.36, -0.50, -0.32, 0.0, 0.25);
    c.camera = Vec3(0.46, 0.0, 1.1);
    c.goal_region = axisBox(0.26, 0.54, 0.32, 0.46, 0.0, 0.0);
  } else if (name == "abb") {
    const fs::path root = fs::path(shared) / "robots/abb_irb120_support";
    c.urdf_written = (root / "urdf/irb120_3_58.urdf").string();
    requireFile(c.urdf_written, "--shared-data", "ABB IRB 120");
    c.packages["abb_irb120_support"] = absolutePath(root.string());
    c.base = translation(Vec3(0.0, 0.0, 0.051));
    c.home = {0.0, -0.4, 0.4, 0.0, kPi / 2, 0.0};
    c.pedestal = Vec3(0.22, 0.22, 0.05);
    c.v_area = axisBox(0.26, 0.46, -0.14, 0.14, 0.0, 0.25);
    c.regrasp_area = axisBox(0.10, 0.28, -0.40, -0.25, 0.0, 0.25);
    c.camera = Vec3(0.36, 0.0, 1.0);
    c.goal_region = axisBox(0.18, 0.38, 0.25, 0.35, 0.0, 0.0);
  } else {
    throw InputError("", "--arms", "unknown arm '" + name + "' (known: puma, ur5, abb)");
  }
  c.urdf = absolutePath(c.urdf_written);
  if (!c.srdf_written.empty()) c.srdf = absolutePath(c.srdf_written);
  // Large enough for a fixture beyond the arm's reach (the unreachable goals).
  c.table = axisBox(-0.45, 1.95, -1.1, 1.1, 0.0, 0.0);
  UrdfOptions urdf;
  urdf.packages = c.packages;
  urdf.base_pose = c.base;
  urdf.tool_link = "tool0";
  urdf.srdf = c.srdf;
  c.arm = ArmModel::loadUrdf(c.urdf, urdf);
  c.ik = IkSolver::create(c.arm);
  double reach = c.arm->toolOffset().translation().norm();
  for (const Joint& j : c.arm->joints()) reach += j.origin.translation().norm();
  c.reach = reach + Gripper(bundledGripper()).gripPoint().translation().norm();
  return c;
}

Body boxBody(const std::string& name, BodyRole role, const Vec3& size, const Pose& pose,
             const Vec3& color) {
  Body b;
  b.name = name;
  b.role = role;
  b.shape.kind = Shape::Kind::Box;
  b.shape.box = size;
  b.pose = pose;
  b.color = color;
  return b;
}

// The cell without parts: robot, gripper, range finder, areas, table, pedestal, ceiling and the
// range finder's housing hanging from it.
Scene cellScene(const ArmCell& c, const std::string& name) {
  Scene s;
  s.name = name;
  s.base_dir = absolutePath(".");
  s.robot.urdf = c.urdf_written;
  s.robot.urdf_resolved = c.urdf;
  s.robot.packages = c.packages;
  s.robot.base_pose = c.base;
  s.robot.tool_link = "tool0";
  s.robot.home = c.home;
  s.robot.srdf = c.srdf_written;
  s.robot.srdf_resolved = c.srdf;
  s.gripper = bundledGripper();
  s.range_finder = rangeFinderAt(c.camera);
  s.v_area = c.v_area;
  s.regrasp_area = c.regrasp_area;
  const Vec3 table_size(c.table.size().x(), c.table.size().y(), 0.05);
  const Vec2 tc = c.table.center().head<2>();
  s.addBody(boxBody("table", BodyRole::Obstacle, table_size, yawPose(tc.x(), tc.y(), -0.025, 0),
                    Vec3(0.62, 0.52, 0.4)));
  s.addBody(
      boxBody("pedestal", BodyRole::Obstacle, c.pedestal,
              yawPose(c.base.translation().x(), c.base.translation().y(), c.pedestal.z() / 2, 0),
              Vec3(0.35, 0.35, 0.38)));
  s.addBody(boxBody("ceiling", BodyRole::Obstacle, table_size, yawPose(tc.x(), tc.y(), 1.825, 0),
                    Vec3(0.85, 0.85, 0.88)));
  const Vec3& cam = c.camera;
  s.addBody(boxBody("range_finder", BodyRole::Obstacle, Vec3(0.12, 0.3, 0.1),
                    yawPose(cam.x(), cam.y(), cam.z() + 0.055, 0), Vec3(0.15, 0.2, 0.45)));
  const double mount_bottom = cam.z() + 0.105;
  s.addBody(boxBody("range_finder_mount", BodyRole::Obstacle, Vec3(0.04, 0.04, 1.8 - mount_bottom),
                    yawPose(cam.x(), cam.y(), 0.5 * (1.8 + mount_bottom), 0),
                    Vec3(0.45, 0.45, 0.48)));
  return s;
}

bool inView(const CameraModel& camera, const std::vector<Vec3>& points, double margin_px) {
  const Pose to_camera = camera.pose.inverse();
  for (const Vec3& p : points) {
    const Vec3 c = to_camera * p;
    if (c.z() < camera.min_range + 0.02 || c.z() > camera.max_range - 0.02) return false;
    const Vec2 uv = camera.project(c);
    if (uv.x() < margin_px || uv.y() < margin_px || uv.x() > camera.width - 1 - margin_px ||
        uv.y() > camera.height - 1 - margin_px) {
      return false;
    }
  }
  return true;
}

std::vector<Vec3> worldVertices(const Polyhedron& shape, const Pose& pose) {
  std::vector<Vec3> out;
  for (const Vec3& v : shape.vertices()) out.push_back(pose * v);
  return out;
}

// ---- the witness grasps ---------------------------------------------------------------------

// A grasp in the part's frame: the gripper frame G with its grip point between two opposite
// parallel faces, a pad of 12 x 7 mm on both.
struct GraspCandidate {
  Pose gripper_in_part = Pose::Identity();
  double width = 0.0;
};

std::vector<GraspCandidate> graspCandidates(const Polyhedron& part, const GripperSpec& spec,
                                            int rotations = 8) {
  const double grip_z = Gripper(spec).gripPoint().translation().z();
  std::vector<GraspCandidate> out;
  const std::vector<Face>& faces = part.faces();
  for (const Face& f1 : faces) {
    for (const Face& f2 : faces) {
      if (f2.index <= f1.index || f1.normal.dot(f2.normal) > -1.0 + 1e-9) continue;
      const double width = f1.offset + f2.offset;
      if (width < spec.opening_min + 0.002 || width > spec.opening_max - 0.002) continue;
      const Vec3 n = f1.normal;
      // In-plane axes: along the face's longest outline edge and across it.
      Vec3 u = n.unitOrthogonal();
      double longest = 0.0;
      if (!f1.outline.empty()) {
        const Loop& loop = f1.outline.front();
        for (size_t k = 0; k < loop.size(); ++k) {
          const Vec3 e = loop[(k + 1) % loop.size()] - loop[k];
          if (e.norm() > longest) {
            longest = e.norm();
            u = e.normalized();
          }
        }
      }
      const Vec3 v = n.cross(u);
      for (int k = 0; k < rotations; ++k) {
        const double angle = k * 2.0 * kPi / rotations;
        const Vec3 z = std::cos(angle) * u + std::sin(angle) * v;
        const Vec3 y = -n;
        const Vec3 x = y.cross(z);
        double xa = 1e300, xb = -1e300, za = 1e300, zb = -1e300;
        for (const Loop& loop : f1.outline) {
          for (const Vec3& p : loop) {
            xa = std::min(xa, x.dot(p));
            xb = std::max(xb, x.dot(p));
            za = std::min(za, z.dot(p));
            zb = std::max(zb, z.dot(p));
          }
        }
        const Vec3 origin = n * f1.offset;
        const auto on_both = [&](const Vec3& p) {
          return pointOnFace(part, f1, p) && pointOnFace(part, f2, p - width * n);
        };
        const double inset_z = 0.5 * spec.grip_depth + 0.0005, inset_x = 0.0075;
        if (zb - za < 2 * inset_z || xb - xa < 2 * inset_x) continue;
        for (int iz = 0; iz < 5; ++iz) {
          const double zz = za + inset_z + (zb - za - 2 * inset_z) * iz / 4.0;
          for (int ix = 0; ix < 3; ++ix) {
            const double xx = xa + inset_x + (xb - xa - 2 * inset_x) * (ix + 0.5) / 3.0;
            const Vec3 p = origin + xx * x + zz * z;
            // The pad: grip_depth along the approach, centred on the grip point (as the grasp
            // planner has it), and 14 mm of the finger's width across.
            bool pad = true;
            const double along = 0.5 * spec.grip_depth, across = 0.007;
            for (const auto& [dx, dz] :
                 {std::pair{0.0, 0.0}, std::pair{across, along}, std::pair{-across, along},
                  std::pair{across, -along}, std::pair{-across, -along}}) {
              pad = pad && on_both(p + dx * x + dz * z);
            }
            if (!pad) continue;
            GraspCandidate g;
            g.width = width;
            g.gripper_in_part.linear().col(0) = x;
            g.gripper_in_part.linear().col(1) = y;
            g.gripper_in_part.linear().col(2) = z;
            g.gripper_in_part.translation() = p - 0.5 * width * n - grip_z * z;
            out.push_back(g);
          }
        }
      }
    }
  }
  return out;
}

// Checks witness grasps in a world: the arm and the open gripper at the grasp and 5 cm back
// along the approach, by IK, collision-free against every body (the part itself included: the
// open fingers stay off it), the gripper at the grasp a margin clear of everything.
class Witness {
 public:
  Witness(const ArmCell& cell, const Scene& world)
      : cell_(cell),
        world_(cell.arm, Gripper(world.gripper), world),
        gripper_(world.gripper),
        hand_(world.gripper) {}

  CollisionWorld& world() { return world_; }

  // `margin`: how far the open fingers keep from everything but the table (3 mm: the planner
  // keeps that far from what the range finder saw, and a part is held a millimetre or two off
  // where the localizer put it); the fingertips stay kTableMargin above the table.
  bool works(const GraspCandidate& g, const Pose& part_pose, double margin) const {
    const Pose at = part_pose * g.gripper_in_part;
    const Vec3 approach = at.linear().col(2);
    if (approach.z() > 0.2) return false;  // from below the part
    const double open = std::min(gripper_.opening_max, g.width + 0.01);
    if (!free(at, open, margin)) return false;
    Pose back = at;
    back.translation() -= 0.05 * approach;
    return free(back, open, -1.0);
  }

  // A put-down or a pick-up in the regrasp area, the part's body resting at `part_pose`: as
  // works() with the open gripper (released there, or about to close), and in the same arm
  // configuration the gripper closed on the part, holding it: the arm, the gripper and the held
  // part touch nothing but the table the part rests on (the planner checks the same with the
  // part a millimetre off the table).
  bool worksResting(const GraspCandidate& g, const std::string& part, const Pose& part_pose,
                    double margin) const {
    const Pose at = part_pose * g.gripper_in_part;
    const Vec3 approach = at.linear().col(2);
    if (approach.z() > 0.2) return false;
    const double open = std::min(gripper_.opening_max, g.width + 0.01);
    // Cheap first: the fingertips above the table, before any IK or collision query.
    if (lowestPoint(at, open) < kTableMargin) return false;
    const Pose tool = at * gripper_.mount_pose.inverse();
    const HeldPart held{part, tool.inverse() * part_pose};
    CollisionQuery holding;
    holding.ignore_bodies = {"table"};  // the part rests on it; the open check keeps the rest off
    const auto holds = [&](const Eigen::VectorXd& q) {
      return !world_.check(q, hand_.clampOpening(g.width), held, holding).collision;
    };
    if (!free(at, open, margin, holds)) return false;
    Pose back = at;
    back.translation() -= 0.05 * approach;
    return free(back, open, -1.0);
  }

  // Whether a grasp can work with the part resting on the table at `table_pose` (any turn about
  // the vertical: heights do not change): from above or the side, the fingertips above the
  // table.
  bool clearOfTable(const GraspCandidate& g, const Pose& table_pose) const {
    const Pose at = table_pose * g.gripper_in_part;
    if (at.linear()(2, 2) > 0.2) return false;
    return lowestPoint(at, std::min(gripper_.opening_max, g.width + 0.01)) >= kTableMargin;
  }

  std::vector<int> working(const std::vector<GraspCandidate>& candidates, const Pose& part_pose,
                           double margin) const {
    std::vector<int> out;
    for (size_t i = 0; i < candidates.size(); ++i) {
      if (works(candidates[i], part_pose, margin)) out.push_back(static_cast<int>(i));
    }
    return out;
  }

  // Top-down reach: the gripper pointing straight down with its grip point at `point`.
  bool reachesFromAbove(const Vec3& point, double yaw) const {
    Pose g = Pose::Identity();
    g.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(kPi, Vec3::UnitX()))
                     .toRotationMatrix();
    g.translation() = point - g.linear() * Gripper(gripper_).gripPoint().translation();
    return free(g, gripper_.opening_max, -1.0);
  }

  static constexpr double kStartMargin = 0.003;
  static constexpr double kGoalMargin = 0.003;
  static constexpr double kTableMargin = 0.002;

 private:
  // Lowest point (world z) of the gripper's boxes at `gripper_world`.
  double lowestPoint(const Pose& gripper_world, double open) const {
    double lowest = std::numeric_limits<double>::infinity();
    for (const GripperBox& box : hand_.boxes(open)) {
      const Pose pose = gripper_world * box.pose;
      const Vec3 half = 0.5 * box.size;
      lowest = std::min(
          lowest, pose.translation().z() - pose.linear().row(2).cwiseAbs().transpose().dot(half));
    }
    return lowest;
  }

  // margin < 0: no clearance asked for, only freedom from collision. `also`: a further test of
  // the arm configuration (the same one must pass every test).
  bool free(const Pose& gripper_world, double open, double margin,
            const std::function<bool(const Eigen::VectorXd&)>& also = nullptr) const {
    const Pose tool = gripper_world * gripper_.mount_pose.inverse();
    IkSolutions ik;
    cell_.ik->solve(tool, ik);
    if (!ik.ok()) return false;
    CollisionQuery fast;
    CollisionQuery table;
    table.self = false;
    table.want_clearance = true;
    table.clearance_limit = kTableMargin + 0.0005;
    table.ignore_bodies = {"pedestal"};  // the arm's base stands on it
    CollisionQuery others = table;
    others.clearance_limit = std::max(margin, 0.0) + 0.0005;
    others.ignore_bodies.push_back("table");
    const bool clearance = margin >= 0.0;
    const size_t tries = std::min<size_t>(ik.solutions.size(), 16);
    for (size_t k = 0; k < tries; ++k) {
      const Eigen::VectorXd q(ik.solutions[k]);
      if (world_.check(q, open, std::nullopt, fast).collision) continue;
      if (clearance && (world_.check(q, open, std::nullopt, table).clearance < kTableMargin ||
                        world_.check(q, open, std::nullopt, others).clearance < margin)) {
        continue;
      }
      if (also && !also(q)) continue;
      return true;
    }
    return false;
  }

  const ArmCell& cell_;
  CollisionWorld world_;
  GripperSpec gripper_;
  Gripper hand_;
};

}  // namespace

// ---- parts ----------------------------------------------------------------------------------

namespace {

struct PartShape {
  PolyhedronPtr shape;
  std::string kind;  // box, extruded, L, T, U, stepped, prism
  std::string text;
};

Polygon2 regularPolygon(int n, double apothem) {
  // A side flat on v = 0.
  const double radius = apothem / std::cos(kPi / n);
  Polygon2 p;
  for (int k = 0; k < n; ++k) {
    const double a = -kPi / 2 + kPi / n + 2 * kPi * k / n;
    p.emplace_back(radius * std::cos(a), apothem + radius * std::sin(a));
  }
  return p;
}

// A rectangle W x D with some corners chamfered and perhaps a notch in its top side.
Polygon2 chamferedProfile(Rng& rng, double w, double d, std::string* text) {
  const Vec2 corners[4] = {{0, 0}, {w, 0}, {w, d}, {0, d}};
  double c[4];
  for (double& k : c) k = rng.chance(0.6) ? rng.uniform(0.003, 0.22 * std::min(w, d)) : 0.0;
  Polygon2 p;
  for (int k = 0; k < 4; ++k) {
    const Vec2& at = corners[k];
    const Vec2 in = (at - corners[(k + 3) % 4]).normalized();
    const Vec2 out = (corners[(k + 1) % 4] - at).normalized();
    if (c[k] > 0.0) {
      p.push_back(at - c[k] * in);
      p.push_back(at + c[k] * out);
    } else {
      p.push_back(at);
    }
    if (k != 2) continue;
    // The notch: in the top side (run from x = w to x = 0), between the chamfers, leaving
    // straight runs either side.
    const double left = c[3] + 0.008, right = w - c[2] - 0.008;
    if (rng.chance(0.5) && right - left > 0.02) {
      const double nw = rng.uniform(0.008, std::min(0.018, 0.6 * (right - left)));
      const double nx = rng.uniform(left, right - nw);
      const double nd = rng.uniform(0.004, 0.25 * d);
      p.emplace_back(nx + nw, d);
      p.emplace_back(nx + nw, d - nd);
      p.emplace_back(nx, d - nd);
      p.emplace_back(nx, d);
      *text += ", a notch " + millimetres(nw, 1) + " x " + millimetres(nd, 1);
    }
  }
  return p;
}

PartShape makePart(Rng& rng, const std::string& kind) {
  PartShape out;
  out.kind = kind;
  const bool side = rng.chance(0.5);
  std::ostringstream text;
  Polyhedron shape;
  if (kind == "box") {
    const Vec3 size(rng.uniform(0.025, 0.06), rng.uniform(0.025, 0.06), rng.uniform(0.022, 0.055));
    shape = boxOnTable(size);
    text << "box " << millimetres(size.x(), 1) << " x " << millimetres(size.y(), 1) << " x "
         << millimetres(size.z(), 1);
  } else if (kind == "extruded") {
    const double w = rng.uniform(0.032, 0.06);
    const double d = side ? rng.uniform(0.022, 0.05) : rng.uniform(0.032, 0.06);
    const double depth = side ? rng.uniform(0.03, 0.06) : rng.uniform(0.022, 0.05);
    std::string extra;
    const Polygon2 profile = chamferedProfile(rng, w, d, &extra);
    shape = profileSolid(profile, depth, side);
    text << "extruded chamfered profile " << millimetres(w, 1) << " x " << millimetres(d, 1)
         << extra << ", " << millimetres(depth, 1) << (side ? " long, on its side" : " high");
  } else if (kind == "L") {
    const double w = rng.uniform(0.035, 0.065), d = rng.uniform(0.03, 0.06);
    const double t1 = rng.uniform(0.012, 0.45 * w), t2 = rng.uniform(0.012, 0.45 * d);
    const Polygon2 profile = {{0, 0}, {w, 0}, {w, t2}, {t1, t2}, {t1, d}, {0, d}};
    const double depth = side ? rng.uniform(0.03, 0.055) : rng.uniform(0.022, 0.05);
    shape = profileSolid(profile, depth, side);
    text << "L profile " << millimetres(w, 1) << " x " << millimetres(d, 1) << " (legs "
         << millimetres(t1, 1) << ", " << millimetres(t2, 1) << "), " << millimetres(depth, 1)
         << (side ? " long" : " high");
  } else if (kind == "T") {
    const double w = rng.uniform(0.04, 0.065), d = rng.uniform(0.03, 0.055);
    const double ws = rng.uniform(0.016, 0.5 * w), tb = rng.uniform(0.01, 0.45 * d);
    const double s0 = 0.5 * (w - ws), s1 = 0.5 * (w + ws);
    const Polygon2 profile = {{s0, 0}, {s1, 0}, {s1, d - tb}, {w, d - tb},
                              {w, d},  {0, d},  {0, d - tb},  {s0, d - tb}};
    const double depth = side ? rng.uniform(0.03, 0.055) : rng.uniform(0.022, 0.05);
    shape = profileSolid(profile, depth, side);
    text << "T profile " << millimetres(w, 1) << " x " << millimetres(d, 1) << " (stem "
         << millimetres(ws, 1) << ", bar " << millimetres(tb, 1) << "), " << millimetres(depth, 1)
         << (side ? " long" : " high");
  } else if (kind == "U") {
    const double w = rng.uniform(0.04, 0.065), d = rng.uniform(0.03, 0.055);
    const double t = rng.uniform(0.009, 0.25 * w), tb = rng.uniform(0.008, 0.4 * d);
    const Polygon2 profile = {{0, 0},      {w, 0},  {w, d}, {w - t, d},
                              {w - t, tb}, {t, tb}, {t, d}, {0, d}};
    const double depth = side ? rng.uniform(0.03, 0.055) : rng.uniform(0.022, 0.05);
    shape = profileSolid(profile, depth, side);
    text << "U profile " << millimetres(w, 1) << " x " << millimetres(d, 1) << " (walls "
         << millimetres(t, 1) << ", base " << millimetres(tb, 1) << "), " << millimetres(depth, 1)
         << (side ? " long" : " high");
  } else if (kind == "stepped") {
    const double w = rng.uniform(0.045, 0.065), d = rng.uniform(0.028, 0.05);
    const double x1 = rng.uniform(0.3, 0.42) * w, x2 = rng.uniform(0.6, 0.75) * w;
    const double h1 = std::max(0.008, rng.uniform(0.3, 0.42) * d);
    const double h2 = rng.uniform(0.62, 0.8) * d;
    const Polygon2 profile = {{0, 0},   {w, 0},   {w, h1}, {x2, h1},
                              {x2, h2}, {x1, h2}, {x1, d}, {0, d}};
    const double depth = side ? rng.uniform(0.03, 0.055) : rng.uniform(0.022, 0.05);
    shape = profileSolid(profile, depth, side);
    text << "stepped profile " << millimetres(w, 1) << " x " << millimetres(d, 1)
         << " (two steps), " << millimetres(depth, 1) << (side ? " long" : " high");
  } else {  // prism
    const int n = rng.pick(std::vector<int>{3, 6, 8});
    const bool lying = n == 3 || side;
    double across = rng.uniform(0.03, 0.055);
    if (n == 3)
      across = rng.uniform(0.032, 0.05);  // the triangle's apothem is a third of its height
    const Polygon2 profile = regularPolygon(n, n == 3 ? across / 3.0 : across / 2.0);
    const double depth = lying ? rng.uniform(0.03, 0.06) : rng.uniform(0.022, 0.05);
    shape = profileSolid(profile, depth, lying);
    text << n << "-sided prism " << millimetres(across, 1) << (n == 3 ? " high" : " across flats")
         << ", " << millimetres(depth, 1) << (lying ? " long, its axis level" : " high");
  }
  out.shape = std::make_shared<const Polyhedron>(std::move(shape));
  out.text = text.str();
  return out;
}

}  // namespace

// ---- fixtures -------------------------------------------------------------------------------

namespace {

// B in its own frame (resting on z = 0), where A goes in it, and the relations that say so.
struct FixtureSpec {
  PolyhedronPtr shape;
  std::string kind;  // plate, wall, slot, step, hole, channel
  Pose a_in_b = Pose::Identity();
  std::vector<Relation> relations;
  std::optional<Pose> reference;
  std::string text;
};

struct Extents {
  double xp = 0, xm = 0, yp = 0, ym = 0, zp = 0, zm = 0;  // beyond A's origin along +-x...
  double width() const { return xp + xm; }
  double length() const { return yp + ym; }
  double height() const { return zp + zm; }
};

Extents extentsOf(const Polyhedron& a, const Eigen::Matrix3d& r) {
  Extents e;
  e.xp = extent(a, r, Vec3::UnitX());
  e.xm = extent(a, r, -Vec3::UnitX());
  e.yp = extent(a, r, Vec3::UnitY());
  e.ym = extent(a, r, -Vec3::UnitY());
  e.zp = extent(a, r, Vec3::UnitZ());
  e.zm = extent(a, r, -Vec3::UnitZ());
  return e;
}

// What the goal orientation needs of A's faces, in B's frame directions.
struct GoalFaces {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  int bottom = -1, wall = -1, end = -1, side = -1, wall_y = -1;
};

std::optional<GoalFaces> goalFaces(Rng& rng, const Polyhedron& a, const Eigen::Matrix3d& rest,
                                   const std::vector<double>& yaws, bool need_wall, bool need_side,
                                   bool need_corner) {
  std::vector<double> order = yaws;
  std::shuffle(order.begin(), order.end(), std::mt19937_64(rng.integer(0, 1 << 30)));
  for (double yaw : order) {
    GoalFaces g;
    g.rotation = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix() * rest;
    const Eigen::Matrix3d rt = g.rotation.transpose();
    g.bottom = supportingFace(a, rt * -Vec3::UnitZ(), 1.5e-4);
    if (g.bottom < 0) continue;
    if (need_corner) {
      // The peg: its -x and -y sides against the hole's walls.
      g.wall = supportingFace(a, rt * -Vec3::UnitX(), 1.0e-4);
      g.wall_y = supportingFace(a, rt * -Vec3::UnitY(), 1.0e-4);
      if (g.wall < 0 || g.wall_y < 0) continue;
    } else if (need_wall) {
      g.wall = supportingFace(a, rt * Vec3::UnitX(), 1.5e-4);
      if (g.wall < 0) continue;
    }
    g.end = supportingFace(a, rt * Vec3::UnitY(), 1.0e-4);
    if (need_side) {
      // Any face of A whose normal goes to a horizontal axis of B: parallel to B's side.
      double best = 0.0;
      for (const Face& f : a.faces()) {
        const Vec3 n = g.rotation * f.normal;
        if (std::abs(n.z()) > 1e-9 || (std::abs(n.x()) < 1 - 1e-9 && std::abs(n.y()) < 1 - 1e-9))
          continue;
        if (f.area > best) {
          best = f.area;
          g.side = f.index;
        }
      }
      if (g.side < 0) continue;
    }
    return g;
  }
  return std::nullopt;
}

// A side profile (u across, v up) of B extruded `length` along y, centred.
PolyhedronPtr profileFixture(const Polygon2& profile, double length) {
  return std::make_shared<const Polyhedron>(profileSolid(profile, length, true));
}

// Where along B's length (y) A goes: flush with B's +y end (a coplanar relation) or somewhere
// along it (the step's reference keeps that free translation).
void placeAlong(Rng& rng, const Polyhedron& a, const GoalFaces& g, const Polyhedron& b,
                double length, const Extents& e, Vec3* t, FixtureSpec* f) {
  if (g.end >= 0 && rng.chance(0.5)) {
    t->y() = 0.5 * length - e.yp;
    const int b_end = faceThrough(b, Vec3::UnitY(), Vec3(0, 0.5 * length, 0));
    f->relations.push_back(relation(RelationType::Coplanar, a, g.end, b, b_end));
  } else {
    const double lo = -0.5 * length + e.ym + 0.005, hi = 0.5 * length - e.yp - 0.005;
    t->y() = hi > lo ? rng.uniform(lo, hi) : 0.5 * (lo + hi);
  }
}

// The channel's goal: A lying on its -x face, its y faces across the channel, z along it.
Eigen::Matrix3d channelRest() {
  Eigen::Matrix3d r;
  r << 0, 1, 0,  //
      0, 0, 1,   //
      1, 0, 0;
  return r;
}

std::optional<FixtureSpec> makeFixture(Rng& rng, const std::string& kind, const Polyhedron& a,
                                       bool sunk = false) {
  const std::vector<double> four = {0.0, kPi / 2, kPi, 1.5 * kPi};
  FixtureSpec f;
  f.kind = kind;
  const double floor = rng.uniform(0.008, 0.015);
  std::ostringstream text;
  if (kind == "plate") {
    const auto g = goalFaces(rng, a, Eigen::Matrix3d::Identity(), four, false, true, false);
    if (!g) return std::nullopt;
    const Extents e = extentsOf(a, g->rotation);
    const double w = e.width() + rng.uniform(0.02, 0.06), l = e.length() + rng.uniform(0.02, 0.06);
    f.shape = std::make_shared<const Polyhedron>(boxOnTable(Vec3(w, l, floor)));
    const Vec3 t(rng.uniform(-0.5 * w + e.xm + 0.005, 0.5 * w - e.xp - 0.005),
                 rng.uniform(-0.5 * l + e.ym + 0.005, 0.5 * l - e.yp - 0.005), floor + e.zm);
    f.a_in_b = translation(t) * Pose(g->rotation);
    const Polyhedron& b = *f.shape;
    f.relations.push_back(relation(RelationType::Against, a, g->bottom, b,
                                   faceThrough(b, Vec3::UnitZ(), Vec3(0, 0, floor))));
    const Vec3 side_dir = g->rotation * a.faces()[static_cast<size_t>(g->side)].normal;
    f.relations.push_back(
        relation(RelationType::Parallel, a, g->side, b, supportingFace(b, side_dir), Sense::Same));
    f.reference = f.a_in_b;
    text << "plate " << millimetres(w, 1) << " x " << millimetres(l, 1) << " x "
         << millimetres(floor, 1);
  } else if (kind == "wall" || kind == "slot" || kind == "step" || kind == "channel") {
    const bool channel = kind == "channel";
    const Eigen::Matrix3d rest = channel ? channelRest() : Eigen::Matrix3d::Identity();
    const auto g =
        goalFaces(rng, a, rest, channel ? std::vector<double>{0.0, kPi} : four, true, false, false);
    if (!g) return std::nullopt;
    const Extents e = extentsOf(a, g->rotation);
    const double tw = rng.uniform(0.008, 0.015);
    const double length = e.length() + (kind == "slot" || channel ? rng.uniform(0.045, 0.08)
                                                                  : rng.uniform(0.03, 0.07));
    Polygon2 profile;
    double wall_x = 0.0, w = 0.0;
    if (kind == "wall") {
      const double hw = rng.uniform(0.008, 0.02);
      w = e.width() + tw + rng.uniform(0.02, 0.05);
      wall_x = 0.5 * w - tw;
      profile = {{-0.5 * w, 0},        {0.5 * w, 0},    {0.5 * w, floor + hw},
                 {wall_x, floor + hw}, {wall_x, floor}, {-0.5 * w, floor}};
      text << "wall fixture: plate " << millimetres(floor, 1) << ", wall " << millimetres(hw, 1)
           << " high";
    } else if (kind == "step") {
      const double lower = e.width() + rng.uniform(0.02, 0.04);
      const double w1 = rng.uniform(0.02, 0.035), w2 = rng.uniform(0.02, 0.035);
      const double h1 = rng.uniform(0.008, 0.018), h2 = h1 + rng.uniform(0.008, 0.015);
      w = lower + w1 + w2;
      wall_x = -0.5 * w + lower;
      profile = {{-0.5 * w, 0},
                 {0.5 * w, 0},
                 {0.5 * w, floor + h2},
                 {wall_x + w1, floor + h2},
                 {wall_x + w1, floor + h1},
                 {wall_x, floor + h1},
                 {wall_x, floor},
                 {-0.5 * w, floor}};
      text << "stepped base: steps " << millimetres(h1, 1) << " and " << millimetres(h2, 1)
           << " high";
    } else {
      const double clearance = rng.uniform(0.0, 0.0005);
      const double hw =
          channel ? e.height() + rng.uniform(0.003, 0.006) : rng.uniform(0.008, 0.018);
      const double slot = e.width() + clearance;
      w = slot + 2 * tw;
      wall_x = 0.5 * w - tw;
      profile = {{-0.5 * w, 0},   {0.5 * w, 0},     {0.5 * w, floor + hw}, {wall_x, floor + hw},
                 {wall_x, floor}, {-wall_x, floor}, {-wall_x, floor + hw}, {-0.5 * w, floor + hw}};
      text << (channel ? "channel" : "slot") << " " << millimetres(slot, 1) << " wide ("
           << millimetres(clearance, 1) << " clearance), walls " << millimetres(hw, 1) << " high";
    }
    f.shape = profileFixture(profile, length);
    const Polyhedron& b = *f.shape;
    Vec3 t(wall_x - e.xp, 0.0, floor + e.zm);
    f.relations.push_back(relation(RelationType::Against, a, g->bottom, b,
                                   faceThrough(b, Vec3::UnitZ(), Vec3(0, 0, floor))));
    f.relations.push_back(relation(RelationType::Against, a, g->wall, b,
                                   faceThrough(b, -Vec3::UnitX(), Vec3(wall_x, 0, floor))));
    placeAlong(rng, a, *g, b, length, e, &t, &f);
    f.a_in_b = translation(t) * Pose(g->rotation);
    const bool flush = f.relations.size() == 3;
    if (!flush) f.reference = f.a_in_b;
    text << ", " << millimetres(length, 1) << " long" << (flush ? ", A flush with its end" : "");
  } else if (kind == "hole") {
    const auto g = goalFaces(rng, a, Eigen::Matrix3d::Identity(), four, false, false, true);
    if (!g) return std::nullopt;
    const Extents e = extentsOf(a, g->rotation);
    const double clearance = sunk ? rng.uniform(0.0002, 0.0005) : rng.uniform(0.0, 0.0005);
    const double sx = e.width() + clearance, sy = e.length() + clearance;
    const double depth =
        sunk ? e.height() + rng.uniform(0.0, 0.002) : std::min(0.015, e.height() - 0.03);
    if (depth < 0.006) return std::nullopt;
    const double h = depth + rng.uniform(0.008, 0.015);
    const double w = std::max(sx, sy) + rng.uniform(0.04, 0.07);
    const double ox = rng.uniform(-0.005, 0.005), oy = rng.uniform(-0.005, 0.005);
    const double x0 = ox - 0.5 * sx, y0 = oy - 0.5 * sy;
    f.shape =
        std::make_shared<const Polyhedron>(pocketBlock(w, w, h, x0, x0 + sx, y0, y0 + sy, depth));
    const Polyhedron& b = *f.shape;
    const double zf = h - depth;
    f.a_in_b = translation(Vec3(x0 + e.xm, y0 + e.ym, zf + e.zm)) * Pose(g->rotation);
    f.relations.push_back(relation(RelationType::Against, a, g->bottom, b,
                                   faceThrough(b, Vec3::UnitZ(), Vec3(ox, oy, zf))));
    f.relations.push_back(relation(RelationType::Against, a, g->wall, b,
                                   faceThrough(b, Vec3::UnitX(), Vec3(x0, oy, zf))));
    f.relations.push_back(relation(RelationType::Against, a, g->wall_y, b,
                                   faceThrough(b, Vec3::UnitY(), Vec3(ox, y0, zf))));
    text << "block with a square hole " << millimetres(sx, 1) << " x " << millimetres(sy, 1) << " ("
         << millimetres(clearance, 1) << " clearance), " << millimetres(depth, 1) << " deep";
  } else {
    return std::nullopt;
  }
  for (const Relation& r : f.relations) {
    if (r.a.normal.norm() < 0.5 || r.b.normal.norm() < 0.5) return std::nullopt;
  }
  f.text = text.str() + f.text;
  return f;
}

}  // namespace

// ---- building one task ----------------------------------------------------------------------

namespace {

constexpr int kFineRotations = 24;      // grasps turned every 15 degrees for a regrasp witness
constexpr double kSeenPadding = 0.006;  // OccupancyOptions::padding: the planner's margin
constexpr double kFar = 40.0;           // where unused witness boxes wait (m)

// What a task is made of; the schedule in TaskGenerator::generate picks one per index.
struct Recipe {
  std::string kind;                   // names the task
  std::vector<std::string> parts;     // part kinds to choose from
  std::vector<std::string> fixtures;  // fixture kinds to choose from
  bool lying = false;                 // A starts on a random stable side
  std::string pattern;                // "", "peg", "channel1", "channel2", "two_step"
  std::string unsolvable;  // "", "reach", "blocked", "too_wide", "outside_v_area", "regrasp_area"
};

// Where a part is put down in a regrasp witness and the grasps (indices into its candidates)
// that put it down there and pick it up again.
struct Rest {
  int placement = -1;  // index in computePlacements
  double phi = 0.0;
  Pose pose = Pose::Identity();
  int put_down = -1, pick_up = -1;
};

// One part of the task and what is known about grasping it.
struct PartState {
  std::string name;
  PartShape part;
  Pose start = Pose::Identity();
  Pose goal = Pose::Identity();
  Placement start_placement;
  bool lying = false;
  std::vector<Relation> relations;
  std::optional<Pose> reference;
  std::vector<GraspCandidate> candidates;
  std::vector<int> at_start, at_goal, common;  // indices of candidates that work
  bool need_common = true;                     // the task is built to be done without a regrasp
  bool need_goal = true;                       // some grasp must work at the goal
  // No grasp in common: the regrasp witness, put-downs in order (the first put down with a
  // grasp of at_start, the last picked up with one of at_goal).
  std::vector<Rest> rests;
};

// The motions of a part (its frame) that put its surface within `tolerance` of itself, the
// identity left out: of the 24 turns that map the axes of its bounding box onto themselves,
// about the box's centre (the generator's parts are built square to their frame). Exact
// symmetries and near ones (a block 42.3 x 42.2 mm across, a chamfer 2 mm larger on one side)
// alike: the truth check accepts a final pose through any of them (the range finder cannot
// tell them), so a task built to need a regrasp must need it through every one.
std::vector<Pose> nearSymmetries(const Polyhedron& shape, double tolerance) {
  std::vector<Pose> out;
  const Vec3 centre = shape.bounds().center();
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (b == a) continue;
      for (int sa = -1; sa <= 1; sa += 2) {
        for (int sb = -1; sb <= 1; sb += 2) {
          Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
          r(a, 0) = sa;
          r(b, 1) = sb;
          r.col(2) = r.col(0).cross(r.col(1));
          if (r.isIdentity(1e-12)) continue;
          Pose t = Pose::Identity();
          t.linear() = r;
          t.translation() = centre - r * centre;
          if (surfaceDeviation(shape, t, 0.0015) <= tolerance) out.push_back(t);
        }
      }
    }
  }
  return out;
}

struct ClutterSlot {
  std::string type;  // near_a, path, goal
  Vec3 size = Vec3::Zero();
  Pose pose = Pose::Identity();
  bool placed = false;
};

Body meshBody(const std::string& task, const std::string& name, BodyRole role,
              const PolyhedronPtr& shape, const Pose& pose, const Vec3& color) {
  Body b;
  b.name = name;
  b.role = role;
  b.shape.kind = Shape::Kind::Mesh;
  b.shape.mesh = task + "." + name + ".stl";
  // No file behind it until writeGeneratedTask: the name only tells the meshes apart.
  b.shape.mesh_resolved = "generated:" + task + "/" + name;
  b.pose = pose;
  b.color = color;
  b.geometry = shape;
  return b;
}

Polygon2 rectangle(const Vec3& size, const Pose& pose) {
  Polygon2 p;
  for (const Vec2& c : {Vec2(-1, -1), Vec2(1, -1), Vec2(1, 1), Vec2(-1, 1)}) {
    p.push_back((pose * Vec3(0.5 * size.x() * c.x(), 0.5 * size.y() * c.y(), 0)).head<2>());
  }
  return p;
}

std::vector<Vec3> boxCorners(const Vec3& size, const Pose& pose) {
  std::vector<Vec3> out;
  for (int k = 0; k < 8; ++k) {
    const Vec3 c((k & 1 ? 0.5 : -0.5) * size.x(), (k & 2 ? 0.5 : -0.5) * size.y(),
                 (k & 4 ? 0.5 : -0.5) * size.z());
    out.push_back(pose * c);
  }
  return out;
}

class Builder {
 public:
  Builder(const ArmCell& cell, Rng& rng, std::string name)
      : cell_(cell), rng_(rng), name_(std::move(name)) {}

  std::optional<GeneratedTask> build(const Recipe& recipe);

 private:
  bool makeParts(const Recipe& r);
  bool placeFixture(const Recipe& r);
  bool placeStarts(const Recipe& r);
  bool witness(const Recipe& r, Witness& w);
  int regraspWitness(PartState& s, int max_regrasps, Witness& w) const;
  bool chainWorks(const PartState& s, Witness& w) const;
  bool recheck(Witness& w);
  void keepWorking(Witness& w);
  void placeClutter(const Recipe& r, Witness& w);
  bool verify(const GeneratedTask& t) const;
  Polygon2 pedestalFootprint() const;
  void setClutter(Witness& w, size_t k, const Pose& pose) const;

  const ArmCell& cell_;
  Rng& rng_;
  std::string name_;
  Scene scene_;
  std::vector<PartState> parts_;
  std::optional<FixtureSpec> fixture_;
  Pose fixture_pose_ = Pose::Identity();
  std::optional<std::pair<Vec3, Pose>> start_wall_;
  std::vector<ClutterSlot> clutter_;
  std::string text_;
};

Polygon2 Builder::pedestalFootprint() const {
  const Vec3& b = cell_.base.translation();
  const double h = 0.5 * cell_.pedestal.x();
  return {{b.x() - h, b.y() - h},
          {b.x() + h, b.y() - h},
          {b.x() + h, b.y() + h},
          {b.x() - h, b.y() + h}};
}

bool Builder::makeParts(const Recipe& r) {
  const int count = r.pattern == "two_step" ? 2 : 1;
  std::vector<std::string> kinds = r.parts;
  for (int k = 0; k < count; ++k) {
    PartState s;
    s.name = count == 1 ? "A" : "A" + std::to_string(k + 1);
    if (r.pattern == "peg" || r.unsolvable == "blocked") {
      const double side = rng_.uniform(0.02, 0.035);
      const double h =
          r.unsolvable == "blocked" ? rng_.uniform(0.025, 0.045) : rng_.uniform(0.045, 0.06);
      s.part.shape = std::make_shared<const Polyhedron>(boxOnTable(Vec3(side, side, h)));
      s.part.kind = "box";
      s.part.text = "square peg " + millimetres(side, 1) + " x " + millimetres(side, 1) + ", " +
                    millimetres(h, 1) + " high";
    } else if (r.pattern == "channel1" || r.pattern == "channel2" ||
               r.unsolvable == "regrasp_area") {
      // The bundled regrasp blocks, varied: block_1 (one regrasp) and block_2 (two, with a
      // wall by its long sides at the start and a low regrasp area).
      const bool two = r.pattern == "channel2";
      const Vec3 size = two ? Vec3(rng_.uniform(0.036, 0.042), rng_.uniform(0.063, 0.068),
                                   rng_.uniform(0.042, 0.048))
                            : Vec3(rng_.uniform(0.035, 0.045), rng_.uniform(0.045, 0.055),
                                   rng_.uniform(0.04, 0.05));
      s.part.shape = std::make_shared<const Polyhedron>(boxOnTable(size));
      s.part.kind = "box";
      s.part.text = "block " + millimetres(size.x(), 1) + " x " + millimetres(size.y(), 1) + " x " +
                    millimetres(size.z(), 1);
    } else if (r.unsolvable == "too_wide") {
      const Vec3 size(rng_.uniform(0.085, 0.1), rng_.uniform(0.085, 0.1), rng_.uniform(0.085, 0.1));
      s.part.shape = std::make_shared<const Polyhedron>(boxOnTable(size));
      s.part.kind = "box";
      s.part.text = "block " + millimetres(size.x(), 1) + " x " + millimetres(size.y(), 1) + " x " +
                    millimetres(size.z(), 1) + ", wider than the gripper opens every way";
    } else {
      const std::string kind = rng_.pick(kinds);
      // Two parts of one task differ in kind, so the localizer is not asked to tell twins apart.
      kinds.erase(std::remove(kinds.begin(), kinds.end(), kind), kinds.end());
      if (kinds.empty()) kinds = r.parts;
      s.part = makePart(rng_, kind);
    }
    const Polyhedron& shape = *s.part.shape;
    if (!shape.isClosed() || !(shape.volume() > 0)) return false;
    if (shape.bounds().sizes().z() < 0.02 - 1e-9) return false;
    std::vector<Placement> placements;
    try {
      placements = computePlacements(shape, s.name);
    } catch (const InputError&) {
      return false;
    }
    std::vector<Placement> sides;
    bool natural = false;
    for (const Placement& p : placements) {
      if (!p.stable || p.margin < 0.003) continue;
      if (p.normal.z() < -1.0 + 1e-9) {
        natural = true;
        s.start_placement = p;
      } else {
        // Another side to start on, if the part is still 2 cm high on it.
        double top = 0.0;
        const Pose on = p.onTable(0.0);
        for (const Vec3& v : shape.vertices()) top = std::max(top, (on * v).z());
        if (top >= 0.02) sides.push_back(p);
      }
    }
    if (!natural) return false;
    s.lying = r.lying;
    if (r.lying) {
      if (sides.empty()) return false;
      s.start_placement = rng_.pick(sides);
    }
    s.candidates = graspCandidates(shape, bundledGripper());
    parts_.push_back(std::move(s));
  }
  return true;
}

bool Builder::placeFixture(const Recipe& r) {
  std::string kind;
  if (r.pattern == "peg" || r.unsolvable == "blocked") {
    kind = "hole";
  } else if (r.pattern == "channel1" || r.pattern == "channel2" || r.unsolvable == "regrasp_area") {
    kind = "channel";
  } else if (r.pattern == "two_step") {
    kind = "tray";
  } else {
    kind = rng_.pick(r.fixtures);
  }
  if (kind == "tray") {
    // Both parts on one plate, side by side along x with room for the fingers between them.
    const Polyhedron& a1 = *parts_[0].part.shape;
    const Polyhedron& a2 = *parts_[1].part.shape;
    const std::vector<double> four = {0.0, kPi / 2, kPi, 1.5 * kPi};
    const auto g1 = goalFaces(rng_, a1, Eigen::Matrix3d::Identity(), four, false, true, false);
    const auto g2 = goalFaces(rng_, a2, Eigen::Matrix3d::Identity(), four, false, true, false);
    if (!g1 || !g2) return false;
    const Extents e1 = extentsOf(a1, g1->rotation), e2 = extentsOf(a2, g2->rotation);
    const double floor = rng_.uniform(0.006, 0.012), between = rng_.uniform(0.045, 0.065);
    const double margin = rng_.uniform(0.015, 0.03);
    const double w = e1.width() + e2.width() + between + 2 * margin;
    const double l = std::max(e1.length(), e2.length()) + 2 * margin;
    FixtureSpec f;
    f.kind = "tray";
    f.shape = std::make_shared<const Polyhedron>(boxOnTable(Vec3(w, l, floor)));
    const Polyhedron& b = *f.shape;
    const double x1 = -0.5 * w + margin + e1.xm;
    const double x2 = x1 + e1.xp + between + e2.xm;
    const Pose t1 =
        translation(Vec3(x1,
                         rng_.uniform(-0.5 * l + margin + e1.ym, 0.5 * l - margin - e1.yp + 1e-9),
                         floor + e1.zm)) *
        Pose(g1->rotation);
    const Pose t2 =
        translation(Vec3(x2,
                         rng_.uniform(-0.5 * l + margin + e2.ym, 0.5 * l - margin - e2.yp + 1e-9),
                         floor + e2.zm)) *
        Pose(g2->rotation);
    const int top = faceThrough(b, Vec3::UnitZ(), Vec3(0, 0, floor));
    for (int k = 0; k < 2; ++k) {
      PartState& s = parts_[static_cast<size_t>(k)];
      const GoalFaces& g = k == 0 ? *g1 : *g2;
      const Polyhedron& a = *s.part.shape;
      s.relations = {
          relation(RelationType::Against, a, g.bottom, b, top),
          relation(RelationType::Parallel, a, g.side, b,
                   supportingFace(b, g.rotation * a.faces()[static_cast<size_t>(g.side)].normal),
                   Sense::Same)};
      s.reference = k == 0 ? t1 : t2;
    }
    f.a_in_b = t1;
    f.text = "tray " + millimetres(w, 1) + " x " + millimetres(l, 1) + ", the parts " +
             millimetres(between, 1) + " apart";
    fixture_ = f;
  } else {
    fixture_ = makeFixture(rng_, kind, *parts_[0].part.shape, r.unsolvable == "blocked");
    if (!fixture_) return false;
    parts_[0].relations = fixture_->relations;
    parts_[0].reference = fixture_->reference;
  }
  // Where B stands: outside the V-area, in the range finder's view (clutter near the goal must
  // be seen to be avoided), clear of the regrasp area and the pedestal; for an unreachable goal,
  // beyond the arm's reach.
  const bool far = r.unsolvable == "reach";
  const CameraModel camera = CameraModel::fromRangeFinder(rangeFinderAt(cell_.camera));
  const Polygon2 pedestal = pedestalFootprint();
  for (int attempt = 0; attempt < 80; ++attempt) {
    Pose pose;
    if (far) {
      const Vec3& root = cell_.base.translation();
      const double dz = root.z() - 0.03;
      const double need = cell_.reach + 0.12;
      const double horizontal = std::sqrt(std::max(0.0, need * need - dz * dz)) + 0.05;
      const double angle = rng_.uniform(-0.5, 0.5);
      pose = yawPose(root.x() + horizontal * std::cos(angle),
                     root.y() + horizontal * std::sin(angle), 0.0, rng_.uniform(-kPi, kPi));
    } else {
      const AxisBox& g = cell_.goal_region;
      pose = yawPose(rng_.uniform(g.min.x(), g.max.x()), rng_.uniform(g.min.y(), g.max.y()), 0.0,
                     rng_.uniform(-kPi, kPi));
    }
    const Polygon2 fp = footprint(*fixture_->shape, pose);
    if (!inside(fp, cell_.table, 0.03)) continue;
    if (gap(fp, boxFootprint(cell_.v_area)) < 0.02) continue;
    if (gap(fp, boxFootprint(cell_.regrasp_area)) < 0.04) continue;
    if (gap(fp, pedestal) < 0.05) continue;
    if (!far && !inView(camera, worldVertices(*fixture_->shape, pose), 12)) continue;
    fixture_pose_ = pose;
    if (r.pattern == "two_step") {
      for (PartState& s : parts_) s.goal = pose * *s.reference;
    } else {
      parts_[0].goal = pose * fixture_->a_in_b;
    }
    text_ = fixture_->text;
    return true;
  }
  return false;
}

bool Builder::placeStarts(const Recipe& r) {
  const CameraModel camera = CameraModel::fromRangeFinder(rangeFinderAt(cell_.camera));
  const Polygon2 pedestal = pedestalFootprint();
  const Polygon2 fixture = footprint(*fixture_->shape, fixture_pose_);
  const Polygon2 v_area = boxFootprint(cell_.v_area);
  std::vector<Polygon2> taken;
  for (PartState& s : parts_) {
    const Polyhedron& shape = *s.part.shape;
    bool placed = false;
    for (int attempt = 0; attempt < 80 && !placed; ++attempt) {
      const Pose p0 = placementPose(s.start_placement, rng_.uniform(-kPi, kPi), Vec3::Zero());
      Eigen::AlignedBox2d box;
      for (const Vec2& p : footprint(shape, p0)) box.extend(p);
      Vec2 shift;
      if (r.unsolvable == "outside_v_area") {
        const AxisBox& v = cell_.v_area;
        shift = Vec2(rng_.uniform(v.min.x() - 0.16, v.max.x() + 0.16),
                     rng_.uniform(v.min.y() - 0.16, v.max.y() + 0.16)) -
                box.center();
      } else {
        const double m = 0.012;
        const AxisBox& v = cell_.v_area;
        const double x0 = v.min.x() + m - box.min().x(), x1 = v.max.x() - m - box.max().x();
        const double y0 = v.min.y() + m - box.min().y(), y1 = v.max.y() - m - box.max().y();
        if (x1 < x0 || y1 < y0) return false;
        shift = Vec2(rng_.uniform(x0, x1), rng_.uniform(y0, y1));
      }
      const Pose pose = translation(Vec3(shift.x(), shift.y(), 0.0)) * p0;
      const Polygon2 fp = footprint(shape, pose);
      if (r.unsolvable == "outside_v_area") {
        const double d = gap(fp, v_area);
        if (d < 0.03 || d > 0.12) continue;
        if (!inside(fp, cell_.table, 0.05)) continue;
      }
      if (gap(fp, fixture) < 0.06 || gap(fp, pedestal) < 0.06) continue;
      if (gap(fp, boxFootprint(cell_.regrasp_area)) < 0.04) continue;
      bool apart = true;
      for (const Polygon2& t : taken) apart = apart && gap(fp, t) >= 0.06;
      if (!apart) continue;
      if (!inView(camera, worldVertices(shape, pose), 12)) continue;
      s.start = pose;
      taken.push_back(fp);
      placed = true;
    }
    if (!placed) return false;
  }
  if (r.pattern == "channel2") {
    // A wall beside the block's long (y) sides, too close for a finger.
    const PartState& s = parts_[0];
    const Vec3 size(0.1, 0.01, 0.06);
    const double half = extent(*s.part.shape, Eigen::Matrix3d::Identity(), Vec3::UnitY());
    const double g = rng_.uniform(0.003, 0.005);
    Pose wall = s.start;
    wall.translation() +=
        s.start.linear() * Vec3(0, half + g + 0.5 * size.y(), 0) + Vec3(0, 0, 0.5 * size.z());
    const Polygon2 fp = rectangle(size, wall);
    if (gap(fp, fixture) < 0.05 || gap(fp, pedestal) < 0.05 ||
        gap(fp, boxFootprint(cell_.regrasp_area)) < 0.04 || !inside(fp, cell_.table, 0.05)) {
      return false;
    }
    start_wall_ = std::make_pair(size, wall);
    text_ += "; a wall " + millimetres(g, 1) + " from its long side at the start";
  }
  return true;
}

// The witnesses of graspability, with the state of the world each part meets: the parts before
// it at their goals, the others where they start.
bool Builder::witness(const Recipe& r, Witness& w) {
  for (size_t k = 0; k < parts_.size(); ++k) {
    PartState& s = parts_[k];
    for (size_t j = 0; j < parts_.size(); ++j) {
      w.world().setBodyPose(parts_[j].name, j < k ? parts_[j].goal : parts_[j].start);
    }
    s.need_goal = r.unsolvable != "reach" && r.unsolvable != "blocked";
    s.need_common = !s.lying && r.pattern != "channel1" && r.pattern != "channel2" && s.need_goal &&
                    r.unsolvable != "regrasp_area";
    // Which of the candidates work where the part starts and at its goal.
    const auto grade = [&] {
      s.at_start = w.working(s.candidates, s.start, Witness::kStartMargin);
      s.at_goal.clear();
      if (r.unsolvable != "reach") {
        w.world().setBodyPose(s.name, s.goal);
        s.at_goal = w.working(s.candidates, s.goal, Witness::kGoalMargin);
        w.world().setBodyPose(s.name, s.start);
      }
      s.common.clear();
      std::set_intersection(s.at_start.begin(), s.at_start.end(), s.at_goal.begin(),
                            s.at_goal.end(), std::back_inserter(s.common));
    };
    grade();
    if (r.unsolvable == "too_wide") {
      if (!s.candidates.empty()) return false;
      continue;
    }
    if (s.at_start.empty()) return false;
    if (r.unsolvable == "blocked" && !s.at_goal.empty()) return false;
    if (s.need_goal && s.at_goal.empty()) return false;
    if (s.need_common && s.common.empty()) return false;
    const bool needs_regrasp =
        r.pattern == "channel1" || r.pattern == "channel2" || r.unsolvable == "regrasp_area";
    if (needs_regrasp && !s.common.empty()) return false;
    // Nor through a pose of the same solid at the goal (a near-symmetry).
    const auto commonThroughSymmetry = [&] {
      for (const Pose& t : nearSymmetries(*s.part.shape, kSameSolidTolerance)) {
        const Pose goal = s.goal * t;
        w.world().setBodyPose(s.name, goal);
        const std::vector<int> there = w.working(s.candidates, goal, Witness::kGoalMargin);
        w.world().setBodyPose(s.name, s.start);
        for (int i : there) {
          if (std::binary_search(s.at_start.begin(), s.at_start.end(), i)) return true;
        }
      }
      return false;
    };
    if (needs_regrasp && commonThroughSymmetry()) return false;
    // A solvable task without a grasp in common is only known to be solvable once the
    // generator has found the regrasps that join a start grasp to a goal grasp; without them
    // it is drawn again (from the task's own stream: the caller builds anew). The search takes
    // the grasps turned every 15 degrees, not 45: a regrasp mostly needs a grasp that works on
    // two different sides of the part, and those are few (it must come from above or the side
    // on both, the force sensor clear of the table). The regrasp tasks must need as many
    // regrasps as they are built for: one for channel1, two for channel2 (one regrasp, or a
    // grasp in common among the finer grasps, means the block is not as constrained as meant).
    s.rests.clear();
    if (r.unsolvable.empty() && s.common.empty()) {
      s.candidates = graspCandidates(*s.part.shape, bundledGripper(), kFineRotations);
      grade();
      if (s.at_start.empty() || s.at_goal.empty()) return false;
      if (needs_regrasp && (!s.common.empty() || commonThroughSymmetry())) return false;
      if (s.common.empty()) {
        const int found = regraspWitness(s, r.pattern == "channel1" ? 1 : 2, w);
        w.world().setBodyPose(s.name, s.start);
        if (found == 0) return false;
        if (r.pattern == "channel1" && found != 1) return false;
        if (r.pattern == "channel2" && found != 2) return false;
      }
    }
  }
  for (size_t j = 0; j < parts_.size(); ++j) w.world().setBodyPose(parts_[j].name, parts_[j].start);
  return true;
}

namespace {

constexpr int kPhiSamples = 36;       // the planner's 10-degree grid of phi ...
constexpr int kPhiStride = 2;         // ... of which every other sample, 20 degrees apart
constexpr int kRegraspChecks = 2500;  // bound on the hand states tried per part

}  // namespace

// The regrasp witness of a part that no single grasp takes from its start to its goal: the
// fewest put-downs (one, else two when max_regrasps allows) in the regrasp area that join a
// grasp working at the start (at_start) to one working at the goal (at_goal). Each put-down
// rests the part on a stable placement (margin 3 mm, as the start's) at the area's spot, where
// the planner puts parts down, turned by phi every 20 degrees where it stays inside the area; a
// grasp works there by Witness::worksResting. The generator's own grasps and checks, not the
// planner's: what it finds, the planner's search may miss, and the other way round. The first
// witness in a fixed order (placements by decreasing margin, phi, candidates by index), so the
// task stays a function of its seed. Returns the regrasps found (0: none, within
// kRegraspChecks hand states); fills s.rests. Leaves the part's body wherever it was tried.
int Builder::regraspWitness(PartState& s, int max_regrasps, Witness& w) const {
  s.rests.clear();
  const Polyhedron& shape = *s.part.shape;
  const AxisBox& area = scene_.regrasp_area;
  const Vec3 spot = regraspSpot(area);
  std::vector<Placement> placements;
  try {
    placements = stablePlacements(shape, s.name);
  } catch (const InputError&) {
    return 0;
  }
  const Polyhedron hull = shape.convexHull();
  struct Spot {
    Rest rest;
    std::vector<char> usable;  // per candidate: clear of the table on this placement
  };
  std::vector<Spot> spots;
  for (const Placement& p : placements) {
    if (p.margin < 0.003) continue;
    const std::vector<char> fits = fittingPhis(p, hull.vertices(), area, spot, kPhiSamples, 0.001);
    std::vector<char> usable(s.candidates.size(), 0);
    const Pose on_table = p.onTable(0.0);
    for (size_t i = 0; i < s.candidates.size(); ++i) {
      usable[i] = w.clearOfTable(s.candidates[i], on_table) ? 1 : 0;
    }
    for (int k = 0; k < kPhiSamples; k += kPhiStride) {
      if (!fits[static_cast<size_t>(k)]) continue;
      Spot x;
      x.rest.placement = p.index;
      x.rest.phi = 2.0 * kPi * k / kPhiSamples;
      x.rest.pose = placementPose(p, x.rest.phi, spot);
      x.usable = usable;
      spots.push_back(std::move(x));
    }
  }
  if (spots.empty()) return 0;

  // Hand states tried, memoized: -1 not yet, 0 fails, 1 works.
  std::vector<std::vector<signed char>> tried(spots.size(),
                                              std::vector<signed char>(s.candidates.size(), -1));
  int checks = 0;
  int at = -1;  // the spot the part's body is at
  const auto works = [&](size_t x, int i) {
    signed char& t = tried[x][static_cast<size_t>(i)];
    if (t >= 0) return t == 1;
    if (!spots[x].usable[static_cast<size_t>(i)]) {
      t = 0;
      return false;
    }
    if (checks >= kRegraspChecks) return false;  // not memoized: out of budget, not failed
    ++checks;
    if (at != static_cast<int>(x)) {
      w.world().setBodyPose(s.name, spots[x].rest.pose);
      at = static_cast<int>(x);
    }
    t = w.worksResting(s.candidates[static_cast<size_t>(i)], s.name, spots[x].rest.pose,
                       Witness::kStartMargin)
            ? 1
            : 0;
    return t == 1;
  };
  const auto first = [&](size_t x, const std::vector<int>& list) {
    for (int i : list) {
      if (works(x, i)) return i;
    }
    return -1;
  };

  // One put-down: a spot where a start grasp puts the part down and a goal grasp picks it up.
  std::vector<int> put(spots.size(), -1), pick(spots.size(), -1);
  for (size_t x = 0; x < spots.size(); ++x) {
    put[x] = first(x, s.at_start);
    if (put[x] < 0 && max_regrasps < 2) continue;
    pick[x] = first(x, s.at_goal);
    if (put[x] >= 0 && pick[x] >= 0) {
      Rest rest = spots[x].rest;
      rest.put_down = put[x];
      rest.pick_up = pick[x];
      s.rests = {rest};
      return 1;
    }
  }
  if (max_regrasps < 2) return 0;

  // Two: a grasp that picks the part up where a start grasp put it and puts it down where a
  // goal grasp picks it up.
  std::vector<size_t> downs, ups;
  for (size_t x = 0; x < spots.size(); ++x) {
    if (put[x] >= 0) downs.push_back(x);
    if (pick[x] >= 0) ups.push_back(x);
  }
  if (downs.empty() || ups.empty()) return 0;
  for (size_t m = 0; m < s.candidates.size() && checks < kRegraspChecks; ++m) {
    const int i = static_cast<int>(m);
    const auto x = std::find_if(downs.begin(), downs.end(), [&](size_t d) { return works(d, i); });
    if (x == downs.end()) continue;
    const auto y = std::find_if(ups.begin(), ups.end(), [&](size_t u) { return works(u, i); });
    if (y == ups.end()) continue;
    Rest one = spots[*x].rest, two = spots[*y].rest;
    one.put_down = put[*x];
    one.pick_up = i;
    two.put_down = i;
    two.pick_up = pick[*y];
    s.rests = {one, two};
    return 2;
  }
  return 0;
}

// The part's regrasp witness still holds: its start grasp, each put-down and pick-up, its goal
// grasp. Leaves the part's body at its start.
bool Builder::chainWorks(const PartState& s, Witness& w) const {
  const auto& c = s.candidates;
  bool ok =
      w.works(c[static_cast<size_t>(s.rests.front().put_down)], s.start, Witness::kStartMargin);
  for (const Rest& rest : s.rests) {
    if (!ok) break;
    w.world().setBodyPose(s.name, rest.pose);
    ok = w.worksResting(c[static_cast<size_t>(rest.put_down)], s.name, rest.pose,
                        Witness::kStartMargin) &&
         w.worksResting(c[static_cast<size_t>(rest.pick_up)], s.name, rest.pose,
                        Witness::kStartMargin);
  }
  if (ok) {
    w.world().setBodyPose(s.name, s.goal);
    ok = w.works(c[static_cast<size_t>(s.rests.back().pick_up)], s.goal, Witness::kGoalMargin);
  }
  w.world().setBodyPose(s.name, s.start);
  return ok;
}

// After clutter was added: each part still has a grasp as the task was built to need (and,
// with a regrasp witness, the witness still holds).
bool Builder::recheck(Witness& w) {
  bool ok = true;
  for (size_t k = 0; k < parts_.size() && ok; ++k) {
    const PartState& s = parts_[k];
    for (size_t j = 0; j < parts_.size(); ++j) {
      w.world().setBodyPose(parts_[j].name, j < k ? parts_[j].goal : parts_[j].start);
    }
    const auto works_at = [&](int i, bool goal) {
      if (!goal)
        return w.works(s.candidates[static_cast<size_t>(i)], s.start, Witness::kStartMargin);
      w.world().setBodyPose(s.name, s.goal);
      const bool yes = w.works(s.candidates[static_cast<size_t>(i)], s.goal, Witness::kGoalMargin);
      w.world().setBodyPose(s.name, s.start);
      return yes;
    };
    // A part with a grasp in common keeps one (a lying part too, whose witness is that grasp),
    // a part with a regrasp witness keeps it.
    if (!s.rests.empty()) {
      ok = chainWorks(s, w);
    } else if (s.need_common || !s.common.empty()) {
      ok = std::any_of(s.common.begin(), s.common.end(),
                       [&](int i) { return works_at(i, false) && works_at(i, true); });
    } else {
      ok = s.candidates.empty() || std::any_of(s.at_start.begin(), s.at_start.end(),
                                               [&](int i) { return works_at(i, false); });
      if (ok && s.need_goal) {
        ok = std::any_of(s.at_goal.begin(), s.at_goal.end(),
                         [&](int i) { return works_at(i, true); });
      }
    }
  }
  for (size_t j = 0; j < parts_.size(); ++j) w.world().setBodyPose(parts_[j].name, parts_[j].start);
  return ok;
}

// Once all the clutter is placed: only the grasps that still work, for the witness to name one
// of them (recheck made sure one of each kind is left).
void Builder::keepWorking(Witness& w) {
  for (size_t k = 0; k < parts_.size(); ++k) {
    PartState& s = parts_[k];
    for (size_t j = 0; j < parts_.size(); ++j) {
      w.world().setBodyPose(parts_[j].name, j < k ? parts_[j].goal : parts_[j].start);
    }
    const auto keep = [&](std::vector<int>* list, const Pose& at, double margin) {
      w.world().setBodyPose(s.name, at);
      list->erase(
          std::remove_if(
              list->begin(), list->end(),
              [&](int i) { return !w.works(s.candidates[static_cast<size_t>(i)], at, margin); }),
          list->end());
    };
    keep(&s.at_start, s.start, Witness::kStartMargin);
    keep(&s.at_goal, s.goal, Witness::kGoalMargin);
    s.common.clear();
    std::set_intersection(s.at_start.begin(), s.at_start.end(), s.at_goal.begin(), s.at_goal.end(),
                          std::back_inserter(s.common));
  }
  for (size_t j = 0; j < parts_.size(); ++j) w.world().setBodyPose(parts_[j].name, parts_[j].start);
}

// What the planner will believe of a clutter box: the box grown by the occupancy model's
// padding, and the space its top hides from the range finder (the same box moved away from the
// sensor's foot by its shadow), also grown.
void Builder::setClutter(Witness& w, size_t k, const Pose& pose) const {
  const Vec3& size = clutter_[k].size;
  Pose seen = pose;
  seen.translation().z() = 0.5 * (size.z() + kSeenPadding);
  w.world().setBodyPose("seen_" + std::to_string(k), seen);
  const Vec2 away = pose.translation().head<2>() - cell_.camera.head<2>();
  const double scale = size.z() / std::max(0.1, cell_.camera.z() - size.z());
  Pose shadow = seen;
  shadow.translation().head<2>() += away * scale;
  w.world().setBodyPose("shadow_" + std::to_string(k), shadow);
}

void Builder::placeClutter(const Recipe& r, Witness& w) {
  const CameraModel camera = CameraModel::fromRangeFinder(rangeFinderAt(cell_.camera));
  const Polygon2 pedestal = pedestalFootprint();
  const Polygon2 fixture = footprint(*fixture_->shape, fixture_pose_);
  std::vector<Polygon2> keep_off;  // A's start and goal, the fixture, the start wall
  for (const PartState& s : parts_) {
    keep_off.push_back(footprint(*s.part.shape, s.start));
    keep_off.push_back(footprint(*s.part.shape, s.goal));
  }
  keep_off.push_back(fixture);
  if (start_wall_) keep_off.push_back(rectangle(start_wall_->first, start_wall_->second));
  std::vector<Polygon2> placed;
  for (size_t k = 0; k < clutter_.size(); ++k) {
    ClutterSlot& c = clutter_[k];
    for (int attempt = 0; attempt < 40 && !c.placed; ++attempt) {
      const PartState& s =
          parts_[static_cast<size_t>(rng_.integer(0, static_cast<int>(parts_.size()) - 1))];
      const Polygon2 a_fp = footprint(*s.part.shape, s.start);
      const Vec2 a_c = centroid(a_fp);
      const Vec2 goal_c = centroid(footprint(*s.part.shape, s.goal));
      Vec2 centre;
      if (c.type == "near_a") {
        const double angle = rng_.uniform(-kPi, kPi), r0 = rng_.uniform(0.05, 0.12);
        centre = a_c + r0 * Vec2(std::cos(angle), std::sin(angle));
      } else if (c.type == "path") {
        const Vec2 along = goal_c - a_c;
        const Vec2 normal = Vec2(-along.y(), along.x()).normalized();
        centre = a_c + rng_.uniform(0.3, 0.7) * along + rng_.uniform(-0.03, 0.03) * normal;
      } else {
        const Vec2 f_c = centroid(fixture);
        const double angle = rng_.uniform(-kPi, kPi), r0 = rng_.uniform(0.07, 0.15);
        centre = f_c + r0 * Vec2(std::cos(angle), std::sin(angle));
      }
      const Pose pose = yawPose(centre.x(), centre.y(), 0.5 * c.size.z(), rng_.uniform(-kPi, kPi));
      const Polygon2 fp = rectangle(c.size, pose);
      if (c.type == "near_a") {
        const double d = gap(fp, a_fp);
        if (d < 0.03 || d > 0.08 || !inside(fp, cell_.v_area, 0.005)) continue;
      }
      if (c.type == "goal") {
        const double d = gap(fp, fixture);
        if (d < 0.03 || d > 0.09) continue;
      }
      bool clear = inside(fp, cell_.table, 0.05) && gap(fp, pedestal) >= 0.08 &&
                   gap(fp, boxFootprint(cell_.regrasp_area)) >= 0.05 &&
                   inView(camera, boxCorners(c.size, pose), 10);
      for (const Polygon2& o : keep_off) clear = clear && gap(fp, o) >= 0.03;
      for (const Polygon2& o : placed) clear = clear && gap(fp, o) >= 0.015;
      if (!clear) continue;
      setClutter(w, k, pose);
      if (!recheck(w)) {
        w.world().setBodyPose("seen_" + std::to_string(k), translation(Vec3(kFar + k, kFar, 0)));
        w.world().setBodyPose("shadow_" + std::to_string(k), translation(Vec3(kFar + k, -kFar, 0)));
        continue;
      }
      c.pose = pose;
      c.placed = true;
      placed.push_back(fp);
    }
  }
  (void)r;
}

}  // namespace

namespace {

int fittingPlacements(const Polyhedron& shape, const AxisBox& area) {
  const Polyhedron hull_solid = shape.convexHull();
  const std::vector<Vec3>& hull = hull_solid.vertices();
  int count = 0;
  for (const Placement& p : stablePlacements(shape)) {
    const std::vector<char> fits = fittingPhis(p, hull, area, regraspSpot(area), 36, 0.001);
    count += std::any_of(fits.begin(), fits.end(), [](char c) { return c != 0; }) ? 1 : 0;
  }
  return count;
}

std::optional<GeneratedTask> Builder::build(const Recipe& r) {
  scene_ = cellScene(cell_, name_);
  if (!makeParts(r) || !placeFixture(r) || !placeStarts(r)) return std::nullopt;
  if (r.pattern == "channel2") {
    scene_.regrasp_area.max.z() = 0.06;  // too low for the block standing on its long side
    text_ += "; the regrasp area 6 cm high";
  }
  if (r.unsolvable == "regrasp_area") {
    const Vec3 c = scene_.regrasp_area.center();
    scene_.regrasp_area.min.head<2>() = c.head<2>() - Vec2(0.015, 0.015);
    scene_.regrasp_area.max.head<2>() = c.head<2>() + Vec2(0.015, 0.015);
    text_ += "; the regrasp area only 3 x 3 cm";
  }
  const std::vector<Vec3> colours = {{0.85, 0.35, 0.2}, {0.9, 0.6, 0.15}};
  for (size_t k = 0; k < parts_.size(); ++k) {
    const PartState& s = parts_[k];
    scene_.addBody(meshBody(name_, s.name, BodyRole::Part, s.part.shape, s.start, colours[k % 2]));
  }
  scene_.addBody(
      meshBody(name_, "B", BodyRole::Part, fixture_->shape, fixture_pose_, Vec3(0.25, 0.55, 0.3)));
  if (start_wall_) {
    scene_.addBody(boxBody("start_wall", BodyRole::Obstacle, start_wall_->first,
                           start_wall_->second, Vec3(0.45, 0.45, 0.48)));
  }
  // The clutter to place: near A, along the way to the goal, near the goal.
  clutter_.clear();
  const double near = rng_.uniform(0.0, 1.0);
  const int near_count = near < 0.25 ? 0 : near < 0.7 ? 1 : 2;
  for (int k = 0; k < near_count; ++k) clutter_.push_back({"near_a", Vec3::Zero(), {}, false});
  if (rng_.chance(0.5)) clutter_.push_back({"path", Vec3::Zero(), {}, false});
  if (r.unsolvable != "reach" && rng_.chance(0.5))
    clutter_.push_back({"goal", Vec3::Zero(), {}, false});
  for (ClutterSlot& c : clutter_) {
    const double top = c.type == "near_a" ? 0.08 : c.type == "path" ? 0.07 : 0.06;
    c.size = Vec3(rng_.uniform(0.02, 0.06), rng_.uniform(0.02, 0.06), rng_.uniform(0.02, top));
  }
  // The witness world: the truth, with each clutter box as the planner will see it.
  Scene seen = scene_;
  for (size_t k = 0; k < clutter_.size(); ++k) {
    const Vec3 grown = clutter_[k].size + Vec3(2 * kSeenPadding, 2 * kSeenPadding, kSeenPadding);
    seen.addBody(boxBody("seen_" + std::to_string(k), BodyRole::Obstacle, grown,
                         translation(Vec3(kFar + k, kFar, 0)), Vec3::Ones()));
    seen.addBody(boxBody("shadow_" + std::to_string(k), BodyRole::Obstacle, grown,
                         translation(Vec3(kFar + k, -kFar, 0)), Vec3::Ones()));
  }
  Witness w(cell_, seen);
  if (!witness(r, w)) return std::nullopt;
  // A regrasp needs room: some placements fit the area (none, when it is to be too small).
  const bool regrasps = r.pattern == "channel1" || r.pattern == "channel2";
  if (regrasps && fittingPlacements(*parts_[0].part.shape, scene_.regrasp_area) < 2) {
    return std::nullopt;
  }
  if (r.unsolvable == "regrasp_area" &&
      fittingPlacements(*parts_[0].part.shape, scene_.regrasp_area) > 0) {
    return std::nullopt;
  }
  placeClutter(r, w);
  keepWorking(w);

  GeneratedTask t;
  t.name = name_;
  t.arm = cell_.name;
  int clutter_index = 0;
  std::vector<std::string> kinds;
  for (const ClutterSlot& c : clutter_) {
    if (!c.placed) continue;
    const std::string name = "clutter_" + std::to_string(++clutter_index);
    scene_.addBody(boxBody(name, BodyRole::Clutter, c.size, c.pose, Vec3(0.55, 0.5, 0.3)));
    t.clutter.push_back(name);
    if (std::find(kinds.begin(), kinds.end(), c.type) == kinds.end()) kinds.push_back(c.type);
  }
  t.task.name = name_;
  t.task.source = name_ + ".task.json";
  for (const PartState& s : parts_) {
    TaskStep step;
    step.place = s.name;
    step.on = "B";
    step.relations = s.relations;
    for (size_t i = 0; i < step.relations.size(); ++i) {
      step.relations[i].origin = t.task.source + ": steps[" + std::to_string(t.task.steps.size()) +
                                 "].relations[" + std::to_string(i) + "]";
    }
    step.reference = s.reference;
    t.task.steps.push_back(step);
    t.generated_meshes.push_back(s.name);
  }
  t.generated_meshes.push_back("B");
  t.scene = scene_;

  // Labels and what should come of it.
  const PartState& a = parts_[0];
  t.categories.push_back("arm:" + cell_.name);
  for (const PartState& s : parts_) {
    const std::string label = "part:" + s.part.kind;
    if (std::find(t.categories.begin(), t.categories.end(), label) == t.categories.end())
      t.categories.push_back(label);
  }
  t.categories.push_back("fixture:" + fixture_->kind);
  t.categories.push_back(a.lying ? "start:lying" : "start:upright");
  for (const std::string& k : kinds) t.categories.push_back("clutter:" + k);
  if (r.pattern == "two_step") t.categories.push_back("two_step");
  if (r.unsolvable.empty()) {
    t.expected.solvable = true;
    // As many as the witness puts the parts down (channel1 and channel2 were drawn until
    // their witness needs one and two).
    t.expected.regrasps = 0;
    for (const PartState& s : parts_) t.expected.regrasps += static_cast<int>(s.rests.size());
    if (t.expected.regrasps != 0) t.categories.push_back("regrasp");
    if (t.expected.regrasps > 0) {
      t.categories.push_back("regrasp:" + std::to_string(t.expected.regrasps));
    }
  } else {
    static const std::map<std::string, std::pair<std::string, std::string>> causes = {
        {"reach", {"goal", "out of reach"}},
        {"blocked", {"grasp", "blocks"}},
        {"too_wide", {"grasp", "too wide"}},
        {"outside_v_area", {"locate", "outside the V-area"}},
        {"regrasp_area", {"regrasp", "regrasp area"}}};
    t.expected.solvable = false;
    t.expected.stage = causes.at(r.unsolvable).first;
    t.expected.keyword = causes.at(r.unsolvable).second;
    t.expected.regrasps = 0;
    t.categories.push_back("unsolvable");
    t.categories.push_back("unsolvable:" + r.unsolvable);
  }
  std::ostringstream text;
  for (size_t k = 0; k < parts_.size(); ++k) {
    text << (k ? "; " : "") << parts_[k].name << ": " << parts_[k].part.text
         << (parts_[k].lying ? ", starting on another of its sides" : "");
  }
  text << "; B: " << text_ << "; " << t.clutter.size() << " clutter box(es)";
  for (const PartState& s : parts_) {
    if (s.rests.empty()) continue;
    text << "; the witness regrasps " << s.name << " " << (s.rests.size() == 1 ? "once" : "twice")
         << ":";
    for (size_t k = 0; k < s.rests.size(); ++k) {
      const Rest& rest = s.rests[k];
      const Vec3 down = rest.pose.linear().transpose() * -Vec3::UnitZ();  // part frame
      const Vec3& at = rest.pose.translation();
      char line[200];
      std::snprintf(line, sizeof(line),
                    "%s put down at (%.3f, %.3f) on placement %d (its face with normal (%.2f, "
                    "%.2f, %.2f) down) turned %.0f deg, held across %s, picked up across %s",
                    k ? ";" : "", at.x(), at.y(), rest.placement, down.x(), down.y(), down.z(),
                    rest.phi * 180.0 / kPi,
                    millimetres(s.candidates[static_cast<size_t>(rest.put_down)].width, 1).c_str(),
                    millimetres(s.candidates[static_cast<size_t>(rest.pick_up)].width, 1).c_str());
      text << line;
    }
  }
  t.description = text.str();
  for (const PartState& s : parts_) {
    WitnessGrasp g;
    g.part = s.name;
    // The most downward of the grasps that work with all the clutter placed (keepWorking), of
    // those that work at both ends where there are any.
    const auto downmost = [&](const std::vector<int>& list, const Pose& at) {
      int best = -1;
      double best_z = 2.0;
      for (int i : list) {
        const double z = (at * s.candidates[static_cast<size_t>(i)].gripper_in_part).linear()(2, 2);
        if (z < best_z) {
          best_z = z;
          best = i;
        }
      }
      return best;
    };
    // With a regrasp witness, its own grasps at both ends.
    const int first = !s.rests.empty()
                          ? s.rests.front().put_down
                          : downmost(!s.common.empty() ? s.common : s.at_start, s.start);
    if (first >= 0) {
      g.at_start = s.start * s.candidates[static_cast<size_t>(first)].gripper_in_part;
      g.width = s.candidates[static_cast<size_t>(first)].width;
    }
    const int goal = !s.rests.empty()    ? s.rests.back().pick_up
                     : !s.common.empty() ? first
                                         : downmost(s.at_goal, s.goal);
    if (goal >= 0) {
      g.at_goal = s.goal * s.candidates[static_cast<size_t>(goal)].gripper_in_part;
      g.goal_width = s.candidates[static_cast<size_t>(goal)].width;
    }
    g.same = !s.common.empty();
    for (const Rest& rest : s.rests) {
      WitnessRegrasp step;
      step.part_world = rest.pose;
      step.placement = rest.placement;
      step.phi = rest.phi;
      const GraspCandidate& down = s.candidates[static_cast<size_t>(rest.put_down)];
      const GraspCandidate& up = s.candidates[static_cast<size_t>(rest.pick_up)];
      step.put_down = rest.pose * down.gripper_in_part;
      step.pick_up = rest.pose * up.gripper_in_part;
      step.put_down_width = down.width;
      step.pick_up_width = up.width;
      g.regrasps.push_back(step);
    }
    t.witnesses.push_back(g);
  }
  if (!verify(t)) return std::nullopt;
  return t;
}

// Every goal satisfies its relations (the solver puts A exactly where the generator meant it),
// and A there only touches B.
bool Builder::verify(const GeneratedTask& t) const {
  for (size_t k = 0; k < parts_.size(); ++k) {
    SolveReport report;
    try {
      report = solveStep(t.scene, t.task, static_cast<int>(k), false);
    } catch (const InputError&) {
      return false;
    }
    if (report.status == SolveReport::Status::Inconsistent) return false;
    const Pose& goal = parts_[k].goal;
    if ((report.pose_world.translation() - goal.translation()).norm() > 1e-6) return false;
    if (rotationDistance(report.pose_world, goal) > 1e-6) return false;
    if (penetrationDepth(*parts_[k].part.shape, goal, *fixture_->shape, fixture_pose_) > 2e-4) {
      return false;
    }
  }
  return true;
}

}  // namespace

// ---- the generator --------------------------------------------------------------------------

bool GeneratedTask::hasCategory(const std::string& category) const {
  return std::find(categories.begin(), categories.end(), category) != categories.end();
}

struct TaskGenerator::Impl {
  TaskGeneratorOptions options;
  std::map<std::string, ArmCell> cells;
};

namespace {

void validateOptions(const TaskGeneratorOptions& o) {
  if (o.count < 1 || o.count > 10000) {
    throw InputError(
        "", "--generate",
        "must be a whole number of tasks from 1 to 10000, not " + std::to_string(o.count));
  }
  if (o.seed < 0) {
    throw InputError("", "--seed", "must be a whole number >= 0, not " + std::to_string(o.seed));
  }
  if (o.arms.empty()) throw InputError("", "--arms", "names no arm (known: puma, ur5, abb)");
  for (const std::string& arm : o.arms) {
    const auto& known = generatorArmNames();
    if (std::find(known.begin(), known.end(), arm) == known.end()) {
      throw InputError("", "--arms", "unknown arm '" + arm + "' (known: puma, ur5, abb)");
    }
  }
}

// The cell must do what tasks will ask of it: its home free and inside the limits, the V-area
// in the range finder's view, and the gripper pointing down reaching the V-area, the regrasp
// area and where fixtures go.
void checkCell(const ArmCell& c) {
  const Scene scene = cellScene(c, "check_" + c.name);
  const Eigen::VectorXd home = Eigen::Map<const Eigen::VectorXd>(c.home.data(), 6);
  const std::string who = "the " + c.name + " cell: ";
  if (!c.arm->withinLimits(home)) throw InputError("", "--arms", who + "home outside the limits");
  const Witness w(c, scene);
  if (makeCollisionWorld(scene).check(home, -1.0).collision) {
    throw InputError("", "--arms", who + "the arm collides at home");
  }
  const CameraModel camera = CameraModel::fromRangeFinder(scene.range_finder);
  const AxisBox& v = c.v_area;
  std::vector<Vec3> corners;
  for (int k = 0; k < 8; ++k) {
    corners.emplace_back(k & 1 ? v.max.x() : v.min.x(), k & 2 ? v.max.y() : v.min.y(),
                         k & 4 ? v.max.z() : v.min.z());
  }
  if (!inView(camera, corners, 0)) {
    throw InputError("", "--arms", who + "the V-area is not all in the range finder's view");
  }
  const auto reach = [&](const AxisBox& box, const std::string& what, double inset) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const Vec3 p(box.min.x() + inset + (box.size().x() - 2 * inset) * i / 2.0,
                     box.min.y() + inset + (box.size().y() - 2 * inset) * j / 2.0, 0.03);
        if (!w.reachesFromAbove(p, 0.0) && !w.reachesFromAbove(p, kPi / 2)) {
          std::ostringstream text;
          text << who << "the gripper pointing down cannot reach " << what << " at (" << p.x()
               << ", " << p.y() << ", " << p.z() << ")";
          throw InputError("", "--arms", text.str());
        }
      }
    }
  };
  reach(c.v_area, "the V-area", 0.02);
  reach(c.regrasp_area, "the regrasp area", 0.03);
  reach(c.goal_region, "where fixtures go", 0.0);
}

}  // namespace

TaskGenerator::TaskGenerator(const TaskGeneratorOptions& options) : impl_(new Impl) {
  validateOptions(options);
  impl_->options = options;
  for (const std::string& arm : options.arms) {
    if (impl_->cells.count(arm)) continue;
    ArmCell cell = makeCell(arm, options);
    checkCell(cell);
    impl_->cells.emplace(arm, std::move(cell));
  }
}

TaskGenerator::~TaskGenerator() = default;

const TaskGeneratorOptions& TaskGenerator::options() const { return impl_->options; }

std::uint64_t TaskGenerator::taskSeed(long long seed, int index) {
  return splitmix(splitmix(static_cast<std::uint64_t>(seed)) + static_cast<std::uint64_t>(index)) &
         0x7fffffffull;
}

GeneratedTask TaskGenerator::generate(int index) const {
  const TaskGeneratorOptions& o = impl_->options;
  if (index < 0 || index >= o.count) {
    throw InputError(
        "", "index",
        "task " + std::to_string(index) + " of " + std::to_string(o.count) + " does not exist");
  }
  // The schedule depends on the index only: one task in eight is unsolvable (its cause taking
  // turns), the others take turns through the solvable kinds, and the arms rotate through both.
  static const std::vector<Recipe> solvable = {
      {"plate", {"box", "extruded", "prism", "T", "U"}, {"plate"}, false, "", ""},
      {"wall", {"extruded", "L", "box", "stepped"}, {"wall"}, false, "", ""},
      {"slot", {"L", "box", "U", "T"}, {"slot"}, false, "", ""},
      {"step", {"stepped", "box", "extruded", "L"}, {"step"}, false, "", ""},
      {"peg", {}, {}, false, "peg", ""},
      {"lying", {"T", "L", "stepped", "extruded", "prism", "U"}, {"plate", "wall"}, true, "", ""},
      {"prism", {"prism"}, {"plate", "wall", "slot"}, false, "", ""},
      {"regrasp", {}, {}, false, "channel1", ""},
      {"two_step", {"box", "extruded", "prism", "L"}, {}, false, "two_step", ""},
      {"regrasp2", {}, {}, false, "channel2", ""},
  };
  static const std::vector<Recipe> unsolvable = {
      {"reach", {"box", "extruded", "prism"}, {"plate", "wall"}, false, "", "reach"},
      {"blocked", {}, {}, false, "", "blocked"},
      {"too_wide", {}, {"plate"}, false, "", "too_wide"},
      {"outside", {"box", "extruded", "L"}, {"plate", "wall"}, false, "", "outside_v_area"},
      {"regrasp_area", {}, {}, false, "", "regrasp_area"},
  };
  const int arms = static_cast<int>(o.arms.size());
  const Recipe* recipe = nullptr;
  std::string arm;
  if (index % 8 == 7) {
    const int turn = index / 8;
    recipe = &unsolvable[static_cast<size_t>(turn % 5)];
    arm = o.arms[static_cast<size_t>((turn % 5 + turn / 5) % arms)];
  } else {
    const int s = index - (index + 1) / 8;
    recipe = &solvable[static_cast<size_t>(s % 10)];
    arm = o.arms[static_cast<size_t>((s + s / 10) % arms)];
  }
  const std::uint64_t seed = taskSeed(o.seed, index);
  char name[96];
  std::snprintf(name, sizeof(name), "g%lld_%04d_%s_%s", o.seed, index, arm.c_str(),
                recipe->kind.c_str());
  Rng rng(seed);
  const ArmCell& cell = impl_->cells.at(arm);
  for (int attempt = 0; attempt < 300; ++attempt) {
    Builder builder(cell, rng, name);
    std::optional<GeneratedTask> t = builder.build(*recipe);
    if (!t) continue;
    t->index = index;
    t->seed = seed;
    return std::move(*t);
  }
  throw std::logic_error(std::string("task generator: no task '") + name +
                         "' could be built in 300 attempts (a generator bug)");
}

Scene truthWorld(const GeneratedTask& task) {
  Scene out = task.scene;
  for (const std::string& name : task.clutter) {
    Body b = out.body(name);
    out.removeBody(name);
    b.role = BodyRole::Obstacle;
    out.addBody(b);
  }
  return out;
}

void writeStl(const Polyhedron& mesh, const std::string& path, const std::string& solid_name) {
  std::ostringstream out;
  out.precision(9);
  out << "solid " << solid_name << "\n";
  for (const Eigen::Vector3i& t : mesh.triangles()) {
    const Vec3& a = mesh.vertices()[static_cast<size_t>(t[0])];
    const Vec3& b = mesh.vertices()[static_cast<size_t>(t[1])];
    const Vec3& c = mesh.vertices()[static_cast<size_t>(t[2])];
    Vec3 n = (b - a).cross(c - a);
    if (n.norm() > 0) n.normalize();
    out << "  facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n    outer loop\n";
    for (const Vec3* v : {&a, &b, &c}) {
      out << "      vertex " << v->x() << " " << v->y() << " " << v->z() << "\n";
    }
    out << "    endloop\n  endfacet\n";
  }
  out << "endsolid " << solid_name << "\n";
  writeFileAtomically(path, out.str());
}

std::pair<std::string, std::string> writeGeneratedTask(const GeneratedTask& task,
                                                       const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw InputError(dir, "--write", "cannot create the folder: " + ec.message());
  }
  const std::string folder = absolutePath(dir);
  // The scene again, each generated mesh pointing at its file.
  Scene scene = task.scene;
  for (const std::string& name : task.generated_meshes) {
    Body b = scene.body(name);
    const std::string file = task.name + "." + name + ".stl";
    writeStl(*b.geometry, (fs::path(folder) / file).string(), task.name + "_" + name);
    b.shape.mesh = file;
    b.shape.mesh_resolved = (fs::path(folder) / file).string();
    scene.removeBody(name);
    scene.addBody(b);
  }
  const std::string scene_path = (fs::path(folder) / (task.name + ".scene.json")).string();
  const std::string task_path = (fs::path(folder) / (task.name + ".task.json")).string();
  saveScene(scene, scene_path);
  saveTask(task.task, task_path);
  return {scene_path, task_path};
}

}  // namespace handey
