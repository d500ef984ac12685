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

#include "app/cli/cli_internal.hpp"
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
  const JsonCursor maps_field = root.require("maps");
  if (maps_field.size() < 2) {
    maps_field.fail("need at least two maps of the plane at different distances, got " +
                    std::to_string(maps_field.size()));
  }
  for (const JsonCursor& m : maps_field.elements()) {
    m.expectKeys({"depth", "camera", "plane"});
    const std::string depth = besideInput(input, m.require("depth").nonEmptyString());
    const std::string camera = besideInput(input, m.require("camera").nonEmptyString());
    try {
      maps.push_back(readDepthPng(depth, camera));
    } catch (const InputError& e) {
      m.fail(e.what());  // names the input file and the entry, then the map's own message
    }
    const JsonCursor plane = m.require("plane");
    plane.expectKeys({"normal", "offset"});
    const Eigen::Vector3d n = plane.require("normal").vec3();
    if (n.norm() < 1e-12) plane.require("normal").fail("the normal must not be zero");
    planes.emplace_back(n.normalized(), -plane.require("offset").number() / n.norm());
  }
  RangeCalibration c;
  try {
    c = calibrateRange(maps, planes);
  } catch (const InputError& e) {
    // calibrateRange names a map by its index ("maps[1]"), as this file does.
    throw InputError(input, e.field().rfind("maps[", 0) == 0 ? e.field() : "maps", e.detail());
  }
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
  const JsonCursor samples = root.require("samples");
  if (samples.size() < 4) {
    samples.fail("need at least 4 target positions (not all in one plane), got " +
                 std::to_string(samples.size()));
  }
  for (const JsonCursor& s : samples.elements()) {
    s.expectKeys({"q", "camera"});
    const std::vector<double> q = s.require("q").numbers(static_cast<size_t>(arm->dof()));
    in_world.push_back(arm->toolPose(Eigen::Map<const Eigen::VectorXd>(q.data(), arm->dof())) *
                       target);
    in_camera.push_back(s.require("camera").vec3());
  }
  SensorCalibration c;
  try {
    c = calibrateSensor(in_camera, in_world);
  } catch (const InputError& e) {
    samples.fail(e.detail());
  }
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
