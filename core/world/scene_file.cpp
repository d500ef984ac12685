#include "core/world/scene_file.hpp"

#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"
#include "core/common/json_internal.hpp"
#include "core/geometry/mesh_limits.hpp"
#include "core/world/scene_limits.hpp"

namespace fs = std::filesystem;

namespace handey {
namespace {

constexpr const char* kFormat = "handey-scene/1";
constexpr std::size_t kArmDof = 6;

std::string vecText(const Eigen::Vector3d& v) {
  std::ostringstream ss;
  ss << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return ss.str();
}

bool isPackageUri(const std::string& path) { return path.rfind("package://", 0) == 0; }

// Resolves a path of the file and checks that it names an existing regular file.
std::string existingFile(const Scene& scene, const JsonCursor& field, const std::string& written,
                         const char* what) {
  std::string resolved;
  try {
    resolved = scene.resolvePath(written);
  } catch (const InputError& e) {
    field.fail(e.detail());
  }
  std::error_code ec;
  if (!fs::is_regular_file(resolved, ec)) {
    field.fail(std::string(what) + " not found: '" + resolved + "' (written '" + written + "')");
  }
  return resolved;
}

AxisBox readBox(const JsonCursor& c) {
  c.expectKeys({"min", "max"});
  AxisBox box;
  box.min = c.require("min").vec3();
  box.max = c.require("max").vec3();
  for (int i = 0; i < 3; ++i) {
    if (box.min[i] > box.max[i]) {
      c.fail("min " + vecText(box.min) + " exceeds max " + vecText(box.max) + " in component " +
             std::to_string(i));
    }
  }
  return box;
}

Eigen::Vector3d readSizeBox(const JsonCursor& c) {
  c.expectKeys({"size"});
  return c.require("size").positiveVec3();
}

void readRobot(const JsonCursor& c, Scene& scene) {
  c.expectKeys({"urdf", "packages", "base_pose", "tool_link", "home", "srdf"});
  RobotSpec& robot = scene.robot;
  if (const auto packages = c.optional("packages")) {
    for (const auto& [name, folder_field] : packages->members()) {
      if (name.empty()) packages->fail("a package needs a name");
      const std::string folder = folder_field.nonEmptyString();
      if (isPackageUri(folder)) folder_field.fail("a package folder must be a plain path");
      const std::string resolved = scene.resolvePath(folder);
      std::error_code ec;
      if (!fs::is_directory(resolved, ec)) {
        folder_field.fail("package folder not found: '" + resolved + "' (written '" + folder +
                          "')");
      }
      robot.packages[name] = resolved;
    }
  }
  const JsonCursor urdf = c.require("urdf");
  robot.urdf = urdf.nonEmptyString();
  robot.urdf_resolved = existingFile(scene, urdf, robot.urdf, "URDF file");
  robot.base_pose = c.require("base_pose").pose();
  robot.tool_link = c.require("tool_link").nonEmptyString();
  robot.home = c.require("home").numbers(kArmDof);
  if (const auto srdf = c.optional("srdf")) {
    robot.srdf = srdf->nonEmptyString();
    robot.srdf_resolved = existingFile(scene, *srdf, robot.srdf, "SRDF file");
  }
}

void readGripper(const JsonCursor& c, GripperSpec& gripper) {
  c.expectKeys({"mount_pose", "opening", "finger", "cross_piece", "force_sensor", "grip_depth"});
  gripper.mount_pose = c.require("mount_pose").pose();
  const JsonCursor opening = c.require("opening");
  const Eigen::Vector2d range = opening.vec2();
  if (!(range[0] >= 0.0 && range[0] <= range[1] && range[1] > 0.0)) {
    opening.fail("need 0 <= min <= max and max > 0, got " + opening.describe());
  }
  gripper.opening_min = range[0];
  gripper.opening_max = range[1];
  gripper.finger = readSizeBox(c.require("finger"));
  gripper.cross_piece = readSizeBox(c.require("cross_piece"));
  gripper.force_sensor = readSizeBox(c.require("force_sensor"));
  // By default the jaws hold the part over half the finger length.
  gripper.grip_depth = 0.5 * gripper.finger.z();
  if (const auto depth = c.optional("grip_depth")) {
    gripper.grip_depth = depth->nonNegative();
  }
  if (gripper.grip_depth > gripper.finger.z()) {
    const JsonCursor where = c.has("grip_depth") ? c.require("grip_depth") : c;
    std::ostringstream ss;
    ss << "grip depth " << gripper.grip_depth << " exceeds the finger length "
       << gripper.finger.z();
    where.fail(ss.str());
  }
}

void readRangeFinder(const JsonCursor& c, RangeFinderSpec& rf) {
  c.expectKeys(
      {"pose", "width", "height", "fx", "fy", "cx", "cy", "min_range", "max_range", "noise_sigma"});
  rf.pose = c.require("pose").pose();
  const JsonCursor width = c.require("width");
  rf.width = width.integer();
  if (rf.width <= 0) width.fail("must be > 0, got " + width.describe());
  const JsonCursor height = c.require("height");
  rf.height = height.integer();
  if (rf.height <= 0) height.fail("must be > 0, got " + height.describe());
  if (static_cast<std::uint64_t>(rf.width) * static_cast<std::uint64_t>(rf.height) >
      kMaxRangeFinderPixels) {
    width.fail("width x height = " + std::to_string(rf.width) + " x " + std::to_string(rf.height) +
               " pixels, more than the limit of " + std::to_string(kMaxRangeFinderPixels));
  }
  rf.fx = c.require("fx").positive();
  rf.fy = c.require("fy").positive();
  rf.cx = c.require("cx").number();
  rf.cy = c.require("cy").number();
  rf.min_range = c.require("min_range").positive();
  const JsonCursor max_range = c.require("max_range");
  rf.max_range = max_range.number();
  if (!(rf.max_range > rf.min_range)) {
    max_range.fail("must exceed min_range (" + c.require("min_range").describe() + "), got " +
                   max_range.describe());
  }
  rf.noise_sigma = c.require("noise_sigma").nonNegative();
}

using MeshCache = std::map<std::pair<std::string, double>, PolyhedronPtr>;

Body readBody(const JsonCursor& c, const Scene& scene, MeshCache& meshes) {
  c.expectKeys({"name", "role", "shape", "pose", "color"});
  Body body;
  body.name = c.require("name").nonEmptyString();
  const JsonCursor role = c.require("role");
  const auto parsed_role = bodyRoleFromString(role.string());
  if (!parsed_role) {
    role.fail("unknown role " + role.describe() + " (allowed: obstacle, part, clutter)");
  }
  body.role = *parsed_role;

  const JsonCursor shape = c.require("shape");
  shape.expectKeys({"mesh", "scale", "box"});
  const bool is_mesh = shape.has("mesh");
  if (is_mesh == shape.has("box")) {
    shape.fail("give exactly one of 'mesh' (file) and 'box' ([x, y, z] sizes)");
  }
  if (is_mesh) {
    const JsonCursor mesh = shape.require("mesh");
    body.shape.kind = Shape::Kind::Mesh;
    body.shape.mesh = mesh.nonEmptyString();
    body.shape.mesh_resolved = existingFile(scene, mesh, body.shape.mesh, "mesh file");
    if (const auto scale = shape.optional("scale")) {
      body.shape.scale = scale->positive();
      // A factor that makes a millimetre mesh of metres and back is enough; beyond, the
      // vertices lose their distinction in floating point (faces merge, volumes lie).
      if (body.shape.scale < 1e-6 || body.shape.scale > 1e6) {
        scale->fail("must be between 1e-6 and 1e6, got " + scale->describe());
      }
    }
    PolyhedronPtr& cached = meshes[{body.shape.mesh_resolved, body.shape.scale}];
    if (!cached) {
      try {
        cached = std::make_shared<const Polyhedron>(
            Polyhedron::loadMesh(body.shape.mesh_resolved, body.shape.scale));
      } catch (const InputError& e) {
        mesh.fail(std::string("cannot load mesh: ") + e.what());
      }
    }
    body.geometry = cached;
  } else {
    if (shape.has("scale")) shape.require("scale").fail("'scale' applies to a mesh, not a box");
    body.shape.kind = Shape::Kind::Box;
    body.shape.box = shape.require("box").positiveVec3();
    body.geometry = std::make_shared<const Polyhedron>(Polyhedron::box(body.shape.box));
  }

  const JsonCursor pose = c.require("pose");
  body.pose = pose.pose();
  // A workcell is metres across: a body a kilometre away is a typing error, and far beyond that
  // the arithmetic of every stage loses its meaning (a part at x = 1e308 was blamed on the
  // relations).
  if (body.pose.translation().cwiseAbs().maxCoeff() > kMaxSceneCoordinate) {
    std::ostringstream far;
    far << body.pose.translation().cwiseAbs().maxCoeff();
    pose.fail("lies " + far.str() + " m from the world's origin along an axis: bodies lie within " +
              std::to_string(static_cast<int>(kMaxSceneCoordinate)) + " m of it");
  }
  if (const auto color = c.optional("color")) {
    const Eigen::Vector3d rgb = color->vec3();
    if ((rgb.array() < 0.0).any() || (rgb.array() > 1.0).any()) {
      color->fail("RGB components must be in [0, 1], got " + color->describe());
    }
    body.color = rgb;
  }
  return body;
}

void readState(const JsonCursor& c, Scene& scene) {
  c.expectKeys({"q", "gripper_opening", "held", "known"});
  if (const auto known = c.optional("known")) scene.state.known = known->boolean();
  if (const auto q = c.optional("q")) scene.state.q = q->numbers(scene.robot.home.size());
  if (const auto opening = c.optional("gripper_opening")) {
    const double w = opening->number();
    if (w < scene.gripper.opening_min || w > scene.gripper.opening_max) {
      std::ostringstream ss;
      ss << "opening " << w << " outside the gripper's range [" << scene.gripper.opening_min << ", "
         << scene.gripper.opening_max << "]";
      opening->fail(ss.str());
    }
    scene.state.gripper_opening = w;
  }
  if (const auto held = c.optional("held")) {
    held->expectKeys({"part", "pose_in_tool"});
    const JsonCursor part = held->require("part");
    const std::string name = part.nonEmptyString();
    const Body* body = scene.findBody(name);
    if (body == nullptr) part.fail("unknown body '" + name + "'");
    if (body->role != BodyRole::Part) {
      part.fail("body '" + name + "' has role '" + toString(body->role) +
                "'; only a part can be held");
    }
    scene.affixAt(name, held->require("pose_in_tool").pose());
  }
}

// A path for the file written in `target_dir`: package URIs and absolute paths as written,
// relative ones rewritten so that they still name the same file from the new place.
std::string relativeTo(const fs::path& absolute, const fs::path& target_dir) {
  std::error_code ec;
  const fs::path relative = fs::relative(absolute, target_dir, ec);
  if (ec || relative.empty()) return absolute.generic_string();
  return relative.generic_string();
}

std::string pathFor(const Scene& scene, const std::string& written, const std::string& resolved,
                    const fs::path& target_dir) {
  if (written.empty() || isPackageUri(written) || fs::path(written).is_absolute()) return written;
  return relativeTo(fs::path(resolved.empty() ? scene.resolvePath(written) : resolved), target_dir);
}

}  // namespace

Scene parseScene(const std::string& json_text, const std::string& path) {
  const Json document = parseJsonStrict(json_text, path);
  const JsonCursor root(document, path);
  const JsonCursor format = root.require("format");
  if (format.string() != kFormat) {
    format.fail("unsupported format " + format.describe() + " (expected \"" + kFormat + "\")");
  }
  root.expectKeys({"format", "name", "robot", "gripper", "range_finder", "v_area", "regrasp_area",
                   "frames", "state", "bodies"});

  Scene scene;
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec).lexically_normal();
  scene.source = path;
  scene.base_dir = absolute.parent_path().string();
  if (const auto name = root.optional("name")) scene.name = name->string();

  readRobot(root.require("robot"), scene);
  readGripper(root.require("gripper"), scene.gripper);
  readRangeFinder(root.require("range_finder"), scene.range_finder);
  scene.v_area = readBox(root.require("v_area"));
  scene.regrasp_area = readBox(root.require("regrasp_area"));

  MeshCache meshes;
  std::map<std::string, std::size_t> seen;
  const JsonCursor bodies = root.require("bodies");
  const auto body_fields = bodies.elements();
  std::size_t triangles = 0;
  std::set<const Polyhedron*> checked_parts;
  for (std::size_t i = 0; i < body_fields.size(); ++i) {
    Body body = readBody(body_fields[i], scene, meshes);
    const JsonCursor name = body_fields[i].require("name");
    if (body.shape.kind == Shape::Kind::Mesh && body.geometry) {
      // A part's volume and centre of mass are used (grasps, placements): a mesh that crosses
      // itself has none that mean anything. Obstacles only collide, as a surface.
      if (body.role == BodyRole::Part && checked_parts.insert(body.geometry.get()).second) {
        try {
          body.geometry->requireNoSelfIntersection("triangles");
        } catch (const InputError& e) {
          body_fields[i].require("shape").require("mesh").fail(e.what());
        }
      }
      triangles += body.geometry->triangles().size();
      if (triangles > kMaxSceneTriangles) {
        body_fields[i].require("shape").fail("the bodies' meshes hold " +
                                             std::to_string(triangles) +
                                             " triangles up to this one, more than the limit of " +
                                             std::to_string(kMaxSceneTriangles) + " for a scene");
      }
    }
    if (const auto it = seen.find(body.name); it != seen.end()) {
      name.fail("duplicate body name '" + body.name + "' (also bodies[" +
                std::to_string(it->second) + "])");
    }
    seen[body.name] = i;
    try {
      scene.addBody(std::move(body));
    } catch (const InputError& e) {
      name.fail(e.detail());
    }
  }

  if (const auto frames = root.optional("frames")) {
    for (const JsonCursor& f : frames->elements()) {
      f.expectKeys({"name", "parent", "pose"});
      NamedFrame frame;
      const JsonCursor name = f.require("name");
      frame.name = name.nonEmptyString();
      if (scene.findBody(frame.name) != nullptr || scene.findFrame(frame.name) != nullptr ||
          frame.name == "world") {
        name.fail("'" + frame.name + "' is already the name of the world, a body or a frame");
      }
      const auto parent = f.optional("parent");
      if (parent) frame.parent = parent->nonEmptyString();
      frame.pose = f.require("pose").pose();
      try {
        scene.addFrame(std::move(frame));
      } catch (const InputError& e) {
        (parent ? *parent : name).fail(e.detail());
      }
    }
  }

  if (const auto state = root.optional("state")) readState(*state, scene);
  // Where a loaded scene came from, in a form that stays valid if the working folder changes.
  scene.source = absolute.string();
  return scene;
}

Scene loadScene(const std::string& path) { return parseScene(readFile(path, kMaxJsonBytes), path); }

namespace {

Json sceneDocument(const Scene& scene, const fs::path& target) {
  Json out = Json::object();
  out["format"] = kFormat;
  if (!scene.name.empty()) out["name"] = scene.name;

  const RobotSpec& robot = scene.robot;
  Json jr = Json::object();
  jr["urdf"] = pathFor(scene, robot.urdf, robot.urdf_resolved, target);
  if (!robot.packages.empty()) {
    Json packages = Json::object();
    // Folders are absolute after loading; written relative so the workcell can move as a
    // whole.
    for (const auto& [name, folder] : robot.packages) {
      packages[name] = relativeTo(fs::path(scene.resolvePath(folder)), target);
    }
    jr["packages"] = packages;
  }
  jr["base_pose"] = poseToJson(robot.base_pose);
  jr["tool_link"] = robot.tool_link;
  jr["home"] = toJson(robot.home);
  if (!robot.srdf.empty()) jr["srdf"] = pathFor(scene, robot.srdf, robot.srdf_resolved, target);
  out["robot"] = jr;

  const GripperSpec& g = scene.gripper;
  Json jg = Json::object();
  jg["mount_pose"] = poseToJson(g.mount_pose);
  jg["opening"] = toJson(std::vector<double>{g.opening_min, g.opening_max});
  jg["finger"] = {{"size", toJson(Eigen::VectorXd(g.finger))}};
  jg["cross_piece"] = {{"size", toJson(Eigen::VectorXd(g.cross_piece))}};
  jg["force_sensor"] = {{"size", toJson(Eigen::VectorXd(g.force_sensor))}};
  jg["grip_depth"] = g.grip_depth;
  out["gripper"] = jg;

  const RangeFinderSpec& rf = scene.range_finder;
  Json jf = Json::object();
  jf["pose"] = poseToJson(rf.pose);
  jf["width"] = rf.width;
  jf["height"] = rf.height;
  jf["fx"] = rf.fx;
  jf["fy"] = rf.fy;
  jf["cx"] = rf.cx;
  jf["cy"] = rf.cy;
  jf["min_range"] = rf.min_range;
  jf["max_range"] = rf.max_range;
  jf["noise_sigma"] = rf.noise_sigma;
  out["range_finder"] = jf;

  auto box = [](const AxisBox& b) {
    Json j = Json::object();
    j["min"] = toJson(Eigen::VectorXd(b.min));
    j["max"] = toJson(Eigen::VectorXd(b.max));
    return j;
  };
  out["v_area"] = box(scene.v_area);
  out["regrasp_area"] = box(scene.regrasp_area);

  if (!scene.frames().empty()) {
    Json frames = Json::array();
    for (const NamedFrame& f : scene.frames()) {
      Json jframe = Json::object();
      jframe["name"] = f.name;
      if (f.parent != "world") jframe["parent"] = f.parent;
      jframe["pose"] = poseToJson(f.pose);
      frames.push_back(jframe);
    }
    out["frames"] = frames;
  }

  Json state = Json::object();
  if (!scene.state.q.empty()) state["q"] = toJson(scene.state.q);
  if (scene.state.gripper_opening >= 0) state["gripper_opening"] = scene.state.gripper_opening;
  if (!scene.state.known) state["known"] = false;
  if (scene.held()) {
    Json held = Json::object();
    held["part"] = *scene.held();
    held["pose_in_tool"] = poseToJson(scene.heldInTool());
    state["held"] = held;
  }
  if (!state.empty()) out["state"] = state;

  Json bodies = Json::array();
  for (const Body& b : scene.bodies()) {
    Json jb = Json::object();
    jb["name"] = b.name;
    jb["role"] = toString(b.role);
    Json shape = Json::object();
    if (b.shape.kind == Shape::Kind::Mesh) {
      shape["mesh"] = pathFor(scene, b.shape.mesh, b.shape.mesh_resolved, target);
      if (b.shape.scale != 1.0) shape["scale"] = b.shape.scale;
    } else {
      shape["box"] = toJson(Eigen::VectorXd(b.shape.box));
    }
    jb["shape"] = shape;
    jb["pose"] = poseToJson(b.pose);
    if (b.color) jb["color"] = toJson(Eigen::VectorXd(*b.color));
    bodies.push_back(jb);
  }
  out["bodies"] = bodies;
  return out;
}

}  // namespace

std::string sceneToJson(const Scene& scene, const std::string& target_dir) {
  std::error_code ec;
  const fs::path target =
      fs::absolute(target_dir.empty() ? fs::path(".") : fs::path(target_dir), ec)
          .lexically_normal();
  try {
    return formatJson(sceneDocument(scene, target));
  } catch (const std::invalid_argument& e) {
    // Only a scene built in code can hold NaN; files never do.
    throw InputError(scene.source, "", std::string("cannot write the scene: ") + e.what());
  }
}

void saveScene(const Scene& scene, const std::string& path) {
  std::error_code ec;
  const fs::path target = fs::absolute(path, ec).lexically_normal();
  writeFileAtomically(path, sceneToJson(scene, target.parent_path().string()));
}

}  // namespace handey
