#include "core/world/scene.hpp"

#include <algorithm>
#include <filesystem>
#include <functional>
#include <sstream>

#include "core/common/error.hpp"

namespace fs = std::filesystem;

namespace handey {

const char* toString(BodyRole role) {
  switch (role) {
    case BodyRole::Obstacle:
      return "obstacle";
    case BodyRole::Part:
      return "part";
    case BodyRole::Clutter:
      return "clutter";
  }
  return "obstacle";
}

std::optional<BodyRole> bodyRoleFromString(const std::string& text) {
  if (text == "obstacle") return BodyRole::Obstacle;
  if (text == "part") return BodyRole::Part;
  if (text == "clutter") return BodyRole::Clutter;
  return std::nullopt;
}

namespace {

constexpr const char* kWorld = "world";

}  // namespace

const NamedFrame* Scene::findFrame(const std::string& name) const {
  for (const NamedFrame& f : frames_) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

bool Scene::nameTaken(const std::string& name) const {
  return name == kWorld || findBody(name) != nullptr || findFrame(name) != nullptr;
}

Body& Scene::addBody(Body body) {
  HANDEY_THROW_UNLESS(!body.name.empty(), source, "body.name", "a body needs a name");
  if (body.name == kWorld) {
    throw InputError(source, "body.name", "'world' is reserved for the world frame");
  }
  if (findBody(body.name) != nullptr) {
    throw InputError(source, "body.name", "a body named '" + body.name + "' already exists");
  }
  if (findFrame(body.name) != nullptr) {
    throw InputError(source, "body.name", "'" + body.name + "' is already the name of a frame");
  }
  HANDEY_THROW_UNLESS(isFinite(body.pose), source, "body.pose",
                      "pose of body '" + body.name + "' is not finite");
  if (!body.geometry) {
    if (body.shape.kind == Shape::Kind::Box) {
      HANDEY_THROW_UNLESS((body.shape.box.array() > 0.0).all(), source, "body.shape.box",
                          "box of body '" + body.name + "' needs three positive sizes");
      body.geometry = std::make_shared<const Polyhedron>(Polyhedron::box(body.shape.box));
    } else {
      if (body.shape.mesh_resolved.empty()) body.shape.mesh_resolved = resolvePath(body.shape.mesh);
      body.geometry = std::make_shared<const Polyhedron>(
          Polyhedron::loadMesh(body.shape.mesh_resolved, body.shape.scale));
    }
  }
  bodies_.push_back(std::move(body));
  return bodies_.back();
}

void Scene::addFrame(NamedFrame frame) {
  HANDEY_THROW_UNLESS(!frame.name.empty(), source, "frame.name", "a frame needs a name");
  if (nameTaken(frame.name)) {
    throw InputError(source, "frame.name",
                     "'" + frame.name + "' is already the name of the world, a body or a frame");
  }
  if (frame.parent.empty()) frame.parent = kWorld;
  if (!nameTaken(frame.parent)) {
    throw InputError(source, "frame.parent",
                     "unknown parent '" + frame.parent + "' of frame '" + frame.name +
                         "' (not world, a body or a frame)");
  }
  HANDEY_THROW_UNLESS(isFinite(frame.pose), source, "frame.pose",
                      "pose of frame '" + frame.name + "' is not finite");
  frames_.push_back(std::move(frame));
}

void Scene::removeBody(const std::string& name) {
  const auto it =
      std::find_if(bodies_.begin(), bodies_.end(), [&](const Body& b) { return b.name == name; });
  if (it == bodies_.end()) throw InputError(source, "body", "unknown body '" + name + "'");
  bodies_.erase(it);
  if (held_ && *held_ == name) held_.reset();
  // Frames hanging on the body (directly or through other frames) go with it.
  std::vector<std::string> gone = {name};
  for (std::size_t i = 0; i < gone.size(); ++i) {
    for (auto f = frames_.begin(); f != frames_.end();) {
      if (f->parent == gone[i]) {
        gone.push_back(f->name);
        f = frames_.erase(f);
      } else {
        ++f;
      }
    }
  }
}

const Body* Scene::findBody(const std::string& name) const {
  for (const Body& b : bodies_) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

const Body& Scene::body(const std::string& name) const {
  const Body* b = findBody(name);
  if (b == nullptr) throw InputError(source, "body", "unknown body '" + name + "'");
  return *b;
}

Body& Scene::mutableBody(const std::string& name) { return const_cast<Body&>(body(name)); }

void Scene::setPose(const std::string& body_name, const Pose& pose_world) {
  Body& b = mutableBody(body_name);
  if (held_ && *held_ == body_name) {
    throw InputError(
        source, "body",
        "body '" + body_name + "' is affixed to the gripper: move the tool or unfix it first");
  }
  HANDEY_THROW_UNLESS(isFinite(pose_world), source, "pose",
                      "pose of body '" + body_name + "' is not finite");
  b.pose = pose_world;
}

Pose Scene::poseOf(const std::string& frame) const {
  if (frame == kWorld) return Pose::Identity();
  if (const Body* b = findBody(frame)) return b->pose;
  if (const NamedFrame* f = findFrame(frame)) return poseOf(f->parent) * f->pose;
  throw InputError(source, "frame",
                   "unknown frame '" + frame + "' (not world, a body or a named frame)");
}

Pose Scene::express(const Pose& pose_world, const std::string& frame) const {
  return poseOf(frame).inverse(Eigen::Isometry) * pose_world;
}

void Scene::setToolPose(const Pose& tool_world) {
  HANDEY_THROW_UNLESS(isFinite(tool_world), source, "tool_pose", "tool pose is not finite");
  tool_pose_ = tool_world;
  if (held_) mutableBody(*held_).pose = tool_pose_ * held_in_tool_;
}

const Body& Scene::affixable(const std::string& part) const {
  const Body& b = body(part);
  if (b.role != BodyRole::Part) {
    throw InputError(source, "body",
                     "only parts can be affixed to the gripper; '" + part + "' is " +
                         (b.role == BodyRole::Obstacle ? "an obstacle" : "clutter"));
  }
  if (held_ && *held_ != part) {
    throw InputError(source, "body",
                     "cannot affix '" + part + "': the gripper already holds '" + *held_ + "'");
  }
  return b;
}

void Scene::affix(const std::string& part) {
  const Body& b = affixable(part);
  held_in_tool_ = tool_pose_.inverse(Eigen::Isometry) * b.pose;
  held_ = part;
}

void Scene::affixAt(const std::string& part, const Pose& part_in_tool) {
  const Body& b = affixable(part);
  HANDEY_THROW_UNLESS(isFinite(part_in_tool), source, "pose_in_tool",
                      "pose of '" + part + "' in the tool frame is not finite");
  held_ = part;
  held_in_tool_ = part_in_tool;
  tool_pose_ = b.pose * part_in_tool.inverse(Eigen::Isometry);
}

void Scene::unfix(const std::string& part) {
  body(part);  // unknown name: InputError
  if (!held_ || *held_ != part) {
    throw InputError(source, "body", "'" + part + "' is not affixed to the gripper");
  }
  held_.reset();
  held_in_tool_ = Pose::Identity();
}

std::string Scene::resolvePath(const std::string& path) const {
  if (path.empty()) return "";
  const std::string scheme = "package://";
  if (path.compare(0, scheme.size(), scheme) == 0) {
    const std::string rest = path.substr(scheme.size());
    const auto slash = rest.find('/');
    const std::string package = rest.substr(0, slash);
    const auto it = robot.packages.find(package);
    if (it == robot.packages.end()) {
      throw InputError(source, "robot.packages",
                       "unknown package '" + package + "' in '" + path + "'");
    }
    // A package folder is a plain path (never package://), relative to base_dir.
    fs::path root(it->second);
    if (root.is_relative()) {
      root = (base_dir.empty() ? fs::current_path() : fs::absolute(base_dir)) / root;
    }
    root = root.lexically_normal();
    if (slash == std::string::npos) return root.string();
    return (root / rest.substr(slash + 1)).lexically_normal().string();
  }
  fs::path p(path);
  if (p.is_relative()) {
    p = (base_dir.empty() ? fs::current_path() : fs::absolute(base_dir)) / p;
  }
  return p.lexically_normal().string();
}

// --- comparison ---

namespace {

class Comparer {
 public:
  Comparer(double tolerance, std::string* why) : tol_(tolerance), why_(why) {}

  bool ok() const { return ok_; }

  void differ(const std::string& what) {
    if (ok_ && why_ != nullptr) *why_ = what;
    ok_ = false;
  }
  template <typename T>
  void same(const std::string& what, const T& a, const T& b) {
    if (ok_ && !(a == b)) differ(what + " differs");
  }
  void number(const std::string& what, double a, double b) {
    if (ok_ && !(std::abs(a - b) <= tol_)) {
      std::ostringstream ss;
      ss.precision(17);
      ss << what << " differs: " << a << " vs " << b;
      differ(ss.str());
    }
  }
  template <typename Derived>
  void vector(const std::string& what, const Eigen::MatrixBase<Derived>& a,
              const Eigen::MatrixBase<Derived>& b) {
    if (ok_ && !((a - b).cwiseAbs().maxCoeff() <= tol_)) {
      std::ostringstream ss;
      ss.precision(17);
      ss << what << " differs: [" << a.transpose() << "] vs [" << b.transpose() << "]";
      differ(ss.str());
    }
  }
  void numbers(const std::string& what, const std::vector<double>& a,
               const std::vector<double>& b) {
    if (a.size() != b.size()) return differ(what + " has a different length");
    for (std::size_t i = 0; i < a.size(); ++i) {
      number(what + "[" + std::to_string(i) + "]", a[i], b[i]);
    }
  }
  void pose(const std::string& what, const Pose& a, const Pose& b) {
    if (ok_ && !((a.matrix() - b.matrix()).cwiseAbs().maxCoeff() <= tol_)) {
      std::ostringstream ss;
      ss.precision(17);
      ss << what << " differs: translation [" << a.translation().transpose() << "] vs ["
         << b.translation().transpose() << "], rotation apart by " << rotationDistance(a, b)
         << " rad";
      differ(ss.str());
    }
  }
  // Paths written differently can name the same file (symbolic links, "..").
  void path(const std::string& what, const std::string& a, const std::string& b) {
    if (!ok_ || a == b) return;
    std::error_code ec1, ec2;
    const fs::path ca = fs::weakly_canonical(a, ec1);
    const fs::path cb = fs::weakly_canonical(b, ec2);
    if (ec1 || ec2 || ca != cb) differ(what + " differs: '" + a + "' vs '" + b + "'");
  }
  void box(const std::string& what, const AxisBox& a, const AxisBox& b) {
    vector(what + ".min", a.min, b.min);
    vector(what + ".max", a.max, b.max);
  }

 private:
  double tol_;
  std::string* why_;
  bool ok_ = true;
};

}  // namespace

bool approxEqual(const Scene& a, const Scene& b, double tolerance, std::string* why) {
  Comparer c(tolerance, why);
  c.same("name", a.name, b.name);

  c.path("robot.urdf", a.robot.urdf_resolved.empty() ? a.robot.urdf : a.robot.urdf_resolved,
         b.robot.urdf_resolved.empty() ? b.robot.urdf : b.robot.urdf_resolved);
  if (a.robot.packages.size() != b.robot.packages.size()) c.differ("robot.packages differ");
  for (const auto& [name, folder] : a.robot.packages) {
    const auto it = b.robot.packages.find(name);
    if (it == b.robot.packages.end()) {
      c.differ("robot.packages." + name + " is missing in the second scene");
    } else {
      c.path("robot.packages." + name, a.resolvePath(folder), b.resolvePath(it->second));
    }
  }
  c.pose("robot.base_pose", a.robot.base_pose, b.robot.base_pose);
  c.same("robot.tool_link", a.robot.tool_link, b.robot.tool_link);
  c.numbers("robot.home", a.robot.home, b.robot.home);
  c.same("robot.srdf (present)", a.robot.srdf.empty(), b.robot.srdf.empty());
  if (!a.robot.srdf.empty() && !b.robot.srdf.empty()) {
    c.path("robot.srdf", a.robot.srdf_resolved.empty() ? a.robot.srdf : a.robot.srdf_resolved,
           b.robot.srdf_resolved.empty() ? b.robot.srdf : b.robot.srdf_resolved);
  }

  c.pose("gripper.mount_pose", a.gripper.mount_pose, b.gripper.mount_pose);
  c.number("gripper.opening[0]", a.gripper.opening_min, b.gripper.opening_min);
  c.number("gripper.opening[1]", a.gripper.opening_max, b.gripper.opening_max);
  c.vector("gripper.finger.size", a.gripper.finger, b.gripper.finger);
  c.vector("gripper.cross_piece.size", a.gripper.cross_piece, b.gripper.cross_piece);
  c.vector("gripper.force_sensor.size", a.gripper.force_sensor, b.gripper.force_sensor);
  c.number("gripper.grip_depth", a.gripper.grip_depth, b.gripper.grip_depth);

  const RangeFinderSpec& ra = a.range_finder;
  const RangeFinderSpec& rb = b.range_finder;
  c.pose("range_finder.pose", ra.pose, rb.pose);
  c.same("range_finder.width", ra.width, rb.width);
  c.same("range_finder.height", ra.height, rb.height);
  c.number("range_finder.fx", ra.fx, rb.fx);
  c.number("range_finder.fy", ra.fy, rb.fy);
  c.number("range_finder.cx", ra.cx, rb.cx);
  c.number("range_finder.cy", ra.cy, rb.cy);
  c.number("range_finder.min_range", ra.min_range, rb.min_range);
  c.number("range_finder.max_range", ra.max_range, rb.max_range);
  c.number("range_finder.noise_sigma", ra.noise_sigma, rb.noise_sigma);

  c.box("v_area", a.v_area, b.v_area);
  c.box("regrasp_area", a.regrasp_area, b.regrasp_area);

  c.numbers("state.q", a.state.q, b.state.q);
  if (a.state.gripper_opening >= 0 || b.state.gripper_opening >= 0) {
    c.number("state.gripper_opening", a.state.gripper_opening, b.state.gripper_opening);
  }
  c.same("state.held", a.held(), b.held());
  if (a.held() && b.held()) c.pose("state.held.pose_in_tool", a.heldInTool(), b.heldInTool());
  c.pose("tool pose", a.toolPose(), b.toolPose());

  if (a.bodies().size() != b.bodies().size()) {
    c.differ("number of bodies differs: " + std::to_string(a.bodies().size()) + " vs " +
             std::to_string(b.bodies().size()));
  }
  for (std::size_t i = 0; i < std::min(a.bodies().size(), b.bodies().size()); ++i) {
    const Body& x = a.bodies()[i];
    const Body& y = b.bodies()[i];
    const std::string at = "bodies[" + std::to_string(i) + "]";
    c.same(at + ".name", x.name, y.name);
    c.same(at + ".role", x.role, y.role);
    c.same(at + ".shape kind", x.shape.kind, y.shape.kind);
    if (x.shape.kind == Shape::Kind::Mesh && y.shape.kind == Shape::Kind::Mesh) {
      c.path(at + ".shape.mesh",
             x.shape.mesh_resolved.empty() ? a.resolvePath(x.shape.mesh) : x.shape.mesh_resolved,
             y.shape.mesh_resolved.empty() ? b.resolvePath(y.shape.mesh) : y.shape.mesh_resolved);
      c.number(at + ".shape.scale", x.shape.scale, y.shape.scale);
    } else if (x.shape.kind == Shape::Kind::Box && y.shape.kind == Shape::Kind::Box) {
      c.vector(at + ".shape.box", x.shape.box, y.shape.box);
    }
    c.pose(at + ".pose", x.pose, y.pose);
    c.same(at + ".color (present)", x.color.has_value(), y.color.has_value());
    if (x.color && y.color) c.vector(at + ".color", *x.color, *y.color);
  }

  if (a.frames().size() != b.frames().size()) c.differ("number of frames differs");
  for (std::size_t i = 0; i < std::min(a.frames().size(), b.frames().size()); ++i) {
    const NamedFrame& x = a.frames()[i];
    const NamedFrame& y = b.frames()[i];
    const std::string at = "frames[" + std::to_string(i) + "]";
    c.same(at + ".name", x.name, y.name);
    c.same(at + ".parent", x.parent, y.parent);
    c.pose(at + ".pose", x.pose, y.pose);
  }
  return c.ok();
}

void requireKnownRobotState(const Scene& scene) {
  if (scene.state.known) return;
  throw InputError(scene.source, "state.known",
                   "the robot's state is unknown (the link to the controller was lost during an "
                   "execution): the joints in the scene are the last it reported, not where the "
                   "arm is; read the state from the controller again before planning");
}

Scene withClutterAsObstacles(const Scene& scene) {
  Scene out = scene;
  for (const Body& b : scene.bodies()) {
    if (b.role != BodyRole::Clutter) continue;
    Body solid = b;
    solid.role = BodyRole::Obstacle;
    out.removeBody(b.name);
    out.addBody(std::move(solid));
  }
  return out;
}

}  // namespace handey
