#pragma once
// Finding a known part in a depth map (paper section 4.4): hypothesize and verify. Pairs of
// scene segments are matched to pairs of model edges under pairwise angle and distance
// constraints (the pruning of an interpretation tree); a compatible pair fixes a pose; each
// pose is verified by predicting the depth the model would produce there and comparing it
// with the observed map (points explained, free space violated), then refined on the depth
// data. A symmetric part has several equivalent poses: all are reported as such.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/depth_map.hpp"
#include "core/perception/edges.hpp"

namespace handey {

/// An axis-aligned box in the world (e.g. the scene's V-area).
struct SearchRegion {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& p, double margin = 0.0) const {
    return (p.array() >= min.array() - margin).all() && (p.array() <= max.array() + margin).all();
  }
};

struct LocateOptions {
  EdgeOptions edges;
  /// Pairwise constraints between two segments and two model edges.
  double angle_tolerance = 0.10;      ///< radians
  double distance_tolerance = 0.008;  ///< metres (distance between the two lines)
  /// A predicted pixel is explained when the observed depth is within this (plus 3 sigma).
  double depth_tolerance = 0.004;
  double noise_sigma = 0.001;  ///< expected depth noise of the sensor (m)
  /// When set, the part's centre of mass must lie in this world box (margin 1 cm), and no
  /// hypothesis is kept whose model goes below region.min.z by more than the margin (table).
  bool use_region = false;
  SearchRegion region;
  /// With use_region: the part lies on the region's floor (region.min.z, the table), its
  /// lowest point within 1 cm of it, as a part put down in the V-area does. Rules out poses
  /// floating above the table or sunk into an unmodelled object that happens to look like it.
  /// The pose reported then rests in one of the part's stable placements (within 5 degrees of
  /// one and 3 mm of the table): a pose tipped off them, sunk into the table or floating on a
  /// box is reported at most as an alternative the map itself cannot tell from the answer.
  bool resting_on_support = false;
  /// Budget: at most this many hypotheses are verified in full (best pre-scores first).
  int max_verified = 1000;
  /// A pose is accepted when its score reaches this (fraction of the predicted pixels that
  /// are explained, minus twice the fraction that violate free space).
  double min_score = 0.3;
  /// Hypotheses at distinct poses scoring within this of the best are reported as
  /// alternatives (the map cannot tell them apart).
  double ambiguity_margin = 0.05;
  bool refine = true;
  uint64_t seed = 1;  ///< for any sampling; the same seed gives the same answer
  /// Checked between the phases (edges, hypotheses, verification): a stopped search reports
  /// Timeout or Cancelled and no pose.
  StopCondition stop;
};

/// A scene segment matched to a model edge.
struct SegmentMatch {
  int segment = -1;  ///< index into LocateReport::segments
  int edge = -1;     ///< index into the model's Polyhedron::edges()
};

struct PoseHypothesis {
  Pose model_in_camera = Pose::Identity();  ///< the part's frame in the optical frame
  Pose model_in_world = Pose::Identity();   ///< the part's frame in the world
  double score = 0.0;
  int predicted = 0;  ///< pixels where the model would be seen
  int explained = 0;  ///< ... and the observed depth agrees
  int violated = 0;   ///< ... but the sensor saw past the model (free space violated)
  int occluded = 0;   ///< ... and something nearer hides it
  int missing = 0;    ///< ... and the sensor returned nothing
  /// Outline pixels where the map just past the model's outline could be read, and those of
  /// them where the face goes on past it (the object there is bigger than the model).
  int outline = 0, continued = 0;
  /// Samples of the model's visible edges in view, and those lying on an edge of the map.
  int edge_considered = 0, edge_supported = 0;
  std::vector<SegmentMatch> matches;
};

struct LocateReport {
  bool found = false;
  PoseHypothesis best;                     ///< meaningful when found
  std::vector<PoseHypothesis> equivalent;  ///< best composed with each model symmetry
  /// Other poses scoring as well (ambiguity), and those over the same part of the map that
  /// explain it as well as the best (a twin whose telling detail is hidden).
  std::vector<PoseHypothesis> alternatives;
  double best_score_seen = 0.0;
  std::vector<Segment3> segments;
  int hypotheses_generated = 0;
  int hypotheses_verified = 0;
  /// Ok when found; NoSolution with the reason nothing was found; Timeout or Cancelled. The
  /// timing's phases are "edges", "match" and "verify".
  StageReport stage;
};

/// A part model prepared for localization (edges, surface samples, symmetries). Build once
/// per part, locate in many maps; locate() is const and thread-safe.
class Localizer {
 public:
  /// Throws InputError for a null or empty model.
  explicit Localizer(PolyhedronPtr model);

  const Polyhedron& model() const { return *model_; }
  const PolyhedronPtr& sharedModel() const { return model_; }
  /// The rigid motions (in the model's frame) that map the model onto itself; first identity.
  const std::vector<Pose>& symmetries() const { return symmetries_; }

  /// Finds the part in the map. Throws InputError for a map without valid pixels.
  LocateReport locate(const DepthMap& map, const LocateOptions& options = {}) const;
  /// The same with the map's segments already extracted (e.g. shown to the operator first).
  LocateReport locate(const DepthMap& map, std::vector<Segment3> segments,
                      const LocateOptions& options = {}) const;

  /// Scores a given pose (the part's frame in the map's optical frame) as locate() scores its
  /// hypotheses, with the segments that lie on the model's edges there; no search, no
  /// refinement. For checking that a part is still where it was believed to be.
  PoseHypothesis verify(const DepthMap& map, const std::vector<Segment3>& segments,
                        const Pose& model_in_camera, const LocateOptions& options = {}) const;
  /// The pose refined on the map (as locate() refines its best hypotheses), then scored.
  PoseHypothesis refine(const DepthMap& map, const std::vector<Segment3>& segments,
                        const Pose& model_in_camera, const LocateOptions& options = {}) const;

  /// Edges, edge pairs and surface samples derived from the model (defined in the .cpp).
  struct Prepared;

 private:
  // locate() once the segments and the distance of every pixel to the nearest edge pixel
  // (for checking that a hypothesis's outline is seen) are known.
  LocateReport locateWith(const DepthMap& map, std::vector<Segment3> segments,
                          const std::vector<float>& edge_distance,
                          const LocateOptions& options) const;

  PolyhedronPtr model_;
  std::vector<Pose> symmetries_;
  std::shared_ptr<const Prepared> prepared_;
};

/// Translation (m) and rotation (rad) error between two poses of a part, the smallest over
/// the part's symmetries: min over S of the error between truth and estimate * S.
struct PoseError {
  double translation = 0.0;
  double rotation = 0.0;
};
PoseError symmetricPoseError(const Pose& truth, const Pose& estimate,
                             const std::vector<Pose>& symmetries);

}  // namespace handey
