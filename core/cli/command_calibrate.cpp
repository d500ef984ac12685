// handey-cli calibrate-range / calibrate-sensor: the range finder's calibration from a small
// JSON file listing the measurements (paths relative to that file).
//
// calibrate-range input:  {"maps": [{"depth": "d1.png", "camera": "d1.json",
//                                    "plane": {"normal": [nx, ny, nz], "offset": d}}, ...]}
//   (the target plane in the world: normal . x = offset)
// calibrate-sensor input: {"target_in_tool": [x, y, z],
//                          "samples": [{"q": [6 joints], "camera": [x, y, z]}, ...]}
//   (a target point fixed on the tool, seen by the range finder at each configuration)

#include <filesystem>

#include "core/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/calibration.hpp"
#include "core/perception/depth_io.hpp"
#include "core/robot/scene_arm.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

namespace {
std::string besideInput(const std::string& input, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(input).parent_path() / p).string();
}
}  // namespace

Outcome runCalibrateRange(const Args& args, std::ostream& err) {
  const std::string& input = args.require("input");
  const Json doc = readJsonFile(input);
  const JsonCursor root(doc, input);
  root.expectKeys({"maps"});
  std::vector<DepthMap> maps;
  std::vector<Eigen::Hyperplane<double, 3>> planes;
  for (const JsonCursor& m : root.require("maps").elements()) {
    m.expectKeys({"depth", "camera", "plane"});
    maps.push_back(readDepthPng(besideInput(input, m.require("depth").nonEmptyString()),
                                besideInput(input, m.require("camera").nonEmptyString())));
    const JsonCursor plane = m.require("plane");
    plane.expectKeys({"normal", "offset"});
    const Eigen::Vector3d n = plane.require("normal").vec3();
    if (n.norm() < 1e-12) plane.require("normal").fail("the normal must not be zero");
    planes.emplace_back(n.normalized(), -plane.require("offset").number() / n.norm());
  }
  const RangeCalibration c = calibrateRange(maps, planes);
  err << "handey-cli calibrate-range: rms " << c.rms_before * 1000 << " mm before, "
      << c.rms_after * 1000 << " mm after, from " << c.samples << " pixels (" << c.outliers
      << " outliers left out)\n";
  return {Json{{"nonlinearity", c.nonlinearity},
               {"nonlinearity_sigma", c.nonlinearity_sigma},
               {"scale_error", c.scale_error},
               {"scale_error_sigma", c.scale_error_sigma},
               {"mid", c.mid},
               {"rms_before", c.rms_before},
               {"rms_after", c.rms_after},
               {"samples", c.samples},
               {"outliers", c.outliers}},
          0};
}

Outcome runCalibrateSensor(const Args& args, std::ostream& err) {
  const Scene scene = loadScene(args.require("scene"));
  const ArmModelPtr arm = loadSceneArm(scene, /*load_meshes=*/false);
  const std::string& input = args.require("input");
  const Json doc = readJsonFile(input);
  const JsonCursor root(doc, input);
  root.expectKeys({"target_in_tool", "samples"});
  const Eigen::Vector3d target = root.require("target_in_tool").vec3();
  std::vector<Eigen::Vector3d> in_camera, in_world;
  for (const JsonCursor& s : root.require("samples").elements()) {
    s.expectKeys({"q", "camera"});
    const std::vector<double> q = s.require("q").numbers(static_cast<size_t>(arm->dof()));
    in_world.push_back(arm->toolPose(Eigen::Map<const Eigen::VectorXd>(q.data(), arm->dof())) *
                       target);
    in_camera.push_back(s.require("camera").vec3());
  }
  const SensorCalibration c = calibrateSensor(in_camera, in_world);
  const Pose& old = scene.range_finder.pose;
  err << "handey-cli calibrate-sensor: rms " << c.rms * 1000 << " mm over " << c.points
      << " points; " << (c.camera_in_world.translation() - old.translation()).norm() * 1000
      << " mm from the scene's range_finder.pose\n";
  return {Json{{"camera_in_world", poseToJson(c.camera_in_world)},
               {"rms", c.rms},
               {"max_residual", c.max_residual},
               {"points", c.points},
               {"scene_pose", poseToJson(old)},
               {"translation_change", (c.camera_in_world.translation() - old.translation()).norm()},
               {"rotation_change", rotationDistance(c.camera_in_world, old)}},
          0};
}

}  // namespace handey::cli
