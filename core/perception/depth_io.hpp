#pragma once
// Depth-map files: the 16-bit PNG + BOP camera JSON pair of ARCHITECTURE.md, and PCL's PCD
// point clouds (ASCII, binary, binary_compressed). Every malformed input is an InputError
// naming the file and the field.

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/perception/depth_map.hpp"

namespace handey {

/// How a depth PNG's camera file is read: which image of a per-image file, and the camera's
/// pose in the world when the file gives none.
struct DepthReadOptions {
  /// The image of a BOP scene_camera.json (an entry per image id); needed when it has more
  /// than one, refused for a file of one camera.
  std::optional<int> image_id;
  /// The optical frame in the world for a camera file without cam_R_w2c / cam_t_w2c (BOP's
  /// camera.json, most scene_camera.json files): e.g. the scene's range finder; absent: the
  /// camera's own frame.
  std::optional<Pose> camera_in_world;
};

/// Reads a 16-bit single-channel PNG (value x depth_scale = depth in mm along the optical
/// axis, 0 = no return) and its camera file, in one of three conventions:
///   Handey's own (ARCHITECTURE.md):
///   {"cam_K": [fx,0,cx, 0,fy,cy, 0,0,1], "depth_scale": s, "cam_R_w2c": [9, row-major],
///    "cam_t_w2c": [3, mm], "width": W, "height": H,
///    "min_range": m, "max_range": m}          (the last two optional, metres; Handey's own
///                                              extension of the BOP camera)
///   BOP's camera.json: {"fx", "fy", "cx", "cy", "depth_scale", "width", "height"};
///   BOP's scene_camera.json: {"<image id>": {"cam_K", "depth_scale", ["cam_R_w2c",
///    "cam_t_w2c", "elev", "mode"]}, ...}, the image options.image_id names.
/// The size, where the file has none, is the image's; the pose, where it has none,
/// options.camera_in_world. The camera pose in the world is the inverse of (R_w2c,
/// t_w2c / 1000). Unknown keys (one of another convention among them), a malformed cam_K, a
/// non-orthonormal R (1e-6), a size other than width x height, an image id the file does not
/// have, an 8-bit or multi-channel image, and a map without any valid pixel are all InputErrors.
DepthMap readDepthPng(const std::string& png_path, const std::string& camera_json_path,
                      const DepthReadOptions& options = {});

/// Writes the map as a 16-bit PNG (depth in mm / depth_scale, rounded) and its camera JSON,
/// both atomically. Throws InputError when a depth exceeds 65535 * depth_scale mm or
/// depth_scale is not positive.
void writeDepthPng(const DepthMap& map, const std::string& png_path,
                   const std::string& camera_json_path, double depth_scale = 0.1);

/// Reads an organized PCD (HEIGHT > 1): pixel (u = column, v = row) gets the depth of its
/// point; NaN points = no return. Fields other than x, y, z are skipped. The points are
/// normally in the sensor's optical frame (depth = z). Some captures (PCL's sample data) use a
/// frame with z pointing backwards (y up): the sign of z is taken from the majority of points,
/// those of x and y from the fitted slopes, and the optical frame = diag(sx, sy, sz) of the
/// cloud's frame (a mirror is an error). The camera pose is the file's VIEWPOINT times that
/// flip, so pointWorld() returns the file's points. With `camera_hint` its intrinsics, ranges
/// and pose (the optical frame in the world; VIEWPOINT is then ignored) are used, and its size
/// must match; without it, fx, cx and fy, cy are estimated by
/// linear least squares on u = fx x/z + cx and v = fy y/z + cy over the valid points, and
/// min/max_range widened to cover the data.
DepthMap readPcd(const std::string& path, const CameraModel* camera_hint = nullptr);

/// All finite points of a PCD, organized or not, in file order.
std::vector<Eigen::Vector3f> readPcdPoints(const std::string& path);

/// The first element of a named per-point field (e.g. "label") for every point in file order,
/// NaN points included, so index i matches pixel i of readPcd (row-major). An InputError names
/// the file and the field when the field is absent.
std::vector<double> readPcdField(const std::string& path, const std::string& field);

}  // namespace handey
