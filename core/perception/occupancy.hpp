#pragma once
// The occupancy model of what the range finder saw (ARCHITECTURE: "what the sensor saw
// counts"): the returns of a depth map that no modelled body explains are clutter, and the
// space behind each of them along the sensor's ray is occupied (the clutter's body and its
// shadow), down to the first modelled surface on that ray. Inside the V-area, space the sensor
// could not see at all (no return, outside the image) is occupied too. The occupied voxels
// are merged into axis-aligned boxes, grown by a padding, for the collision world.
//
// Policy, stated once (README):
//  * a return counts as a modelled surface when it lies within `tolerance` (4 mm, or 4 sigma
//    of the range noise if more) in front of the depth the modelled world predicts on its ray,
//    or anywhere behind it; clutter thinner than the tolerance is not seen;
//  * a return within `part_tolerance` (6 mm) of a located part's surface is that part (the
//    localizer's pose is a few millimetres off at most);
//  * a clutter return with fewer than `min_support` clutter neighbours (of 8) is noise;
//  * a pixel without return is no evidence when a pixel within `fill_radius` has one (a
//    dropout, a face seen edge-on at a rim); in a wider gap, up to `gap_radius` from returns
//    (the side of a box seen edge-on gives none), it is occupied from the nearest clutter
//    return around it down, and no evidence when only modelled surfaces are around; with no
//    return within `gap_radius` its ray is unseen: occupied inside the V-area;
//  * space hidden only by a located part or a modelled body is not in the model: behind the
//    part is the part, behind a model is the model.

#include <cstdint>
#include <string>
#include <vector>

#include "core/perception/depth_map.hpp"
#include "core/world/scene.hpp"
#include "core/world/sensed.hpp"

namespace handey {

struct OccupancyOptions {
  double cell = 0.005;       ///< voxel size (m)
  double padding = 0.006;    ///< every box grown by this (m): the margin kept from clutter
  double tolerance = -1.0;   ///< see the policy; negative: max(4 mm, 4 noise_sigma)
  double noise_sigma = 0.0;  ///< of the range finder (m)
  double part_tolerance = 0.006;
  int min_support = 3;
  int fill_radius = 2;
  /// A pixel without return with none within fill_radius but some within this (pixels) is in
  /// a gap between returns: with clutter among them, occupied from the nearest clutter return
  /// down; with none, no evidence. Only a pixel with no return that near is unseen.
  int gap_radius = 8;
  /// Bodies located in this map (the parts whose poses came from it): their surfaces explain
  /// returns within part_tolerance.
  std::vector<std::string> located;
  /// Where the map came from, recorded with the model ("simulated range finder, seed 1").
  std::string source;
};

/// Builds the model of `map` for a world in which every body but the clutter is where the
/// planner believes it (the located parts at their located poses). The V-area is the scene's:
/// its floor (min z) is the table, below which nothing is occupied. An empty V-area or a map
/// without returns gives a model that says so in `note` (and is empty, or, for a V-area the
/// sensor never saw, the whole V-area). Throws InputError for options out of range (cell or
/// padding not positive and finite, negative tolerances) or an unknown located body.
SensedOccupancy buildOccupancy(const DepthMap& map, const Scene& believed,
                               const OccupancyOptions& options = {});

/// The model of what the scene's range finder sees of the world as it is (simulated, the
/// clutter included, with `seed`), or of `map` when one is given, with `located` explained as
/// located parts: how the monitor and the partially automatic mode know the clutter.
SensedOccupancy senseOccupancy(const Scene& scene, std::uint64_t seed,
                               const std::vector<std::string>& located,
                               const DepthMap* map = nullptr);

/// The tolerance within which a return counts as the modelled surface behind it (4 mm, or 4
/// noise sigmas if more): clutter thinner than this is not seen.
double occupancyTolerance(double noise_sigma);

/// The policy above in one paragraph, as plans record it.
std::string occupancyPolicy(const OccupancyOptions& options, double tolerance);

}  // namespace handey
