#pragma once
// The point-pair-feature baseline of the localization benchmark: OpenCV's
// cv::ppf_match_3d::PPF3DDetector (Drost et al. 2010) behind a plain interface. The model
// cloud is sampled on the mesh surface with its exact face normals; training happens once, at
// construction (it is slow on planar parts), and the trained detector is kept in memory for
// every later locate(): OpenCV 4.6 declares PPF3DDetector::read/write but does not implement
// them, so it cannot be cached on disk.

#include <cstdint>
#include <memory>
#include <string>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/depth_map.hpp"
#include "core/perception/localizer.hpp"

namespace handey {

struct PpfOptions {
  /// Training (OpenCV's names): model sampling step and pair-distance step, both relative to
  /// the model's extent, and the number of angle bins. Training cost grows with the square
  /// of the sampled model points, i.e. as step^-4 on a surface, and planar parts fill a few
  /// hash bins with most pairs: at 0.05 part A trained for more than 4.5 minutes (not
  /// finished) on this machine; 0.07 keeps it near 10-20 s per part.
  double relative_sampling_step = 0.07;
  double relative_distance_step = 0.05;
  double num_angles = 30;
  /// Surface samples of the model cloud before OpenCV's own voxel sampling (area-weighted).
  int model_samples = 20000;
  /// Matching: every k-th scene point is a reference point (1/k), and the scene is first
  /// voxel-sampled at this step relative to the scene's extent; 0 or less: the step that gives
  /// the model's absolute sampling distance (OpenCV's 0.03 of a whole V-area is about 1 cm).
  double relative_scene_sample_step = 1.0 / 5.0;
  double relative_scene_distance = 0.0;
  /// Scene normals: neighbours of computeNormalsPC3d.
  int normal_neighbors = 12;
  /// Scene cloud: only pixels whose world point lies in the region (when given), and, when
  /// drop_support is set, not within support_margin of the region's floor (the table plane,
  /// which the region tells our localizer too).
  bool drop_support = true;
  double support_margin = 0.003;
  /// Pixel stride of the scene cloud (1 = every valid pixel).
  int pixel_stride = 1;
  /// Point-to-plane ICP refinement of the best pose clusters (OpenCV 4.6's
  /// cv::ppf_match_3d::ICP diverges on these metre-scale, planar clouds; see the .cpp).
  bool refine = true;
  int refine_top = 5;  ///< clusters refined; the one with most model points on the scene wins
  int icp_iterations = 50;
  uint64_t seed = 1;  ///< surface sampling of the model cloud
};

struct PpfResult {
  bool found = false;
  Pose model_in_world = Pose::Identity();
  Pose model_in_camera = Pose::Identity();
  double votes = 0.0;         ///< of the chosen pose
  double icp_residual = 0.0;  ///< when refined
  int scene_points = 0;
  double time_ms = 0.0;  ///< wall time of locate()
  std::string reason;    ///< when not found
};

/// A PPF detector trained for one part. Not copyable; locate() is not thread-safe (OpenCV's
/// match() is not const).
class PpfBaseline {
 public:
  /// Trains the detector (measured: trainingSeconds()). Throws InputError for a null or open
  /// model or bad options.
  PpfBaseline(PolyhedronPtr model, const PpfOptions& options = {});
  ~PpfBaseline();
  PpfBaseline(const PpfBaseline&) = delete;
  PpfBaseline& operator=(const PpfBaseline&) = delete;

  double trainingSeconds() const;
  int modelPoints() const;  ///< after OpenCV's sampling
  const PpfOptions& options() const;
  /// One line naming the steps, for reports.
  std::string settings() const;

  /// The best pose of the part in the map, or not found when the (cropped) scene has too few
  /// points. `region` may be null (whole map).
  PpfResult locate(const DepthMap& map, const SearchRegion* region = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handey
