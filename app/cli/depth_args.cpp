// Reading a depth map named on the command line: the PNG, its camera file in any of the
// conventions readDepthPng takes, the image of a per-image camera file (--image-id), and the
// scene's range finder as the camera's place in the world when the file gives none.

#include <cmath>
#include <cstdio>

#include "app/cli/cli_internal.hpp"
#include "core/common/error.hpp"
#include "core/perception/depth_io.hpp"

namespace handey::cli {

DepthMap readDepthArgs(const Args& args, const Scene& scene, const std::string& depth_key,
                       const std::string& camera_key) {
  DepthReadOptions options;
  if (auto id = args.get("image-id")) {
    const double value = args.number("image-id", -1.0);
    if (!(value >= 0.0) || value > 999999999.0 || value != std::floor(value)) {
      throw InputError("", "--image-id", "must be a whole number >= 0, got '" + *id + "'");
    }
    options.image_id = static_cast<int>(value);
  }
  options.camera_in_world = CameraModel::fromRangeFinder(scene.range_finder).pose;
  if (auto folder = args.get("bop-scene")) {
    // A BOP scene folder: depth/NNNNNN.png beside scene_camera.json, image by image.
    if (args.has(depth_key) || args.has(camera_key)) {
      throw InputError("", "--bop-scene", "replaces --" + depth_key + " and --" + camera_key);
    }
    if (!options.image_id) throw InputError("", "--image-id", "--bop-scene needs the image id");
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", *options.image_id);
    return readDepthPng(*folder + "/depth/" + name, *folder + "/scene_camera.json", options);
  }
  return readDepthPng(args.require(depth_key), args.require(camera_key), options);
}

}  // namespace handey::cli
