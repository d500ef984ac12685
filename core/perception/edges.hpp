#pragma once
// Edges of a depth map and the 3-D line segments fitted to them (paper section 4.4): jump
// edges (depth discontinuities; the pixel on the near side is kept, since the far side is the
// background seen past the object's outline) and crease edges (surface-normal discontinuities
// on a continuous surface, the visible edges between two faces of a part).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/perception/depth_map.hpp"

namespace handey {

enum class EdgeKind : uint8_t { None = 0, Jump = 1, Crease = 2 };
const char* edgeKindName(EdgeKind kind);

/// Thresholds of edge detection and segment fitting. Lengths in metres, angles in radians.
struct EdgeOptions {
  /// A neighbour pair is a jump when |z1 - z2| > jump_absolute + jump_relative * min(z1, z2).
  double jump_absolute = 0.006;
  double jump_relative = 0.01;
  /// Returns on either side of a run of at most this many pixels without return (a steep face
  /// the sensor sees edge-on, a shadow) make a jump too, on the near side, when they differ
  /// by the jump threshold. 0: only neighbouring returns make jumps.
  int jump_gap_px = 8;
  /// Steps too small for a jump (the rim of a thin plate on the table) are found between the
  /// planes fitted on either side of a pixel pair: a step when they differ by more than
  /// step_min and by step_sigmas standard deviations of the difference, for the noise of the
  /// map (estimated from the residuals of the plane fits, not taken from noise_sigma).
  double step_min = 0.003;
  double step_sigmas = 5.0;
  /// Half-size (pixels) of the window over which surface normals are fitted. 2 suits 1 mm
  /// noise at about 1 m; use 3 for 2 mm (normal noise grows as sigma / window^2).
  int normal_window = 2;
  /// Normals on either side of a pixel differing by more than this make it a crease.
  double crease_angle = 0.5235987755982988;  // 30 degrees
  /// Segments: minimum number of supporting pixels and minimum 3-D length. A 3 cm edge
  /// seen from 1.1 m spans about 14 pixels, 13 chain pixels when diagonal in the image.
  int min_support = 8;
  double min_length = 0.015;
  /// A supporting pixel lies within this distance (plus 3 noise sigmas of its depth) of its line.
  double max_point_distance = 0.003;
  /// Expected depth noise of the sensor (m), widening the inlier band of the line fits.
  double noise_sigma = 0.001;
  /// Chains are split into straight pieces where they leave the chord by more than this
  /// (pixels, in the image: a straight 3-D edge projects to a straight image line).
  double split_tolerance_px = 2.0;
  /// Collinear segments of one kind separated by at most this gap (pixels) are merged.
  double merge_gap_px = 6.0;
};

/// Per-pixel edge labels (row-major, width x height) and the normals used for creases.
struct EdgeMap {
  int width = 0;
  int height = 0;
  std::vector<EdgeKind> kind;            ///< EdgeKind::None where no edge
  std::vector<Eigen::Vector3f> normals;  ///< optical frame, towards the sensor; 0 where unknown
  EdgeKind at(int u, int v) const { return kind[static_cast<size_t>(v) * width + u]; }
};

/// A straight 3-D edge segment seen in a depth map, in the sensor's optical frame.
struct Segment3 {
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();  ///< end points: the extreme supporting points
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();  ///< projected on the fitted line
  EdgeKind kind = EdgeKind::None;
  std::vector<int> pixels;  ///< supporting pixels, index v * width + u
  double residual = 0.0;    ///< RMS distance of the supporting points to the line (m)

  Eigen::Vector3d direction() const { return (p1 - p0).normalized(); }
  double length() const { return (p1 - p0).norm(); }
  Eigen::Vector3d midpoint() const { return 0.5 * (p0 + p1); }
};

/// Labels jump and crease pixels of the map. Jumps: between 4-neighbours, the nearer pixel is
/// labelled; a return next to no return is not a jump (returns also vanish at grazing angles).
/// Normals: plane fits of 1/z over (2 normal_window + 1)^2 windows, gated so that no window
/// mixes the two sides of a jump. Creases: normals of the windows on opposite sides of the
/// pixel differ by more than crease_angle over a continuous surface, thinned to one pixel by
/// non-maximum suppression. Steps (see step_min) are labelled as jumps, on the near side; a
/// lone step pixel, touching no other jump, is dropped as noise. A map whose pixels all lack a
/// return gives no edges (no error).
/// Throws InputError for a map without pixels, a depth array of the wrong size, a non-finite
/// depth, or options out of range (e.g. normal_window outside [1, 10]). Keeps about 26 MB
/// of scratch memory per calling thread between calls for a 640 x 480 map (thread-safe).
EdgeMap detectEdges(const DepthMap& map, const EdgeOptions& options = {});
/// The same into `edges`, reusing its buffers: a caller detecting edges in many maps of one
/// size (the localizer) takes no fresh pages for each (4.3 MB at 640 x 480).
void detectEdges(const DepthMap& map, const EdgeOptions& options, EdgeMap& edges);

/// Links the edge pixels into chains, splits them at corners and fits each straight piece
/// robustly (outlying pixels rejected) into a 3-D segment. Segments shorter than min_length
/// or with fewer than min_support pixels are dropped. Deterministic; sorted longest first.
/// Pieces are split where they bend in the image (Douglas-Peucker, split_tolerance_px) and in
/// space (smoothed points, max_point_distance); collinear pieces of one kind with a gap of at
/// most merge_gap_px are merged when their union still fits one line. Segments within 11.5
/// degrees of the line of sight are dropped (any cluster of pixels fits such a line).
/// Throws InputError when `edges` does not match the map's size.
std::vector<Segment3> fitSegments(const DepthMap& map, const EdgeMap& edges,
                                  const EdgeOptions& options = {});

/// detectEdges then fitSegments.
std::vector<Segment3> extractSegments(const DepthMap& map, const EdgeOptions& options = {});

}  // namespace handey
