// handey-cli info: what a scene holds.

#include "app/cli/cli_internal.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

namespace {

Json boxJson(const AxisBox& box) { return {{"min", toJson(box.min)}, {"max", toJson(box.max)}}; }

}  // namespace

Outcome runInfo(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  Json bodies = Json::array();
  for (const Body& b : scene.bodies()) {
    Json shape;
    if (b.shape.kind == Shape::Kind::Mesh) {
      shape = {{"mesh", b.shape.mesh}, {"scale", b.shape.scale}};
    } else {
      shape = {{"box", toJson(b.shape.box)}};
    }
    Json entry = {{"name", b.name},
                  {"role", toString(b.role)},
                  {"shape", shape},
                  {"pose", poseToJson(b.pose)},
                  {"faces", b.geometry ? b.geometry->faces().size() : 0},
                  {"closed", b.geometry ? b.geometry->isClosed() : false}};
    if (b.geometry) {
      const auto& bounds = b.geometry->bounds();
      entry["size"] = toJson(Eigen::Vector3d(bounds.sizes()));
    }
    bodies.push_back(std::move(entry));
  }
  Json frames = Json::array();
  for (const NamedFrame& f : scene.frames()) {
    frames.push_back({{"name", f.name},
                      {"parent", f.parent},
                      {"pose", poseToJson(f.pose)},
                      {"pose_world", poseToJson(scene.poseOf(f.name))}});
  }
  const RobotSpec& r = scene.robot;
  Json robot = {{"urdf", r.urdf},
                {"tool_link", r.tool_link},
                {"base_pose", poseToJson(r.base_pose)},
                {"home", r.home}};
  if (!r.srdf.empty()) robot["srdf"] = r.srdf;
  const GripperSpec& g = scene.gripper;
  Json gripper = {{"mount_pose", poseToJson(g.mount_pose)},
                  {"opening", {g.opening_min, g.opening_max}},
                  {"finger", toJson(g.finger)},
                  {"cross_piece", toJson(g.cross_piece)},
                  {"force_sensor", toJson(g.force_sensor)},
                  {"grip_depth", g.grip_depth}};
  const RangeFinderSpec& c = scene.range_finder;
  Json range_finder = {{"pose", poseToJson(c.pose)},
                       {"width", c.width},
                       {"height", c.height},
                       {"fx", c.fx},
                       {"fy", c.fy},
                       {"cx", c.cx},
                       {"cy", c.cy},
                       {"min_range", c.min_range},
                       {"max_range", c.max_range},
                       {"noise_sigma", c.noise_sigma}};
  int counts[3] = {0, 0, 0};
  for (const Body& b : scene.bodies()) ++counts[static_cast<int>(b.role)];
  err << "handey-cli info: " << scene.bodies().size() << " bodies (" << counts[0] << " obstacles, "
      << counts[1] << " parts, " << counts[2] << " clutter)\n";
  return {{{"scene", scene.source},
           {"name", scene.name},
           {"bodies", std::move(bodies)},
           {"frames", std::move(frames)},
           {"robot", std::move(robot)},
           {"gripper", std::move(gripper)},
           {"range_finder", std::move(range_finder)},
           {"v_area", boxJson(scene.v_area)},
           {"regrasp_area", boxJson(scene.regrasp_area)}},
          0};
}

}  // namespace handey::cli
