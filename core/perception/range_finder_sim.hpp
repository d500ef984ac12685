#pragma once
// The simulated laser range finder: ray casts the whole world (obstacles, parts, clutter) with
// Embree and produces the depth map the scene's range finder would see, with its noise,
// dropouts and optional range non-linearity and scale error; seeded and reproducible.
//
// Pixel convention (that of CameraModel::project/unproject): pixel (u, v) has its centre at
// the integer coordinates (u, v), so its ray is the direction of unproject(u, v, 1).
//
// Measurement model, per pixel, in this order:
//   r      = true distance along the ray from the optical centre to the first surface hit
//   no return (0) if r < min_range or r > max_range (true range: the sensor's physical window),
//            or if the ray meets the surface more than grazing_limit from its normal,
//            or with probability dropout_probability (independent per pixel)
//   r_nl   = r + nonlinearity * (r - mid)^2,  mid = (min_range + max_range) / 2
//   r_meas = (1 + scale_error) * r_nl
//   depth  = r_meas * d_z  (d = unit ray direction in the optical frame: z along the axis)
//            + N(0, noise_sigma^2)  (noise on the depth, as a depth camera reports it)
//   a measured depth that is not positive is reported as no return.

#include <cstdint>
#include <memory>
#include <vector>

#include "core/perception/depth_map.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// Options of one simulated acquisition.
struct RangeSimOptions {
  uint64_t seed = 1;          ///< std::mt19937_64 seed: the same seed gives the same map
  double noise_sigma = -1.0;  ///< depth noise std (m); negative: the scene's noise_sigma
  double grazing_limit = 1.3962634015954636;  ///< 80 degrees (radians): steeper gives no return
  double dropout_probability = 0.0;           ///< random loss of a return, per pixel
  double nonlinearity = 0.0;    ///< k of r + k (r - mid)^2 (1/m), mid = middle of the range window
  double scale_error = 0.0;     ///< s of (1 + s) r
  bool include_clutter = true;  ///< false: bodies with role clutter are invisible
};

/// A solid placed in the world, for rendering something other than a whole Scene (e.g. the
/// depth a part model alone would produce at a pose hypothesis).
struct SimMesh {
  PolyhedronPtr geometry;        ///< in its own frame
  Pose pose = Pose::Identity();  ///< its frame in the world
  bool clutter = false;          ///< hidden when RangeSimOptions::include_clutter is false
};

/// A ray-casting range finder over a prebuilt Embree scene of a world snapshot: build once,
/// render many maps (from any camera pose). The snapshot is taken at construction; later
/// changes of the Scene are not seen. render() is const and may be called from several
/// threads at once.
class RangeFinderSim {
 public:
  /// Takes the world geometry of every body (its geometry transformed by its pose).
  /// Throws InputError for a body without geometry or with a non-finite pose.
  explicit RangeFinderSim(const Scene& scene);
  /// Takes the given solids; `noise_sigma` plays the scene's noise_sigma. Throws InputError
  /// for a null geometry or a non-finite pose.
  explicit RangeFinderSim(const std::vector<SimMesh>& meshes, double noise_sigma = 0.0);
  ~RangeFinderSim();
  RangeFinderSim(RangeFinderSim&&) noexcept;
  RangeFinderSim& operator=(RangeFinderSim&&) noexcept;
  RangeFinderSim(const RangeFinderSim&) = delete;
  RangeFinderSim& operator=(const RangeFinderSim&) = delete;

  /// The depth map `camera` sees. Throws InputError for a bad camera (non-positive size or
  /// focal length, min_range >= max_range) or bad options (negative probability...).
  DepthMap render(const CameraModel& camera, const RangeSimOptions& options = {}) const;

  /// The scene's range-finder noise sigma (used when options.noise_sigma < 0).
  double sceneNoiseSigma() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The solids moved by a rigid motion of the world (e.g. the gripper turned with the part).
std::vector<SimMesh> movedBy(const std::vector<SimMesh>& solids, const Pose& motion);

/// The camera restricted to the image rectangle where the given solids can appear (plus a
/// two-pixel margin): the same rays, far fewer of them, for rendering a few solids alone. The
/// whole image when a solid reaches behind the camera; a one-pixel window that sees nothing
/// when they are all outside the image.
CameraModel cropToSolids(const CameraModel& camera, const std::vector<SimMesh>& solids);

/// One-shot convenience: builds a RangeFinderSim for the scene and renders one map.
DepthMap renderDepth(const Scene& scene, const CameraModel& camera,
                     const RangeSimOptions& options = {});

}  // namespace handey
