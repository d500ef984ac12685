// handey-cli render-depth: the depth map the scene's range finder sees (simulated by ray
// casting the whole world, clutter included), as a 16-bit PNG and its BOP camera JSON.

#include <chrono>
#include <filesystem>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/depth_io.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene_file.hpp"

namespace handey::cli {

Outcome runRenderDepth(const Args& args, std::ostream& err) {
  const std::string& scene_path = args.require("scene");
  Scene scene = loadScene(scene_path);
  // A second look: the part moved as the arm shows it to the range finder (a rigid motion in
  // the world applied to the body's pose, e.g. the `motion` of locate's second_look).
  if (args.has("move") != args.has("motion")) {
    throw InputError("", args.has("move") ? "--motion" : "--move",
                     "--move BODY and --motion x,y,z,roll,pitch,yaw go together");
  }
  if (args.has("move")) {
    const std::string& name = args.require("move");
    const Body* moved = scene.findBody(name);
    if (moved == nullptr) {
      throw InputError(scene_path, "bodies", "no body named '" + name + "' to move");
    }
    const Pose motion = args.pose("motion");
    if (!motion.matrix().allFinite()) throw InputError("", "--motion", "is not finite");
    scene.setPose(name, motion * moved->pose);
  }
  const std::string& png = args.require("out");
  const std::string& camera_json = args.require("camera");
  {
    // One file for both would keep only the last written (the camera), and say nothing.
    std::error_code ec;
    const std::filesystem::path a = std::filesystem::weakly_canonical(png, ec);
    const std::filesystem::path b = std::filesystem::weakly_canonical(camera_json, ec);
    if (png == camera_json || (!a.empty() && a == b)) {
      throw InputError("", "--camera",
                       "names the same file as --out (" + camera_json +
                           "): the depth map and its camera need two files");
    }
  }
  RangeSimOptions options;
  const double seed = args.number("seed", 1.0);
  if (seed < 0 || seed != static_cast<double>(static_cast<uint64_t>(seed))) {
    throw InputError("", "--seed", "must be a whole number >= 0");
  }
  options.seed = static_cast<uint64_t>(seed);
  options.noise_sigma = args.number("noise", -1.0);
  options.include_clutter = !args.flag("no-clutter");
  options.nonlinearity = args.number("nonlinearity", 0.0);
  options.scale_error = args.number("scale-error", 0.0);
  const auto start = std::chrono::steady_clock::now();
  const CameraModel camera = CameraModel::fromRangeFinder(scene.range_finder);
  const DepthMap map = renderDepth(scene, camera, options);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  writeDepthPng(map, png, camera_json);
  err << "handey-cli render-depth: " << map.validCount() << " of " << map.width() * map.height()
      << " pixels with a return, written to " << png << "\n";
  return {Json{{"depth", png},
               {"camera", camera_json},
               {"width", map.width()},
               {"height", map.height()},
               {"valid_pixels", map.validCount()},
               {"seed", options.seed},
               {"noise_sigma",
                options.noise_sigma < 0 ? scene.range_finder.noise_sigma : options.noise_sigma},
               {"clutter", options.include_clutter},
               {"time_ms", ms}},
          0};
}

}  // namespace handey::cli
