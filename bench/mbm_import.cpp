#include "bench/mbm_import.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "core/common/error.hpp"
#include "core/common/format.hpp"
#include "core/robot/scene_arm.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

// A position in a parsed YAML document with its file and field path, so that every accessor
// can name both when the value is not what a MoveIt message holds there.
class Yaml {
 public:
  // YAML::Node has no move constructor: it is copied (a handle; the document is shared).
  Yaml(const YAML::Node& node, std::string file, std::string field)
      : node_(node), file_(std::move(file)), field_(std::move(field)) {}

  const YAML::Node& node() const { return node_; }
  const std::string& field() const { return field_; }

  [[noreturn]] void fail(const std::string& message) const {
    throw InputError(file_, field_, message);
  }

  std::string describe() const {
    std::string text;
    try {
      YAML::Emitter out;
      out << YAML::Flow << node_;
      text = out.c_str();
    } catch (const std::exception&) {
      text = "?";
    }
    if (text.size() > 60) text = text.substr(0, 57) + "...";
    return "'" + text + "'";
  }

  bool isMap() const { return node_.IsMap(); }
  bool isNull() const { return !node_.IsDefined() || node_.IsNull(); }

  void expectMap() const {
    if (!node_.IsMap()) fail("expected a mapping, got " + describe());
  }
  void expectKeys(std::initializer_list<const char*> allowed) const {
    expectMap();
    for (const auto& item : node_) {
      const std::string key = item.first.as<std::string>();
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* k) { return key == k; })) {
        std::string list;
        for (const char* k : allowed) list += std::string(list.empty() ? "" : ", ") + k;
        child(key).fail("unknown key (expected one of: " + list + ")");
      }
    }
  }
  bool has(const std::string& key) const { return node_.IsMap() && node_[key].IsDefined(); }
  Yaml require(const std::string& key) const {
    expectMap();
    const YAML::Node value = node_[key];
    if (!value.IsDefined()) child(key).fail("missing");
    return Yaml(value, file_, childField(key));
  }
  std::optional<Yaml> optional(const std::string& key) const {
    expectMap();
    const YAML::Node value = node_[key];
    if (!value.IsDefined() || value.IsNull()) return std::nullopt;
    return Yaml(value, file_, childField(key));
  }

  std::vector<Yaml> sequence() const {
    if (!node_.IsSequence()) fail("expected a list, got " + describe());
    std::vector<Yaml> items;
    for (std::size_t i = 0; i < node_.size(); ++i) {
      items.emplace_back(node_[i], file_, field_ + "[" + std::to_string(i) + "]");
    }
    return items;
  }
  /// A list that may be absent or null (empty then).
  static std::vector<Yaml> sequenceOrEmpty(const std::optional<Yaml>& value) {
    return value ? value->sequence() : std::vector<Yaml>{};
  }

  double number() const {
    if (!node_.IsScalar()) fail("expected a number, got " + describe());
    double value = 0.0;
    try {
      value = node_.as<double>();
    } catch (const YAML::Exception&) {
      fail("expected a number, got " + describe());
    }
    if (!std::isfinite(value)) fail("number is not finite: " + describe());
    return value;
  }
  std::vector<double> numbers() const {
    std::vector<double> values;
    for (const Yaml& item : sequence()) values.push_back(item.number());
    return values;
  }
  std::vector<double> numbers(std::size_t count) const {
    const std::vector<double> values = numbers();
    if (values.size() != count) {
      fail("expected " + std::to_string(count) + " numbers, got " + std::to_string(values.size()));
    }
    return values;
  }
  bool boolean() const {
    if (!node_.IsScalar()) fail("expected true or false, got " + describe());
    try {
      return node_.as<bool>();
    } catch (const YAML::Exception&) {
      fail("expected true or false, got " + describe());
    }
  }
  std::string string() const {
    if (node_.IsNull()) return "";
    if (!node_.IsScalar()) fail("expected a string, got " + describe());
    return node_.as<std::string>();
  }

 private:
  std::string childField(const std::string& key) const {
    return field_.empty() ? key : field_ + "." + key;
  }
  Yaml child(const std::string& key) const { return Yaml(YAML::Node(), file_, childField(key)); }

  YAML::Node node_;
  std::string file_;
  std::string field_;
};

Yaml loadYaml(const std::string& path) {
  if (!fs::is_regular_file(path)) throw InputError(path, "", "cannot read the file");
  try {
    return Yaml(YAML::LoadFile(path), path, "");
  } catch (const YAML::ParserException& e) {
    throw InputError(path, "",
                     "malformed YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                         std::to_string(e.mark.column + 1) + ": " + e.msg);
  } catch (const YAML::Exception& e) {
    throw InputError(path, "", std::string("cannot read the YAML: ") + e.what());
  }
}

// geometry_msgs/Point as [x, y, z] or {x, y, z}.
Eigen::Vector3d readPoint(const Yaml& value) {
  if (value.isMap()) {
    value.expectKeys({"x", "y", "z"});
    return {value.require("x").number(), value.require("y").number(), value.require("z").number()};
  }
  const std::vector<double> v = value.numbers(3);
  return {v[0], v[1], v[2]};
}

// geometry_msgs/Quaternion as [x, y, z, w] (the order the MotionBenchMaker files write: the
// identity is [0, 0, 0, 1]) or {x, y, z, w}. Normalised; a zero quaternion fails.
Eigen::Quaterniond readQuaternion(const Yaml& value) {
  Eigen::Vector4d xyzw;
  if (value.isMap()) {
    value.expectKeys({"x", "y", "z", "w"});
    xyzw << value.require("x").number(), value.require("y").number(), value.require("z").number(),
        value.require("w").number();
  } else {
    const std::vector<double> v = value.numbers(4);
    xyzw << v[0], v[1], v[2], v[3];
  }
  const double norm = xyzw.norm();
  if (!(norm > 1e-9)) value.fail("quaternion [x, y, z, w] has zero length");
  xyzw /= norm;
  return Eigen::Quaterniond(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
}

Pose makePose(const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  Pose pose = Pose::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = t;
  return pose;
}

// geometry_msgs/Pose: position + orientation (both optional, as a message default).
Pose readPose(const Yaml& value) {
  value.expectKeys({"position", "orientation"});
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (auto p = value.optional("position")) t = readPoint(*p);
  if (auto o = value.optional("orientation")) q = readQuaternion(*o);
  return makePose(t, q);
}

// geometry_msgs/Transform: translation + rotation.
Pose readTransform(const Yaml& value) {
  value.expectKeys({"translation", "rotation"});
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if (auto p = value.optional("translation")) t = readPoint(*p);
  if (auto o = value.optional("rotation")) q = readQuaternion(*o);
  return makePose(t, q);
}

std::string headerFrame(const Yaml& object) {
  auto header = object.optional("header");
  if (!header) return "";
  header->expectKeys({"frame_id", "stamp", "seq"});
  auto frame = header->optional("frame_id");
  return frame ? frame->string() : "";
}

// --- the arm, loaded once per robot folder --------------------------------------------------

std::string fileStamp(const std::string& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  const auto time = fs::last_write_time(path, ec);
  return std::to_string(ec ? 0 : size) + ":" +
         std::to_string(ec ? 0 : time.time_since_epoch().count());
}

ArmModelPtr sharedArm(const Scene& scene) {
  static std::mutex mutex;
  static std::map<std::string, ArmModelPtr> cache;
  std::ostringstream key;
  key.precision(17);
  key << scene.robot.urdf_resolved << "|" << fileStamp(scene.robot.urdf_resolved) << "|"
      << scene.robot.srdf_resolved << "|" << fileStamp(scene.robot.srdf_resolved) << "|"
      << scene.robot.tool_link << "|" << scene.robot.base_pose.matrix().reshaped().transpose();
  for (const auto& [name, folder] : scene.robot.packages) key << "|" << name << "=" << folder;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(key.str());
  if (it != cache.end()) return it->second;
  ArmModelPtr arm = loadSceneArm(scene);
  cache.emplace(key.str(), arm);
  return arm;
}

// --- archive extraction -----------------------------------------------------------------------

std::string shellQuote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

std::string cacheRoot() {
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != '\0') {
    return (fs::path(xdg) / "handey").string();
  }
  return fs::temp_directory_path().string();
}

std::string archiveCacheFolder(const fs::path& archive) {
  std::error_code ec;
  const auto size = fs::file_size(archive, ec);
  const auto time = fs::last_write_time(archive, ec);
  // FNV-1a of size and modification time: a changed archive gets a new folder.
  std::uint64_t hash = 1469598103934665603ULL;
  const std::string stamp =
      std::to_string(size) + ":" + std::to_string(time.time_since_epoch().count());
  for (unsigned char c : stamp) hash = (hash ^ c) * 1099511628211ULL;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return (fs::path(cacheRoot()) / ("handey-mbm-" + std::string(hex))).string();
}

std::string extractArchive(const fs::path& archive) {
  static std::mutex mutex;
  const std::lock_guard<std::mutex> lock(mutex);
  const fs::path target = archiveCacheFolder(archive);
  if (fs::is_directory(target / "problems")) return (target / "problems").string();

  static std::atomic<int> counter{0};
  const fs::path temp =
      target.string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  std::error_code ec;
  fs::create_directories(temp, ec);
  if (ec) {
    throw InputError(archive.string(), "",
                     "cannot create the extraction folder " + temp.string() + ": " + ec.message());
  }
  const std::string command =
      "tar xjf " + shellQuote(archive.string()) + " -C " + shellQuote(temp.string()) + " 2>&1";
  std::string output;
  int status = -1;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char buffer[256];
    while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) {
      if (output.size() < 2000) output += buffer;
    }
    status = ::pclose(pipe);
  }
  if (status != 0 || !fs::is_directory(temp / "problems")) {
    fs::remove_all(temp, ec);
    throw InputError(
        archive.string(), "",
        "extracting with tar failed" +
            (output.empty() ? std::string(" (no problems/ folder inside)") : ": " + output));
  }
  fs::rename(temp, target, ec);
  if (ec) {
    // Another process may have finished first; its folder is as good as ours.
    fs::remove_all(temp);
    if (!fs::is_directory(target / "problems")) {
      throw InputError(
          archive.string(), "",
          "cannot move the extracted problems to " + target.string() + ": " + ec.message());
    }
  }
  return (target / "problems").string();
}

// "scene0042.yaml" with prefix "scene" -> 42; -1 when the name is not of that form.
int problemNumber(const std::string& file_name, const std::string& prefix) {
  const std::string suffix = ".yaml";
  if (file_name.size() <= prefix.size() + suffix.size()) return -1;
  if (file_name.compare(0, prefix.size(), prefix) != 0) return -1;
  if (file_name.compare(file_name.size() - suffix.size(), suffix.size(), suffix) != 0) return -1;
  const std::string digits =
      file_name.substr(prefix.size(), file_name.size() - prefix.size() - suffix.size());
  if (digits.empty() || digits.size() > 9 ||
      !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return -1;
  }
  return std::stoi(digits);
}

// --- the planning scene -------------------------------------------------------------------------

struct SceneFrames {
  std::map<std::string, Pose> frames;  // frame name -> pose in the planning frame
  const Pose& resolve(const Yaml& object, const std::string& frame) const {
    auto it = frames.find(frame);
    if (it == frames.end()) {
      object.fail("unknown header.frame_id '" + frame + "' (known: the planning frame and " +
                  "fixed_frame_transforms)");
    }
    return it->second;
  }
};

void readPrimitives(const Yaml& object, const SceneFrames& frames, Scene& scene,
                    std::vector<MbmPrimitive>& primitives, std::set<std::string>& ids,
                    std::map<std::string, std::vector<std::string>>& bodies_of) {
  object.expectKeys({"id", "header", "pose", "type", "primitives", "primitive_poses", "meshes",
                     "mesh_poses", "planes", "plane_poses", "subframe_names", "subframe_poses",
                     "operation"});
  const std::string id = object.require("id").string();
  if (id.empty()) object.require("id").fail("a collision object needs an id");
  if (!ids.insert(id).second)
    object.require("id").fail("duplicate collision object id '" + id + "'");
  if (auto op = object.optional("operation")) {
    const std::string text = op->string();
    if (text != "0" && text != "add" && text != "ADD") {
      op->fail("only ADD (0) collision objects are supported, got " + op->describe());
    }
  }
  for (const char* unsupported : {"meshes", "planes"}) {
    if (auto list = object.optional(unsupported); list && !list->sequence().empty()) {
      list->fail("collision object '" + id + "': only box and cylinder primitives are supported");
    }
  }
  Pose object_pose = frames.resolve(object, headerFrame(object));
  if (auto pose = object.optional("pose")) object_pose = object_pose * readPose(*pose);

  const std::vector<Yaml> shapes = Yaml::sequenceOrEmpty(object.optional("primitives"));
  const std::vector<Yaml> poses = Yaml::sequenceOrEmpty(object.optional("primitive_poses"));
  if (shapes.empty()) object.fail("collision object '" + id + "' has no primitives");
  if (poses.size() != shapes.size()) {
    object.require("primitive_poses")
        .fail("expected one pose per primitive (" + std::to_string(shapes.size()) + "), got " +
              std::to_string(poses.size()));
  }
  for (std::size_t k = 0; k < shapes.size(); ++k) {
    const Yaml& shape = shapes[k];
    shape.expectKeys({"type", "dimensions"});
    const Yaml type_node = shape.require("type");
    std::string type = type_node.string();
    std::transform(type.begin(), type.end(), type.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (type == "1") type = "box";  // shape_msgs/SolidPrimitive constants
    if (type == "3") type = "cylinder";
    MbmPrimitive primitive;
    primitive.object = id;
    primitive.body = shapes.size() == 1 ? id : id + "/" + std::to_string(k);
    primitive.pose = object_pose * readPose(poses[k]);
    const Yaml dims_node = shape.require("dimensions");
    Body body;
    body.name = primitive.body;
    body.role = BodyRole::Obstacle;
    body.pose = primitive.pose;
    if (type == "box") {
      const std::vector<double> d = dims_node.numbers(3);
      primitive.type = MbmPrimitive::Type::Box;
      primitive.size = Eigen::Vector3d(d[0], d[1], d[2]);
      if (!(primitive.size.array() > 0.0).all()) dims_node.fail("box sizes must be positive");
      body.shape.kind = Shape::Kind::Box;
      body.shape.box = primitive.size;
    } else if (type == "cylinder") {
      // SolidPrimitive: CYLINDER_HEIGHT = 0, CYLINDER_RADIUS = 1; the axis is z.
      const std::vector<double> d = dims_node.numbers(2);
      const double height = d[0], radius = d[1];
      if (!(height > 0.0 && radius > 0.0)) {
        dims_node.fail("cylinder [height, radius] must be positive");
      }
      primitive.type = MbmPrimitive::Type::Cylinder;
      primitive.size = Eigen::Vector3d(2.0 * radius, 2.0 * radius, height);
      body.shape.kind = Shape::Kind::Mesh;
      body.shape.mesh = "";
      // The prism's flat sides touch the true cylinder: every point of the cylinder is inside,
      // so a configuration free here is free there too.
      const double circumscribed = radius / std::cos(kPi / kMbmCylinderSides);
      body.geometry = std::make_shared<const Polyhedron>(
          Polyhedron::cylinder(circumscribed, height, kMbmCylinderSides));
    } else {
      type_node.fail("unknown primitive type " + type_node.describe() +
                     " (box and cylinder are supported)");
    }
    scene.addBody(std::move(body));
    bodies_of[id].push_back(primitive.body);
    primitives.push_back(std::move(primitive));
  }
}

// The allowed-collision matrix: every true entry, and every name whose default entry is true
// against all the links and bodies.
void readAcm(const Yaml& acm, const ArmModel& arm, const Scene& scene,
             const std::map<std::string, std::vector<std::string>>& bodies_of,
             CollisionWorldOptions& options) {
  acm.expectKeys({"entry_names", "entry_values", "default_entry_names", "default_entry_values"});
  // A name of the matrix: a URDF link, a collision object (all its bodies), or something else
  // (a link of another robot description: ignored by the collision world).
  auto expand = [&](const std::string& name) {
    auto it = bodies_of.find(name);
    return it == bodies_of.end() ? std::vector<std::string>{name} : it->second;
  };
  std::vector<std::string> names;
  if (auto list = acm.optional("entry_names")) {
    for (const Yaml& n : list->sequence()) names.push_back(n.string());
  }
  const std::vector<Yaml> rows = Yaml::sequenceOrEmpty(acm.optional("entry_values"));
  if (rows.size() != names.size()) {
    acm.require("entry_values")
        .fail("expected " + std::to_string(names.size()) + " rows (one per entry name), got " +
              std::to_string(rows.size()));
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    // MoveIt's message: entry_values[i].enabled, or a plain list as these files write it.
    const Yaml row = rows[i].isMap() ? rows[i].require("enabled") : rows[i];
    const std::vector<Yaml> values = row.sequence();
    if (values.size() != names.size()) {
      row.fail("expected " + std::to_string(names.size()) + " values, got " +
               std::to_string(values.size()));
    }
    for (std::size_t j = 0; j < values.size(); ++j) {
      if (j == i || !values[j].boolean()) continue;
      for (const std::string& a : expand(names[i])) {
        for (const std::string& b : expand(names[j])) options.disabled_pairs.emplace_back(a, b);
      }
    }
  }
  std::vector<std::string> default_names;
  if (auto list = acm.optional("default_entry_names")) {
    for (const Yaml& n : list->sequence()) default_names.push_back(n.string());
  }
  const std::vector<Yaml> defaults = Yaml::sequenceOrEmpty(acm.optional("default_entry_values"));
  if (defaults.size() != default_names.size()) {
    acm.require("default_entry_values")
        .fail("expected " + std::to_string(default_names.size()) + " values, got " +
              std::to_string(defaults.size()));
  }
  std::vector<std::string> everything;
  for (const Link& link : arm.links()) everything.push_back(link.name);
  for (const Body& body : scene.bodies()) everything.push_back(body.name);
  for (std::size_t i = 0; i < defaults.size(); ++i) {
    if (!defaults[i].boolean()) continue;
    for (const std::string& a : expand(default_names[i])) {
      for (const std::string& b : everything) {
        if (a != b) options.disabled_pairs.emplace_back(a, b);
      }
    }
  }
  // Drop repeated pairs (the matrix is symmetric).
  auto& pairs = options.disabled_pairs;
  for (auto& [a, b] : pairs) {
    if (b < a) std::swap(a, b);
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
}

// Joint values by name into the arm's joint order. Names of other joints (the gripper's) are
// skipped; every arm joint must be there.
Eigen::VectorXd jointVector(const Yaml& joint_state, const ArmModel& arm) {
  joint_state.expectKeys({"header", "name", "position", "velocity", "effort"});
  const Yaml names_node = joint_state.require("name");
  const Yaml positions_node = joint_state.require("position");
  const std::vector<Yaml> names = names_node.sequence();
  const std::vector<Yaml> positions = positions_node.sequence();
  if (names.size() != positions.size()) {
    positions_node.fail("expected one position per name (" + std::to_string(names.size()) +
                        "), got " + std::to_string(positions.size()));
  }
  Eigen::VectorXd q = Eigen::VectorXd::Constant(arm.dof(), std::nan(""));
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string name = names[i].string();
    const double value = positions[i].number();
    const int j = arm.jointIndex(name);
    if (j >= 0) q[j] = value;
  }
  for (int j = 0; j < arm.dof(); ++j) {
    if (std::isnan(q[j])) names_node.fail("no position for joint '" + arm.joints()[j].name + "'");
  }
  return q;
}

Eigen::VectorXd readStart(const Yaml& request, const ArmModel& arm) {
  const Yaml start = request.require("start_state");
  start.expectMap();
  if (auto multi = start.optional("multi_dof_joint_state")) {
    if (auto names = multi->optional("joint_names"); names && !names->sequence().empty()) {
      names->fail("multi-DOF joints (a moving base) are not supported");
    }
  }
  return jointVector(start.require("joint_state"), arm);
}

Eigen::VectorXd readGoal(const Yaml& request, const ArmModel& arm,
                         std::vector<std::string>& warnings) {
  const Yaml goals_node = request.require("goal_constraints");
  const std::vector<Yaml> goals = goals_node.sequence();
  if (goals.empty()) goals_node.fail("no goal constraint");
  if (goals.size() > 1) {
    warnings.push_back(goals_node.field() + ": " + std::to_string(goals.size()) +
                       " alternative goals; the first is used");
  }
  const Yaml& goal = goals[0];
  goal.expectKeys({"name", "joint_constraints", "position_constraints", "orientation_constraints",
                   "visibility_constraints"});
  for (const char* other :
       {"position_constraints", "orientation_constraints", "visibility_constraints"}) {
    if (auto list = goal.optional(other); list && !list->sequence().empty()) {
      list->fail("only joint goals are supported");
    }
  }
  const Yaml joints_node = goal.require("joint_constraints");
  Eigen::VectorXd q = Eigen::VectorXd::Constant(arm.dof(), std::nan(""));
  for (const Yaml& c : joints_node.sequence()) {
    c.expectKeys({"joint_name", "position", "tolerance_above", "tolerance_below", "weight"});
    const Yaml name_node = c.require("joint_name");
    const std::string name = name_node.string();
    const double value = c.require("position").number();
    const int j = arm.jointIndex(name);
    if (j < 0) name_node.fail("joint '" + name + "' is not a joint of the arm");
    if (!std::isnan(q[j])) name_node.fail("joint '" + name + "' is constrained twice");
    q[j] = value;
  }
  for (int j = 0; j < arm.dof(); ++j) {
    if (std::isnan(q[j])) {
      joints_node.fail("no constraint for joint '" + arm.joints()[j].name + "'");
    }
  }
  return q;
}

void warnOutsideLimits(const Eigen::VectorXd& q, const ArmModel& arm, const std::string& what,
                       std::vector<std::string>& warnings) {
  for (int j = 0; j < arm.dof(); ++j) {
    const Joint& joint = arm.joints()[j];
    if (q[j] < joint.lower - 1e-9 || q[j] > joint.upper + 1e-9) {
      warnings.push_back(what + ": joint " + joint.name + " at " + shortNumber(q[j], 12) +
                         " is outside its limits [" + shortNumber(joint.lower, 12) + ", " +
                         shortNumber(joint.upper, 12) + "]");
    }
  }
}

}  // namespace

std::string mbmProblemsFolder(const std::string& dir) {
  const fs::path root(dir);
  if (fs::is_directory(root / "problems")) return fs::absolute(root / "problems").string();
  const fs::path archive = root / "problems.tar.bz2";
  if (fs::is_regular_file(archive)) return extractArchive(fs::absolute(archive));
  throw InputError(
      dir, "problems",
      "neither a problems/ folder nor problems.tar.bz2 in the MotionBenchMaker folder");
}

std::vector<MbmProblemRef> listMbmProblems(const std::string& dir) {
  const fs::path folder = mbmProblemsFolder(dir);
  std::vector<MbmProblemRef> refs;
  std::vector<fs::path> scenarios;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.is_directory()) scenarios.push_back(entry.path());
  }
  std::sort(scenarios.begin(), scenarios.end());
  for (const fs::path& scenario : scenarios) {
    std::map<int, std::string> scenes, requests;
    for (const auto& entry : fs::directory_iterator(scenario)) {
      if (!entry.is_regular_file()) continue;
      const std::string name = entry.path().filename().string();
      if (const int i = problemNumber(name, "scene"); i >= 0) scenes[i] = entry.path().string();
      if (const int i = problemNumber(name, "request"); i >= 0) {
        requests[i] = entry.path().string();
      }
    }
    for (const auto& [index, path] : scenes) {
      if (!requests.count(index)) {
        throw InputError(path, "",
                         "no matching request file (request" + path.substr(path.size() - 9, 4) +
                             ".yaml) beside it");
      }
      MbmProblemRef ref;
      ref.scenario = scenario.filename().string();
      ref.index = index;
      ref.scene_path = fs::absolute(path).string();
      ref.request_path = fs::absolute(requests[index]).string();
      refs.push_back(std::move(ref));
    }
    for (const auto& [index, path] : requests) {
      if (!scenes.count(index)) throw InputError(path, "", "no matching scene file beside it");
    }
  }
  if (refs.empty()) throw InputError(folder.string(), "", "no sceneNNNN.yaml problem found");
  return refs;
}

MotionRequest MbmProblem::request(double time_limit_s) const {
  MotionRequest r;
  r.start = start;
  r.goal = goal;
  r.time_limit_s = time_limit_s;
  return r;
}

MbmProblem loadMbmProblem(const MbmProblemRef& ref, const std::string& robot_dir) {
  MbmProblem problem;
  problem.ref = ref;
  const fs::path robot = fs::absolute(robot_dir);

  Scene& scene = problem.scene;
  scene.name = ref.scenario + "/" + std::to_string(ref.index);
  scene.source = ref.scene_path;
  scene.base_dir = robot.string();
  scene.robot.urdf = "ur5.urdf";
  scene.robot.urdf_resolved = (robot / "ur5.urdf").string();
  if (fs::is_regular_file(robot / "ur5.srdf")) {
    scene.robot.srdf = "ur5.srdf";
    scene.robot.srdf_resolved = (robot / "ur5.srdf").string();
  }
  // package://meshes/... names the robot folder's meshes/ (plain relative URIs resolve
  // against the URDF's folder, which is the same place).
  scene.robot.packages["meshes"] = (robot / "meshes").string();
  scene.robot.tool_link = "tool0";
  const ArmModelPtr arm = sharedArm(scene);
  scene.robot.home.assign(arm->dof(), 0.0);

  const Yaml doc = loadYaml(ref.scene_path);
  doc.expectMap();
  SceneFrames frames;
  frames.frames[""] = Pose::Identity();
  if (!arm->links().empty()) {
    for (const std::string& root : arm->links().front().urdf_links) {
      frames.frames[root] = arm->basePose();
    }
  }
  for (const Yaml& t : Yaml::sequenceOrEmpty(doc.optional("fixed_frame_transforms"))) {
    t.expectKeys({"header", "child_frame_id", "transform"});
    const std::string child = t.require("child_frame_id").string();
    const std::string parent = headerFrame(t);
    const Pose& parent_pose = frames.resolve(t, parent);
    frames.frames[child] = parent_pose * readTransform(t.require("transform"));
  }
  if (auto padding = doc.optional("link_padding"); padding && !padding->sequence().empty()) {
    problem.warnings.push_back(padding->field() + ": link padding is not applied");
  }
  if (auto scale = doc.optional("link_scale"); scale && !scale->sequence().empty()) {
    problem.warnings.push_back(scale->field() + ": link scale is not applied");
  }

  std::set<std::string> ids;
  std::map<std::string, std::vector<std::string>> bodies_of;
  if (auto world = doc.optional("world")) {
    world->expectKeys({"collision_objects", "octomap"});
    if (auto octomap = world->optional("octomap")) {
      problem.warnings.push_back(octomap->field() + ": octomaps are not imported");
    }
    for (const Yaml& object : Yaml::sequenceOrEmpty(world->optional("collision_objects"))) {
      readPrimitives(object, frames, scene, problem.primitives, ids, bodies_of);
    }
  }

  problem.options.with_gripper = false;
  if (auto acm = doc.optional("allowed_collision_matrix")) {
    readAcm(*acm, *arm, scene, bodies_of, problem.options);
  }

  const Yaml request = loadYaml(ref.request_path);
  request.expectMap();
  problem.start = readStart(request, *arm);
  problem.goal = readGoal(request, *arm, problem.warnings);
  warnOutsideLimits(problem.start, *arm, ref.request_path + ": start_state", problem.warnings);
  warnOutsideLimits(problem.goal, *arm, ref.request_path + ": goal_constraints", problem.warnings);
  scene.state.q.assign(problem.start.data(), problem.start.data() + problem.start.size());
  return problem;
}

CollisionWorld makeMbmWorld(const MbmProblem& problem) {
  // The first world of each arm lends its link shapes to the later ones (hundreds per arm in
  // a run). sharedArm keeps every arm alive for the process, so its address names it.
  static std::mutex mutex;
  static std::map<const ArmModel*, CollisionWorld> first;
  const ArmModelPtr arm = sharedArm(problem.scene);
  {
    const std::lock_guard<std::mutex> lock(mutex);
    const auto found = first.find(arm.get());
    if (found != first.end()) return CollisionWorld(found->second, problem.scene, problem.options);
  }
  CollisionWorld world(arm, Gripper(problem.scene.gripper), problem.scene, problem.options);
  const std::lock_guard<std::mutex> lock(mutex);
  first.emplace(arm.get(), world);
  return world;
}

bool moveMbmWorld(CollisionWorld& world, const MbmProblem& built_for, const MbmProblem& problem) {
  const auto& a = built_for.primitives;
  const auto& b = problem.primitives;
  if (a.size() != b.size() || built_for.scene.bodies().size() != problem.scene.bodies().size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].object != b[i].object || a[i].body != b[i].body || a[i].type != b[i].type ||
        a[i].size != b[i].size) {
      return false;
    }
  }
  const CollisionWorldOptions& oa = built_for.options;
  const CollisionWorldOptions& ob = problem.options;
  if (oa.with_gripper != ob.with_gripper || oa.link_convex_hulls != ob.link_convex_hulls ||
      oa.always_touching_samples != ob.always_touching_samples ||
      oa.disabled_pairs != ob.disabled_pairs) {
    return false;
  }
  if (problem.scene.robot.urdf_resolved != built_for.scene.robot.urdf_resolved ||
      problem.scene.robot.srdf_resolved != built_for.scene.robot.srdf_resolved ||
      !problem.scene.robot.base_pose.isApprox(built_for.scene.robot.base_pose, 0.0)) {
    return false;
  }
  // Link-body pairs the world does not check although the options do not name the body: left
  // out at construction for the old poses (the root link never moves and is never checked).
  std::set<std::string> named;
  for (const auto& [x, y] : ob.disabled_pairs) named.insert(x), named.insert(y);
  const auto& links = world.arm().links();
  for (std::size_t k = 1; k < links.size(); ++k) {
    if (links[k].collision.empty()) continue;
    for (const MbmPrimitive& p : a) {
      if (!named.count(p.body) && world.isDisabled(links[k].name, p.body)) return false;
    }
  }
  for (const MbmPrimitive& p : b) world.setBodyPose(p.body, p.pose);
  return true;
}

}  // namespace handey
