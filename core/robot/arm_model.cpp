#include "core/robot/arm_model.hpp"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <set>
#include <sstream>

#include "core/common/error.hpp"
#include "core/geometry/mesh_limits.hpp"
#include "core/robot/urdf_limits.hpp"

namespace handey {
namespace {

namespace fs = std::filesystem;

constexpr double kTwoPi = 2.0 * M_PI;

std::string inQuotes(const std::string& s) { return "'" + s + "'"; }

std::string joinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string readText(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "", what + " file not found");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (!ec && size > kMaxUrdfBytes) {
    throw InputError(path, "",
                     "is " + std::to_string(size) + " bytes, more than the limit of " +
                         std::to_string(kMaxUrdfBytes) + " for " + (what == "URDF" ? "a " : "an ") +
                         what + " file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open the " + what + " file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// urdfdom reports why a file does not parse only through console_bridge; collect those lines
// so the InputError can say it. The handler is process-global, hence the mutex.
class LogCapture : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) lines.push_back(text);
  }
  std::vector<std::string> lines;
};

}  // namespace

void checkXmlDepth(const std::string& path, const std::string& text, int max_depth) {
  // TinyXML (under urdfdom) parses elements recursively: a file of deeply nested elements
  // overflows the stack. Counted here first, linearly: comments, CDATA, declarations and
  // processing instructions skipped, quoted attribute values skipped inside tags.
  int depth = 0, line = 1;
  const size_t n = text.size();
  const auto skipTo = [&](size_t from, const char* end) {
    const size_t at = text.find(end, from);
    const size_t stop = at == std::string::npos ? n : at + std::strlen(end);
    line += static_cast<int>(std::count(text.begin() + static_cast<long>(from),
                                        text.begin() + static_cast<long>(stop), '\n'));
    return stop;
  };
  for (size_t i = 0; i < n;) {
    const char c = text[i];
    if (c == '\n') ++line;
    if (c != '<') {
      ++i;
      continue;
    }
    if (text.compare(i, 4, "<!--") == 0) {
      i = skipTo(i, "-->");
    } else if (text.compare(i, 9, "<![CDATA[") == 0) {
      i = skipTo(i, "]]>");
    } else if (text.compare(i, 2, "<?") == 0) {
      i = skipTo(i, "?>");
    } else if (text.compare(i, 2, "<!") == 0) {
      i = skipTo(i, ">");
    } else {
      // A tag: to its '>' outside quotes.
      const bool closing = i + 1 < n && text[i + 1] == '/';
      size_t j = i + 1;
      char quote = 0;
      for (; j < n; ++j) {
        const char d = text[j];
        if (d == '\n') ++line;
        if (quote != 0) {
          if (d == quote) quote = 0;
        } else if (d == '"' || d == '\'') {
          quote = d;
        } else if (d == '>') {
          break;
        }
      }
      const bool self_closing = j < n && j > i && text[j - 1] == '/';
      if (closing) {
        depth = std::max(0, depth - 1);
      } else if (!self_closing) {
        if (++depth > max_depth) {
          throw InputError(path, "line " + std::to_string(line),
                           "elements are nested more than " + std::to_string(max_depth) +
                               " deep: refused before parsing (a robot description needs "
                               "fewer than 10)");
        }
      }
      i = j + 1;
    }
  }
}

namespace {

// urdfdom builds the link tree from the joints without checking that it is a tree: a link that
// is the child of two joints, or joints that close a loop, give it a cycle of shared pointers
// (leaked when the model is dropped) that the chain walks below would follow for ever. So the
// joints are checked on the XML first. Malformed XML is left to urdfdom, whose message says more.
void checkJointTree(const std::string& path, const std::string& text) {
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error() || doc.RootElement() == nullptr) return;
  struct Parent {
    std::string link;
    std::string joint;
  };
  std::map<std::string, Parent> parent_of;  // child link -> its parent link and joint
  for (const TiXmlElement* j = doc.RootElement()->FirstChildElement("joint"); j != nullptr;
       j = j->NextSiblingElement("joint")) {
    const TiXmlElement* parent = j->FirstChildElement("parent");
    const TiXmlElement* child = j->FirstChildElement("child");
    const char* p = parent != nullptr ? parent->Attribute("link") : nullptr;
    const char* c = child != nullptr ? child->Attribute("link") : nullptr;
    if (p == nullptr || c == nullptr) continue;  // urdfdom refuses the joint itself
    const std::string joint = j->Attribute("name") != nullptr ? j->Attribute("name") : "";
    const auto [it, inserted] = parent_of.emplace(c, Parent{p, joint});
    if (!inserted) {
      throw InputError(path, "joint " + inQuotes(joint),
                       "link " + inQuotes(c) + " is already the child of joint " +
                           inQuotes(it->second.joint) + "; a link has one parent joint");
    }
  }
  // Walk up from every link; a walk that meets a link of its own path has found a loop.
  std::map<std::string, int> state;  // 1: on the current walk, 2: known to reach a root
  for (const auto& entry : parent_of) {
    std::vector<std::string> walk;
    for (std::string link = entry.first; state[link] == 0;) {
      state[link] = 1;
      walk.push_back(link);
      const auto up = parent_of.find(link);
      if (up == parent_of.end()) break;
      link = up->second.link;
      if (state[link] == 1) {
        throw InputError(path, "joint " + inQuotes(parent_of.at(link).joint),
                         "the joints form a loop through link " + inQuotes(link) +
                             "; a URDF's links form a tree");
      }
    }
    for (const auto& link : walk) state[link] = 2;
  }
}

urdf::ModelInterfaceSharedPtr parseUrdfText(const std::string& path, const std::string& text) {
  checkXmlDepth(path, text, kMaxXmlDepth);
  checkJointTree(path, text);
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  LogCapture capture;
  console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  std::string exception_text;
  try {
    model = urdf::parseURDF(text);
  } catch (const std::exception& e) {
    exception_text = e.what();
  }
  console_bridge::useOutputHandler(previous);
  if (!model) {
    // Malformed XML: say where, as urdfdom does not.
    TiXmlDocument doc;
    doc.Parse(text.c_str());
    if (doc.Error()) {
      throw InputError(path, "line " + std::to_string(doc.ErrorRow()),
                       std::string("does not parse as XML: ") + doc.ErrorDesc());
    }
    std::string why = exception_text;
    for (const auto& line : capture.lines) why += (why.empty() ? "" : "; ") + line;
    throw InputError(path, "", "does not parse as URDF" + (why.empty() ? "" : ": " + why));
  }
  return model;
}

Pose toPose(const urdf::Pose& p) {
  Pose out = Pose::Identity();
  out.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  Eigen::Quaterniond quat(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  out.linear() = quat.normalized().toRotationMatrix();
  return out;
}

// Disabled collision pairs of an SRDF (MoveIt format): <disable_collisions link1 link2/>.
std::vector<std::pair<std::string, std::string>> readSrdfPairs(const std::string& path) {
  const std::string text = readText(path, "SRDF");
  checkXmlDepth(path, text, kMaxXmlDepth);
  TiXmlDocument doc;
  doc.Parse(text.c_str());
  if (doc.Error()) {
    throw InputError(path, "line " + std::to_string(doc.ErrorRow()),
                     std::string("does not parse as XML: ") + doc.ErrorDesc());
  }
  const TiXmlElement* robot = doc.RootElement();
  if (robot == nullptr || std::string(robot->Value()) != "robot") {
    throw InputError(path, "", "an SRDF must have a <robot> root element");
  }
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const TiXmlElement* e = robot->FirstChildElement("disable_collisions"); e != nullptr;
       e = e->NextSiblingElement("disable_collisions")) {
    const char* a = e->Attribute("link1");
    const char* b = e->Attribute("link2");
    if (a == nullptr || b == nullptr) {
      throw InputError(path, "disable_collisions (line " + std::to_string(e->Row()) + ")",
                       "needs both link1 and link2 attributes");
    }
    pairs.emplace_back(a, b);
  }
  return pairs;
}

// One URDF geometry element read into our types, before merging.
struct ElementSource {
  urdf::GeometrySharedPtr geometry;
  Pose origin;
  Eigen::Vector3d color = Eigen::Vector3d(0.7, 0.7, 0.7);
};

// Reads the URDF into an ArmModel's parts; one instance per loadUrdf call.
class UrdfReader {
 public:
  UrdfReader(std::string path, const UrdfOptions& options)
      : path_(std::move(path)), options_(options) {
    std::error_code ec;
    const fs::path absolute = fs::absolute(path_, ec);
    urdf_dir_ = (ec ? fs::path(path_) : absolute).parent_path();
  }

  const std::string& path() const { return path_; }

  // The absolute file a mesh URI points to. Throws naming the URI and the link when the
  // package is unknown or the URI scheme unsupported.
  std::string resolveUri(const std::string& uri, const std::string& link) const {
    const std::string field = "link " + inQuotes(link) + " mesh";
    static const std::string kPackage = "package://";
    static const std::string kFile = "file://";
    fs::path resolved;
    if (uri.rfind(kPackage, 0) == 0) {
      const std::string rest = uri.substr(kPackage.size());
      const size_t slash = rest.find('/');
      if (slash == std::string::npos || slash == 0) {
        throw InputError(path_, field,
                         "malformed URI " + inQuotes(uri) + " (expected package://NAME/path)");
      }
      const std::string package = rest.substr(0, slash);
      const std::string inside = rest.substr(slash + 1);
      fs::path root;
      const auto found = options_.packages.find(package);
      if (found != options_.packages.end()) {
        root = found->second;
      } else {
        for (const auto& dir : options_.package_search_path) {
          std::error_code ec;
          if (fs::is_directory(fs::path(dir) / package, ec)) {
            root = fs::path(dir) / package;
            break;
          }
        }
      }
      if (root.empty()) {
        throw InputError(path_, field,
                         "cannot resolve " + inQuotes(uri) + ": package " + inQuotes(package) +
                             " is neither in the package map nor a folder of the package "
                             "search path [" +
                             joinNames(options_.package_search_path) + "]");
      }
      resolved = root / inside;
    } else if (uri.rfind(kFile, 0) == 0) {
      resolved = uri.substr(kFile.size());
    } else if (uri.find("://") != std::string::npos) {
      throw InputError(path_, field,
                       "unsupported URI scheme in " + inQuotes(uri) +
                           " (package://, file:// and plain paths are understood)");
    } else {
      resolved = uri;
    }
    if (resolved.is_relative()) resolved = urdf_dir_ / resolved;
    return resolved.lexically_normal().string();
  }

  // Shape of one URDF geometry element, or null for a mesh when meshes are not loaded.
  PolyhedronPtr shape(const urdf::Geometry& geometry, const std::string& link) {
    const std::string field = "link " + inQuotes(link);
    auto positive = [&](double v, const std::string& what) {
      if (!(std::isfinite(v) && v > 0.0)) {
        throw InputError(path_, field, what + " must be positive, got " + std::to_string(v));
      }
    };
    switch (geometry.type) {
      case urdf::Geometry::MESH: {
        const auto& mesh = static_cast<const urdf::Mesh&>(geometry);
        const Eigen::Vector3d scale(mesh.scale.x, mesh.scale.y, mesh.scale.z);
        for (int i = 0; i < 3; ++i) {
          if (!std::isfinite(scale[i]) || scale[i] == 0.0) {
            throw InputError(path_, field + " mesh " + inQuotes(mesh.filename),
                             "scale must be finite and non-zero");
          }
        }
        if (!options_.load_meshes) return nullptr;
        const std::string file = resolveUri(mesh.filename, link);
        const auto key =
            std::make_pair(file, std::array<double, 3>{scale.x(), scale.y(), scale.z()});
        const auto cached = mesh_cache_.find(key);
        if (cached != mesh_cache_.end()) return cached->second;
        std::error_code ec;
        if (!fs::is_regular_file(file, ec)) {
          throw InputError(path_, field + " mesh",
                           "mesh file not found: " + file +
                               (file == mesh.filename ? "" : " (from " + mesh.filename + ")"));
        }
        PolyhedronPtr loaded;
        try {
          loaded = std::make_shared<const Polyhedron>(Polyhedron::loadMesh(file, scale));
        } catch (const InputError& e) {
          throw InputError(path_, field + " mesh", e.what());
        }
        mesh_triangles_ += loaded->triangles().size();
        if (mesh_triangles_ > kMaxSceneTriangles) {
          throw InputError(path_, field + " mesh",
                           "the links' meshes hold " + std::to_string(mesh_triangles_) +
                               " triangles up to this one, more than the limit of " +
                               std::to_string(kMaxSceneTriangles) + " for a robot");
        }
        mesh_cache_.emplace(key, loaded);
        return loaded;
      }
      case urdf::Geometry::BOX: {
        const auto& box = static_cast<const urdf::Box&>(geometry);
        positive(box.dim.x, "box size x");
        positive(box.dim.y, "box size y");
        positive(box.dim.z, "box size z");
        return std::make_shared<const Polyhedron>(
            Polyhedron::box(Eigen::Vector3d(box.dim.x, box.dim.y, box.dim.z)));
      }
      case urdf::Geometry::CYLINDER: {
        const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
        positive(cylinder.radius, "cylinder radius");
        positive(cylinder.length, "cylinder length");
        return std::make_shared<const Polyhedron>(
            Polyhedron::cylinder(cylinder.radius, cylinder.length));
      }
      case urdf::Geometry::SPHERE: {
        const auto& sphere = static_cast<const urdf::Sphere&>(geometry);
        positive(sphere.radius, "sphere radius");
        return std::make_shared<const Polyhedron>(Polyhedron::sphere(sphere.radius));
      }
    }
    throw InputError(path_, field, "unknown geometry type");
  }

 private:
  std::string path_;
  const UrdfOptions& options_;
  fs::path urdf_dir_;
  std::map<std::pair<std::string, std::array<double, 3>>, PolyhedronPtr> mesh_cache_;
  std::size_t mesh_triangles_ = 0;  // of the meshes loaded so far (kMaxSceneTriangles)
};

bool isMoving(const urdf::Joint& joint) { return joint.type != urdf::Joint::FIXED; }

const char* jointTypeName(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE:
      return "revolute";
    case urdf::Joint::CONTINUOUS:
      return "continuous";
    case urdf::Joint::PRISMATIC:
      return "prismatic";
    case urdf::Joint::FLOATING:
      return "floating";
    case urdf::Joint::PLANAR:
      return "planar";
    case urdf::Joint::FIXED:
      return "fixed";
    default:
      return "unknown";
  }
}

bool supportedInChain(const urdf::Joint& joint) {
  return joint.type == urdf::Joint::REVOLUTE || joint.type == urdf::Joint::CONTINUOUS ||
         joint.type == urdf::Joint::FIXED;
}

// Links from the root to `tip`, root first.
std::vector<urdf::LinkConstSharedPtr> pathFromRoot(const urdf::ModelInterface& model,
                                                   urdf::LinkConstSharedPtr tip) {
  std::vector<urdf::LinkConstSharedPtr> path;
  for (auto link = tip; link; link = link->getParent()) {
    path.push_back(link);
    if (link == model.getRoot()) break;
  }
  std::reverse(path.begin(), path.end());
  return path;
}

// Default tool link: the leaf reached through the most moving joints along a chain of
// supported joints; ties go to fewer fixed joints, then to the alphabetically first name.
std::string defaultToolLink(const urdf::ModelInterface& model) {
  std::string best;
  int best_moving = -1;
  int best_fixed = 0;
  std::function<void(const urdf::LinkConstSharedPtr&, int, int)> visit =
      [&](const urdf::LinkConstSharedPtr& link, int moving, int fixed) {
        bool leaf = true;
        for (const auto& joint : link->child_joints) {
          if (!supportedInChain(*joint)) continue;
          const auto child = model.getLink(joint->child_link_name);
          if (!child) continue;
          leaf = false;
          visit(child, moving + (isMoving(*joint) ? 1 : 0), fixed + (isMoving(*joint) ? 0 : 1));
        }
        if (!leaf) return;
        if (moving > best_moving || (moving == best_moving && fixed < best_fixed) ||
            (moving == best_moving && fixed == best_fixed && link->name < best)) {
          best = link->name;
          best_moving = moving;
          best_fixed = fixed;
        }
      };
  visit(model.getRoot(), 0, 0);
  return best;
}

Eigen::Vector3d materialColor(const urdf::ModelInterface& model, const urdf::Visual& visual) {
  urdf::MaterialSharedPtr material = visual.material;
  if (!material && !visual.material_name.empty())
    material = model.getMaterial(visual.material_name);
  if (!material) return Eigen::Vector3d(0.7, 0.7, 0.7);
  const auto& c = material->color;
  const Eigen::Vector3d rgb(c.r, c.g, c.b);
  // A material given only by a texture has colour (0, 0, 0, 0): keep the default grey.
  if (!rgb.allFinite() || (rgb.isZero() && c.a == 0.0f)) return Eigen::Vector3d(0.7, 0.7, 0.7);
  return rgb;
}

}  // namespace

std::shared_ptr<const ArmModel> ArmModel::loadUrdf(const std::string& path,
                                                   const UrdfOptions& options) {
  const std::string text = readText(path, "URDF");
  const urdf::ModelInterfaceSharedPtr model = parseUrdfText(path, text);
  HANDEY_THROW_UNLESS(model->getRoot() != nullptr, path, "", "the URDF has no root link");
  UrdfReader reader(path, options);

  auto arm = std::make_shared<ArmModel>();
  arm->name_ = model->getName();
  arm->source_ = path;
  HANDEY_THROW_UNLESS(isFinite(options.base_pose), path, "base_pose", "must be finite");
  arm->base_pose_ = options.base_pose;

  // The tool chain.
  arm->tool_link_ = options.tool_link.empty() ? defaultToolLink(*model) : options.tool_link;
  const urdf::LinkConstSharedPtr tool = model->getLink(arm->tool_link_);
  if (!tool) {
    std::vector<std::string> names;
    std::vector<urdf::LinkSharedPtr> links;
    model->getLinks(links);
    for (const auto& l : links) names.push_back(l->name);
    std::sort(names.begin(), names.end());
    throw InputError(
        path, "tool_link",
        "unknown link " + inQuotes(arm->tool_link_) + " (links: " + joinNames(names) + ")");
  }
  const std::vector<urdf::LinkConstSharedPtr> chain = pathFromRoot(*model, tool);
  std::set<std::string> on_chain;
  for (const auto& l : chain) on_chain.insert(l->name);

  // Groups: the root link and each link moved by a chain joint, with the URDF links fixed to
  // them. in_group[name] = pose of the URDF link in its group's frame.
  struct Member {
    urdf::LinkConstSharedPtr link;
    Pose in_group;
  };
  std::vector<std::vector<Member>> groups(1);
  groups[0].push_back({chain[0], Pose::Identity()});
  Pose fixed_since_group = Pose::Identity();  // last chain link in its group's frame
  std::vector<std::string> velocity_missing;
  for (size_t k = 1; k < chain.size(); ++k) {
    const urdf::Joint& joint = *chain[k]->parent_joint;
    if (!supportedInChain(joint)) {
      throw InputError(path, "joint " + inQuotes(joint.name),
                       std::string("type ") + jointTypeName(joint.type) +
                           " is not supported on the tool chain (revolute, continuous and fixed "
                           "joints only)");
    }
    const Pose origin = toPose(joint.parent_to_joint_origin_transform);
    if (!isMoving(joint)) {
      fixed_since_group = fixed_since_group * origin;
      groups.back().push_back({chain[k], fixed_since_group});
      continue;
    }
    Joint j;
    j.name = joint.name;
    j.child_link = chain[k]->name;
    j.origin = fixed_since_group * origin;
    const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
    if (!axis.allFinite() || axis.norm() < 1e-12) {
      throw InputError(path, "joint " + inQuotes(joint.name), "axis must be a non-zero vector");
    }
    j.axis = axis.normalized();
    if (joint.type == urdf::Joint::CONTINUOUS) {
      j.continuous = true;
      j.lower = -kTwoPi;
      j.upper = kTwoPi;
    } else {
      HANDEY_THROW_UNLESS(joint.limits != nullptr, path, "joint " + inQuotes(joint.name),
                          "a revolute joint needs <limit lower upper>");
      j.lower = joint.limits->lower;
      j.upper = joint.limits->upper;
      if (!(std::isfinite(j.lower) && std::isfinite(j.upper) && j.lower <= j.upper)) {
        throw InputError(path, "joint " + inQuotes(joint.name) + " limit",
                         "lower " + std::to_string(j.lower) + " must not exceed upper " +
                             std::to_string(j.upper));
      }
    }
    if (joint.limits && std::isfinite(joint.limits->velocity) && joint.limits->velocity > 0.0) {
      j.max_velocity = joint.limits->velocity;
    } else {
      velocity_missing.push_back(joint.name);
    }
    arm->joints_.push_back(j);
    groups.emplace_back();
    groups.back().push_back({chain[k], Pose::Identity()});
    fixed_since_group = Pose::Identity();
  }
  arm->tool_offset_ = fixed_since_group;

  // Off-chain subtrees: fixed ones are merged into their group, moving ones are left out.
  std::vector<std::string> left_out;
  for (auto& group : groups) {
    for (size_t m = 0; m < group.size(); ++m) {  // group grows while we walk it
      const Member member = group[m];
      for (const auto& joint : member.link->child_joints) {
        if (on_chain.count(joint->child_link_name) != 0) continue;
        const auto child = model->getLink(joint->child_link_name);
        if (!child) continue;
        if (!isMoving(*joint)) {
          group.push_back(
              {child, member.in_group * toPose(joint->parent_to_joint_origin_transform)});
        } else {
          left_out.push_back(child->name + " (beyond " + jointTypeName(joint->type) + " joint " +
                             joint->name + ")");
        }
      }
    }
  }

  // Geometry, group by group, re-expressed in the group's frame.
  std::vector<std::string> visual_as_collision;
  std::vector<std::string> visual_missing;
  for (size_t g = 0; g < groups.size(); ++g) {
    Link link;
    auto has_geometry = [](const urdf::Link& l) {
      return !l.visual_array.empty() || !l.collision_array.empty() || l.visual || l.collision;
    };
    if (g == 0) {
      // The root is often an empty "world" link: name the group after the first member that
      // carries geometry, which is the name users and SRDFs know.
      link.name = groups[0][0].link->name;
      for (const auto& member : groups[0]) {
        if (has_geometry(*member.link)) {
          link.name = member.link->name;
          break;
        }
      }
    } else {
      link.name = groups[g][0].link->name;
    }
    for (const auto& member : groups[g]) {
      const urdf::Link& l = *member.link;
      link.urdf_links.push_back(l.name);
      std::vector<urdf::VisualSharedPtr> visuals = l.visual_array;
      if (visuals.empty() && l.visual) visuals.push_back(l.visual);
      std::vector<urdf::CollisionSharedPtr> collisions = l.collision_array;
      if (collisions.empty() && l.collision) collisions.push_back(l.collision);

      std::vector<LinkGeometry> collision;
      for (const auto& c : collisions) {
        if (!c || !c->geometry) continue;
        LinkGeometry geometry;
        geometry.shape = reader.shape(*c->geometry, l.name);
        geometry.origin = member.in_group * toPose(c->origin);
        if (geometry.shape) collision.push_back(geometry);
      }
      std::vector<LinkGeometry> visual;
      bool visual_failed = false;
      for (const auto& v : visuals) {
        if (!v || !v->geometry) continue;
        LinkGeometry geometry;
        geometry.origin = member.in_group * toPose(v->origin);
        geometry.color = materialColor(*model, *v);
        if (collisions.empty()) {
          geometry.shape = reader.shape(*v->geometry, l.name);  // needed: errors are fatal
        } else {
          // A missing visual mesh is not fatal when collision geometry can be shown instead
          // (published URDFs often ship only the collision meshes).
          try {
            geometry.shape = reader.shape(*v->geometry, l.name);
          } catch (const InputError& e) {
            visual_failed = true;
            visual_missing.push_back(e.field() + ": " + e.detail());
            break;
          }
        }
        if (geometry.shape) visual.push_back(geometry);
      }
      if (visual_failed) {
        const Eigen::Vector3d color =
            visual.empty() ? Eigen::Vector3d(0.7, 0.7, 0.7) : visual.front().color;
        visual = collision;
        for (auto& geometry : visual) geometry.color = color;
      }
      if (collisions.empty() && !visuals.empty()) {
        visual_as_collision.push_back(l.name);
        collision = visual;
      }
      link.visual.insert(link.visual.end(), visual.begin(), visual.end());
      link.collision.insert(link.collision.end(), collision.begin(), collision.end());
    }
    arm->links_.push_back(std::move(link));
  }

  // Warnings, one line per kind, naming what they are about.
  if (!visual_as_collision.empty()) {
    arm->warnings_.push_back(path + ": no <collision> geometry for links " +
                             joinNames(visual_as_collision) +
                             ": their visual geometry is used for collision");
  }
  for (const auto& missing : visual_missing) {
    arm->warnings_.push_back(path + ": visual of " + missing +
                             "; collision geometry shown instead");
  }
  {
    std::vector<std::string> mimics;
    std::vector<urdf::LinkSharedPtr> all_links;
    model->getLinks(all_links);
    for (const auto& l : all_links) {
      if (l->parent_joint && l->parent_joint->mimic) {
        mimics.push_back(l->parent_joint->name + " (mimics " + l->parent_joint->mimic->joint_name +
                         ")");
      }
    }
    if (!mimics.empty()) {
      arm->warnings_.push_back(path + ": mimic relations ignored for joints " + joinNames(mimics));
    }
  }
  if (!left_out.empty()) {
    arm->warnings_.push_back(
        path + ": links off the chain to " + arm->tool_link_ +
        " behind moving joints are not part of the arm model: " + joinNames(left_out));
  }
  if (!velocity_missing.empty()) {
    arm->warnings_.push_back(path + ": joints " + joinNames(velocity_missing) +
                             " give no velocity limit: 1 rad/s assumed");
  }

  arm->finishSetup();

  // Disabled self-collision pairs: adjacent links (also across links with no collision
  // geometry, which cannot separate their neighbours), then the SRDF's.
  std::set<std::pair<int, int>> disabled;
  const int n = static_cast<int>(arm->links_.size());
  int previous_solid = -1;
  for (int i = 0; i < n; ++i) {
    if (i > 0) disabled.insert({i - 1, i});
    if (arm->links_[i].collision.empty()) continue;
    if (previous_solid >= 0) disabled.insert({previous_solid, i});
    previous_solid = i;
  }
  if (!options.srdf.empty()) {
    std::vector<std::string> unknown;
    for (const auto& [a, b] : readSrdfPairs(options.srdf)) {
      const int ia = arm->linkIndex(a);
      const int ib = arm->linkIndex(b);
      for (const auto& name : {a, b}) {
        if (!model->getLink(name)) unknown.push_back(name);
      }
      if (ia < 0 || ib < 0 || ia == ib) continue;  // off the model, or merged into one link
      disabled.insert({std::min(ia, ib), std::max(ia, ib)});
    }
    if (!unknown.empty()) {
      std::sort(unknown.begin(), unknown.end());
      unknown.erase(std::unique(unknown.begin(), unknown.end()), unknown.end());
      arm->warnings_.push_back(options.srdf + ": links not in " + path +
                               " ignored: " + joinNames(unknown));
    }
  }
  for (const auto& [a, b] : disabled) {
    arm->disabled_pairs_.emplace_back(arm->links_[a].name, arm->links_[b].name);
  }
  return arm;
}

void ArmModel::finishSetup() {
  kinematics_.clear();
  for (const Joint& joint : joints_) {
    JointKinematics k;
    k.rotation = joint.origin.linear();
    k.translation = joint.origin.translation();
    k.identity_rotation = k.rotation.isIdentity(0.0);
    k.axis = joint.axis;
    k.axis_index = -1;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(std::abs(joint.axis[i]) - 1.0) == 0.0) {
        k.axis_index = i;
        k.axis_sign = joint.axis[i] > 0 ? 1.0 : -1.0;
      }
    }
    kinematics_.push_back(k);
  }
  link_index_.clear();
  for (size_t i = 0; i < links_.size(); ++i) {
    link_index_[links_[i].name] = static_cast<int>(i);
    for (const auto& name : links_[i].urdf_links) link_index_[name] = static_cast<int>(i);
  }
}

int ArmModel::linkIndex(const std::string& urdf_link) const {
  const auto found = link_index_.find(urdf_link);
  return found == link_index_.end() ? -1 : found->second;
}

int ArmModel::jointIndex(const std::string& joint_name) const {
  for (size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == joint_name) return static_cast<int>(i);
  }
  return -1;
}

Eigen::VectorXd ArmModel::lowerLimits() const {
  Eigen::VectorXd out(dof());
  for (int i = 0; i < dof(); ++i) out[i] = joints_[i].lower;
  return out;
}

Eigen::VectorXd ArmModel::upperLimits() const {
  Eigen::VectorXd out(dof());
  for (int i = 0; i < dof(); ++i) out[i] = joints_[i].upper;
  return out;
}

bool ArmModel::withinLimits(const Eigen::VectorXd& q, double tolerance) const {
  if (q.size() != dof()) return false;
  for (int i = 0; i < dof(); ++i) {
    if (!std::isfinite(q[i])) return false;
    if (q[i] < joints_[i].lower - tolerance || q[i] > joints_[i].upper + tolerance) return false;
  }
  return true;
}

void ArmModel::checkQ(const Eigen::VectorXd& q) const {
  if (q.size() != dof()) {
    throw InputError("", "q",
                     "arm " + inQuotes(name_) + " has " + std::to_string(dof()) + " joints, got " +
                         std::to_string(q.size()) + " values");
  }
  for (int i = 0; i < dof(); ++i) {
    if (!std::isfinite(q[i])) {
      throw InputError("", "q",
                       "q[" + std::to_string(i) + "] (joint " + joints_[i].name + ") is " +
                           std::to_string(q[i]));
    }
  }
}

void ArmModel::walk(const double* q, Eigen::Matrix3d& r, Eigen::Vector3d& p, Pose* frames) const {
  r = base_pose_.linear();
  p = base_pose_.translation();
  const size_t n = kinematics_.size();
  for (size_t i = 0; i < n; ++i) {
    const JointKinematics& k = kinematics_[i];
    p += r * k.translation;
    if (!k.identity_rotation) r = r * k.rotation;
    if (k.axis_index >= 0) {
      // Right-multiplying by a rotation about a coordinate axis mixes two columns only.
      const double angle = k.axis_sign * q[i];
      const double c = std::cos(angle);
      const double s = std::sin(angle);
      const int a = (k.axis_index + 1) % 3;  // columns (a, b) rotate as (x, y) about z
      const int b = (k.axis_index + 2) % 3;
      const Eigen::Vector3d ca = r.col(a);
      const Eigen::Vector3d cb = r.col(b);
      r.col(a) = c * ca + s * cb;
      r.col(b) = c * cb - s * ca;
    } else {
      r = r * Eigen::AngleAxisd(q[i], k.axis).toRotationMatrix();
    }
    if (frames != nullptr) {
      frames[i].linear() = r;
      frames[i].translation() = p;
      frames[i].makeAffine();
    }
  }
}

void ArmModel::linkPoses(const Eigen::VectorXd& q, std::vector<Pose>& poses) const {
  checkQ(q);
  poses.resize(links_.size());
  poses[0] = base_pose_;
  Eigen::Matrix3d r;
  Eigen::Vector3d p;
  walk(q.data(), r, p, poses.data() + 1);
}

std::vector<Pose> ArmModel::linkPoses(const Eigen::VectorXd& q) const {
  std::vector<Pose> poses;
  linkPoses(q, poses);
  return poses;
}

Pose ArmModel::toolPose(const Eigen::VectorXd& q) const {
  checkQ(q);
  Eigen::Matrix3d r;
  Eigen::Vector3d p;
  walk(q.data(), r, p, nullptr);
  Pose out;
  out.linear() = r * tool_offset_.linear();
  out.translation() = p + r * tool_offset_.translation();
  out.makeAffine();
  return out;
}

Eigen::MatrixXd ArmModel::jacobian(const Eigen::VectorXd& q) const {
  checkQ(q);
  Eigen::MatrixXd j(6, dof());
  Eigen::Matrix3d r = base_pose_.linear();
  Eigen::Vector3d p = base_pose_.translation();
  for (int i = 0; i < dof(); ++i) {
    const JointKinematics& k = kinematics_[i];
    p += r * k.translation;
    r = r * k.rotation;
    const Eigen::Vector3d z = r * k.axis;  // rotating about the axis leaves it in place
    j.block<3, 1>(0, i) = p;               // joint position, replaced below
    j.block<3, 1>(3, i) = z;
    r = r * Eigen::AngleAxisd(q[i], k.axis).toRotationMatrix();
  }
  const Eigen::Vector3d tool = p + r * tool_offset_.translation();
  for (int i = 0; i < dof(); ++i) {
    const Eigen::Vector3d z = j.block<3, 1>(3, i);
    const Eigen::Vector3d joint_position = j.block<3, 1>(0, i);
    j.block<3, 1>(0, i) = z.cross(tool - joint_position);
  }
  return j;
}

}  // namespace handey
