#include "core/world/scene_digest.hpp"

#include <filesystem>

#include "core/common/atomic_file.hpp"
#include "core/common/error.hpp"

namespace handey {

void addToDigest(Digest& d, const GripperSpec& g) {
  d.add(g.mount_pose);
  d.add(g.opening_min);
  d.add(g.opening_max);
  d.add(g.finger);
  d.add(g.cross_piece);
  d.add(g.force_sensor);
  d.add(g.grip_depth);
}

void addToDigest(Digest& d, const Body& b) {
  d.add(b.name);
  d.add(static_cast<int>(b.role));
  d.add(static_cast<int>(b.shape.kind));
  d.add(b.shape.mesh_resolved);
  d.add(b.shape.scale);
  d.add(b.shape.box);
  d.add(b.pose);
}

namespace {

// The mesh files a URDF names (<mesh filename="...">), resolved as the arm model resolves them:
// package://NAME/... through the scene's packages, file:// and plain paths from the URDF's
// folder. Unresolvable names are kept as written (they digest as unreadable).
std::vector<std::string> urdfMeshFiles(const std::string& urdf,
                                       const std::map<std::string, std::string>& packages) {
  std::vector<std::string> out;
  std::string s;
  try {
    s = readFile(urdf, std::size_t{64} << 20);  // a regular file only, never a FIFO
  } catch (const InputError&) {
    return out;  // the URDF itself digests as unreadable
  }
  // A plain scan (std::regex recurses per character and is no match for a big file).
  const std::filesystem::path folder = std::filesystem::path(urdf).parent_path();
  for (size_t at = s.find("<mesh"); at != std::string::npos; at = s.find("<mesh", at + 5)) {
    const size_t end = s.find('>', at);
    if (end == std::string::npos) break;
    const size_t attr = s.find("filename", at);
    if (attr == std::string::npos || attr > end) continue;
    const size_t open = s.find_first_of("\"'", attr);
    if (open == std::string::npos || open > end) continue;
    const size_t close = s.find(s[open], open + 1);
    if (close == std::string::npos || close > end) continue;
    std::string name = s.substr(open + 1, close - open - 1);
    if (name.rfind("package://", 0) == 0) {
      const std::string rest = name.substr(10);
      const size_t slash = rest.find('/');
      const auto p = packages.find(rest.substr(0, slash));
      if (p != packages.end() && slash != std::string::npos) {
        name = (std::filesystem::path(p->second) / rest.substr(slash + 1)).string();
      }
    } else {
      if (name.rfind("file://", 0) == 0) name = name.substr(7);
      if (!name.empty() && name.front() != '/') name = (folder / name).string();
    }
    out.push_back(name);
  }
  return out;
}

}  // namespace

void addFilesToDigest(Digest& d, const Scene& scene) {
  d.add(std::string("files"));
  if (!scene.robot.urdf_resolved.empty()) {
    d.addFileDigest(scene.robot.urdf_resolved);
    for (const std::string& f : urdfMeshFiles(scene.robot.urdf_resolved, scene.robot.packages)) {
      d.add(f);
      d.addFileDigest(f);
    }
  }
  d.add(scene.robot.srdf_resolved);
  if (!scene.robot.srdf_resolved.empty()) d.addFileDigest(scene.robot.srdf_resolved);
  for (const Body& b : scene.bodies()) {
    if (b.shape.mesh_resolved.empty()) continue;
    d.add(b.shape.mesh_resolved);
    d.addFileDigest(b.shape.mesh_resolved);
  }
}

void addToDigest(Digest& d, const SensedOccupancy& s) {
  d.add(static_cast<int>(s.boxes.size()));
  for (const auto& b : s.boxes) d.add(b.data(), sizeof(double) * 6);
  d.add(s.cell);
  d.add(s.padding);
}

}  // namespace handey
