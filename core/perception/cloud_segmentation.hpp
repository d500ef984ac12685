#pragma once
// Model-free segmentation of a depth map of objects on a table: the supporting plane (seeded
// RANSAC), then the pixels above it split into objects at depth jumps and concave creases (the
// idea of LCCP and of Richtsfeld et al.: surfaces joined where smooth or convex), each object
// with its bounding box and whether a box (<= 3 orthogonal planes) explains it.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/perception/box_fit.hpp"
#include "core/perception/depth_map.hpp"

namespace handey {

struct PlaneFitOptions {
  double inlier_distance = 0.012;  ///< m
  int iterations = 500;
  int sample_stride = 3;  ///< RANSAC scores every n-th pixel in both directions
  uint64_t seed = 1;
};

/// A plane in the map's world frame: normal . p = offset, the normal towards the sensor.
struct SupportPlane {
  bool found = false;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0.0;
  std::vector<int> inliers;  ///< pixel indices v * width + u
  double rms = 0.0;          ///< of the inliers to the plane (m)
  /// Signed distance of a world point, positive on the sensor's side.
  double height(const Eigen::Vector3d& p) const { return normal.dot(p) - offset; }
};

/// The dominant plane of the map (a table under the objects). found = false without one.
SupportPlane findSupportPlane(const DepthMap& map, const PlaneFitOptions& options = {});

struct SegmentationOptions {
  double min_height = 0.008;  ///< above the plane by more than this to be an object (m)
  /// Neighbouring pixels are continuous when their depths differ by less than this fraction
  /// of the depth (beyond it: a jump edge).
  double jump_fraction = 0.015;
  int normal_radius = 4;  ///< pixels; the window for pixel normals
  /// Planar patches: a pixel joins when within this of the patch's plane (m, plus a quadratic
  /// range term for a structured-light sensor's noise, times z^2 in m^2) and its normal within
  /// patch_angle of the patch's.
  double patch_tolerance = 0.003;
  double patch_tolerance_z2 = 0.002;
  double patch_angle = 0.45;
  int min_patch_pixels = 300;
  /// Two adjacent patches are joined when convex, or when their normals differ by less than
  /// smooth_angle (radians) across their common boundary.
  double smooth_angle = 0.4;
  /// ... and when the surface steps by less than this between points either side (m).
  double smooth_step = 0.006;
  double convex_tolerance = 0.0;  ///< (n_a - n_b) . d > -tolerance counts as convex
  int min_contact_pixels = 8;
  int min_object_pixels = 500;
  BoxFitOptions box;  ///< the box-likeness test
  double box_min_explained = 0.925;
};

struct SegmentedObject {
  std::vector<int> pixels;                            ///< v * width + u
  Eigen::Vector3d box_min = Eigen::Vector3d::Zero();  ///< axis-aligned bounds in the world
  Eigen::Vector3d box_max = Eigen::Vector3d::Zero();
  bool box_like = false;
  BoxFit box;  ///< in the world frame
};

struct Segmentation {
  std::vector<SegmentedObject> objects;  ///< largest first
  std::vector<int> label;                ///< per pixel: object index, or -1
  int patches = 0;                       ///< planar patches before merging
};

/// Splits the pixels above the plane into objects. Deterministic.
Segmentation segmentObjects(const DepthMap& map, const SupportPlane& plane,
                            const SegmentationOptions& options = {});

/// An organized map from a cloud whose points came from one pinhole camera (e.g. a cropped
/// capture saved as a list): each world point is projected with `camera`; the nearest point
/// wins a pixel. pixel_of_point (optional) receives each point's pixel index or -1.
DepthMap organizePoints(const std::vector<Eigen::Vector3d>& points, const CameraModel& camera,
                        std::vector<int>* pixel_of_point = nullptr);

}  // namespace handey
