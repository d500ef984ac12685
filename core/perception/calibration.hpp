#pragma once
// Calibration of the range finder (paper section 3): the correction of its range non-linearity
// and scale error from maps of a known plane, and its pose in the robot frame from a target
// held by the arm at several configurations.

#include <Eigen/Geometry>
#include <vector>

#include "core/common/pose.hpp"
#include "core/perception/depth_map.hpp"

namespace handey {

/// Estimated range model r_meas = (1 + s)(r + k (r - mid)^2) (that of RangeFinderSim) and the
/// range residuals (m) of the calibration maps before (s = k = 0) and after correction.
struct RangeCalibration {
  double nonlinearity = 0;  ///< k (1/m)
  double scale_error = 0;   ///< s
  double mid = 0;           ///< middle of the range window of the calibration maps (m)
  double rms_before = 0;
  double rms_after = 0;
  int samples = 0;   ///< pixels used
  int outliers = 0;  ///< pixels left out of the fit (beyond 4 robust sigmas)
  /// One-sigma standard errors of k and s from the fit's residual variance.
  double nonlinearity_sigma = 0;
  double scale_error_sigma = 0;

  /// True range for a measured range (the inverse of the model, on its increasing branch).
  double correct(double measured_range) const;
};

/// Fits k and s by linear least squares on the valid pixels of maps of known planes, leaving
/// out the outliers (pixels that saw something else)
/// (world frame; maps[i] sees planes_world[i]). Throws InputError for fewer than two maps,
/// a count or image size mismatch, different range windows, a bad plane or a map without
/// valid pixels.
RangeCalibration calibrateRange(const std::vector<DepthMap>& maps,
                                const std::vector<Eigen::Hyperplane<double, 3>>& planes_world);

/// Replaces every valid depth of the map by its corrected value.
void applyRangeCalibration(DepthMap& map, const RangeCalibration& calibration);

/// The range finder's optical frame in the world (robot) frame and the point residuals (m).
struct SensorCalibration {
  Pose camera_in_world = Pose::Identity();
  double rms = 0;
  double max_residual = 0;
  int points = 0;
};

/// Least-squares rigid fit (no scale) carrying target_in_camera[i] onto target_in_world[i].
/// Throws InputError for fewer than 4 pairs, a count mismatch, non-finite coordinates or
/// collinear (or coincident) points.
SensorCalibration calibrateSensor(const std::vector<Eigen::Vector3d>& target_in_camera,
                                  const std::vector<Eigen::Vector3d>& target_in_world);

}  // namespace handey
