#pragma once
// What a depth map says about itself before any part is looked for: how noisy it is (the
// residuals of small planar patches, the table's and every large face's), and whether the table
// it shows is where the scene says the table is (a depth-scale error, a moved camera). The
// localizer is handed the estimated noise instead of trusting the scene's figure; a table out
// of place is a calibration warning, and beyond a limit the map is not planned from.

#include <string>

#include "core/perception/cloud_segmentation.hpp"
#include "core/perception/depth_map.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct NoiseEstimate {
  bool ok = false;   ///< enough planar patches were found
  double sigma = 0;  ///< depth noise (m, standard deviation along the ray) at `depth`
  double depth = 0;  ///< the median depth of the patches it was measured on (m)
  int patches = 0;   ///< planar patches used
  std::string note;  ///< how, or why not
};

struct NoiseOptions {
  int patch = 7;   ///< side of the square patches (pixels)
  int stride = 6;  ///< between patch corners (pixels)
  /// A patch is planar when its residual is below this (m): edges and creases are left out
  /// whatever the noise (they give millimetres and more).
  double max_residual = 0.006;
  int min_patches = 30;
};

/// The map's depth noise from the residuals of least-squares planes through small patches
/// (a robust median over the planar ones, corrected for the three fitted parameters).
NoiseEstimate estimateDepthNoise(const DepthMap& map, const NoiseOptions& options = {});

struct TableCheck {
  bool seen = false;    ///< the map shows a support plane near the scene's table
  double offset = 0.0;  ///< the plane's height minus the table's, under the V-area's middle (m)
  double tilt = 0.0;    ///< angle between the plane's normal and the table's (rad)
  bool warn = false;    ///< beyond the warning limits
  bool refuse = false;  ///< beyond the refusal limits: the map and the scene disagree
  std::string message;  ///< the discrepancy in words (empty when within the warning limits)
};

struct TableCheckLimits {
  double warn_offset = 0.003;   ///< m
  double warn_tilt = 0.00873;   ///< rad (0.5 degree)
  double refuse_offset = 0.01;  ///< m
  double refuse_tilt = 0.0349;  ///< rad (2 degrees)
};

/// Compares the support plane the map shows (in the world, through the map's camera pose) with
/// the scene's table top: the floor of the V-area (z = v_area.min.z, normal +z). A scene without
/// a V-area, or a map showing no plane within 10 cm and 10 degrees of it, is not checked
/// (seen = false).
TableCheck checkTable(const DepthMap& map, const Scene& scene, const TableCheckLimits& limits = {});

}  // namespace handey
