#pragma once
// The localization benchmark: generated scenes of a bundled part resting on
// the table of a base workcell in one of its stable placements, at a random spot of the
// V-area, partly hidden by clutter (0 to 60 % of its visible pixels, stratified in bands), with
// noise 0.5 to 2 mm; and the runner that scores our Localizer (and the OpenCV PPF baseline) on
// them, success = within 5 mm and 3 degrees of the truth up to the part's symmetries.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/depth_map.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// A part of the benchmark: a name and its closed model (in its own frame).
struct BenchPart {
  std::string name;
  PolyhedronPtr model;
};

/// The bundled parts (part_a, part_b, l_bracket, wedge, t_block, hex_prism) from a folder of
/// STL files. Throws InputError naming the file when one is missing or not closed.
std::vector<BenchPart> loadBundledParts(const std::string& parts_dir);

/// A way the part rests on a plane: `rotation` turns the part's frame so that convex-hull face
/// `hull_face` faces straight down; the lowest point of the rotated part is then at z = -lift.
/// Only hull faces whose polygon contains the projection of the centre of mass are stable
/// (core/geometry/placements.hpp computes them).
struct StablePlacement {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double lift = 0.0;  ///< -min z of the rotated part
  int hull_face = -1;
  Eigen::Vector3d down = Eigen::Vector3d::UnitZ();  ///< the face's outward normal, part frame
};
/// Stable placements of a closed model, ordered by hull-face index. `margin` (m): the centre of
/// mass must project at least this far inside the face polygon.
std::vector<StablePlacement> benchPlacements(const Polyhedron& model, double margin = 1e-3);

/// Part pixels seen by a camera with and without the clutter in front of them.
struct OcclusionMeasure {
  int pixels_alone = 0;    ///< part pixels not hidden by the non-clutter meshes
  int pixels_visible = 0;  ///< ... nor by the clutter meshes
  double occlusion = 0.0;  ///< 1 - visible / alone (0 when alone is 0)
};
/// Exact first-hit counting by ray casting (no noise, every ray that meets a surface counts):
/// a part pixel is visible when no other mesh is hit nearer along its ray. `others` with
/// SimMesh::clutter set are the clutter; the rest (table, obstacles) hide the part in both
/// counts.
OcclusionMeasure measureOcclusion(const CameraModel& camera, const SimMesh& part,
                                  const std::vector<SimMesh>& others);

/// One piece of generated clutter.
struct BenchClutter {
  enum class Kind { Box, Cylinder };
  /// near: standing on the table beside the part; over: a plank resting on the part or a bar
  /// floating above it; elsewhere: standing somewhere else in the V-area.
  enum class Place { Near, Over, Elsewhere };
  Kind kind = Kind::Box;
  Place place = Place::Near;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< box size; cylinder (2r, 2r, length)
  Pose pose = Pose::Identity();                    ///< the centred solid's frame in the world
  PolyhedronPtr geometry;
};
const char* toString(BenchClutter::Kind kind);
const char* toString(BenchClutter::Place place);

/// Occlusion bands of the report: [0, 0.2), [0.2, 0.4), [0.4, 0.6].
constexpr int kOcclusionBands = 3;
int occlusionBand(double occlusion);
const char* occlusionBandName(int band);  ///< "0-20%", "20-40%", "40-60%"

/// One generated scene.
struct BenchScene {
  int index = 0;
  int part = 0;  ///< index into the generator's parts
  std::string part_name;
  Pose truth = Pose::Identity();  ///< the part's frame in the world
  int placement = 0;              ///< index into stablePlacements(part)
  double yaw = 0.0;
  double noise_sigma = 0.0;  ///< m
  uint64_t render_seed = 0;  ///< seed of the depth map's noise
  int target_band = 0;
  double target_occlusion = 0.0;
  OcclusionMeasure occlusion;  ///< measured
  std::vector<BenchClutter> clutter;
};

struct BenchGeneratorOptions {
  uint64_t seed = 1;
  double noise_min = 0.0005, noise_max = 0.002;  ///< m, uniform
  double max_occlusion = 0.6;
  int attempts = 40;  ///< clutter layouts tried per scene before keeping the closest
};

/// Builds benchmark scenes from a base workcell: its obstacles (table...), range finder and
/// V-area are kept; its parts and clutter are left out. Scene i depends only on (seed, i), so
/// the first M scenes of any run are the same. generate() and render() are const.
class LocateBenchGenerator {
 public:
  /// Throws InputError when the base scene has no V-area, no surface under it, or parts is
  /// empty or holds a part without a stable placement.
  LocateBenchGenerator(const Scene& base, std::vector<BenchPart> parts,
                       const BenchGeneratorOptions& options = {});

  BenchScene generate(int index) const;
  std::vector<BenchScene> generate(int first, int count) const;

  /// The depth map of the scene with its noise (seeded by render_seed).
  DepthMap render(const BenchScene& scene) const;
  /// The same with more solids in the world (e.g. the gripper holding the part in a look).
  DepthMap render(const BenchScene& scene, const std::vector<SimMesh>& extra) const;
  /// How our localizer is told about a scene: the V-area as its search region, the part resting
  /// on the table (unless `resting` is false), the scene's noise.
  LocateOptions locateOptions(const BenchScene& scene, bool resting = true) const;
  /// The whole world of the scene as meshes (obstacles, part, clutter flagged).
  std::vector<SimMesh> meshes(const BenchScene& scene) const;
  /// The noise-free depth map of the scene with the part moved to `part_pose` (world).
  DepthMap renderExact(const BenchScene& scene, const Pose& part_pose) const;

  const std::vector<BenchPart>& parts() const { return parts_; }
  const std::vector<StablePlacement>& placements(int part) const { return placements_[part]; }
  const CameraModel& camera() const { return camera_; }
  const AxisBox& vArea() const { return v_area_; }
  double tableHeight() const { return table_z_; }

 private:
  std::vector<SimMesh> obstacles_;
  std::vector<BenchPart> parts_;
  std::vector<std::vector<StablePlacement>> placements_;
  BenchGeneratorOptions options_;
  CameraModel camera_;
  AxisBox v_area_;
  double table_z_ = 0.0;
};

/// What the runner records for one method on one scene.
struct MethodOutcome {
  bool ran = false;
  bool found = false;
  bool success = false;
  double translation_error = 0.0;  ///< m (symmetry-aware), when found
  double rotation_error = 0.0;     ///< rad, when found
  double score = 0.0;
  double time_ms = 0.0;
  std::string reason;
  /// Ours only, for diagnosis: the score the localizer gives the true pose (not timed). A
  /// failure with truth_score above score is a search failure (the truth was never
  /// hypothesized); below, a scoring failure (a wrong pose explains the map as well).
  double truth_score = 0.0;
  /// Ours only, for a found pose that is not a success: how many pixels of the noise-free map
  /// with the part at the truth differ from the map with it at the found pose (the larger of
  /// both directions; a pixel differs when no pixel within one of it in the other map agrees
  /// within 3 mm). -1 when not measured. At most LocateBenchOptions::indistinguishable_pixels:
  /// the map cannot tell the two poses apart (the detail that would is hidden).
  int view_difference = -1;
  bool indistinguishable = false;
  /// Ours only: poses the localizer reported beside its answer as ones the map may not tell
  /// from it (LocateReport::alternatives), and whether the truth is among them (a failure the
  /// localizer flagged as ambiguous rather than one it was sure of).
  int alternatives = 0;
  bool truth_among_alternatives = false;
};

/// Second looks (second_look.hpp) at a scene where ours reported alternatives beside its
/// answer: the part turned before the range finder, another map, the candidates compared; again
/// with those left.
struct SecondLookOutcome {
  int candidates = 0;              ///< the answer and its alternatives
  bool held = false;               ///< the gripper holds it in the looks (false: no grasp fits)
  int turns_unreachable = 0;       ///< turns of the first look the arm cannot show
  int looks = 0;                   ///< maps taken (0: no turn told the candidates apart)
  std::vector<std::string> turns;  ///< the turn of each look
  bool settled = false;            ///< one distinct pose left
  int remaining = 0;               ///< distinct poses left
  int answer = 0;                  ///< index among the candidates (0: the first look's answer)
  double time_ms = 0.0;  ///< choosing the turns and comparing (not the sensor, not the arm)
};

struct BenchSceneResult {
  BenchScene scene;
  MethodOutcome ours;
  MethodOutcome ppf;
  /// Ours with a second look where the first map left alternatives (the same as ours
  /// elsewhere; its time includes the second look's computation).
  MethodOutcome two_looks;
  SecondLookOutcome second_look;
};

struct BandSummary {
  int band = 0;
  int scenes = 0;
  int successes = 0;
  double success_rate = 0.0;
  int indistinguishable = 0;  ///< failures of the band whose found pose renders as the truth
};

struct MethodSummary {
  int scenes = 0;
  int successes = 0;
  double success_rate = 0.0;
  std::vector<BandSummary> by_band;  ///< kOcclusionBands entries
  double median_ms = 0.0;
  double p90_ms = 0.0;
  /// Failures whose found pose renders as the truth does (MethodOutcome::indistinguishable),
  /// and the rate of successes plus those.
  int indistinguishable = 0;
  double success_or_indistinguishable_rate = 0.0;
  /// Failures with the truth among the alternatives the localizer reported (flagged as
  /// ambiguous), and those of them that are also indistinguishable.
  int truth_among_alternatives = 0;
  int indistinguishable_and_flagged = 0;
};

struct LocateBenchOptions {
  int count = 200;
  int ppf_count = 30;  ///< PPF runs on the first ppf_count scenes
  BenchGeneratorOptions generator;
  double max_translation_error = 0.005;                              ///< m
  double max_rotation_error = 3.0 * 3.14159265358979323846 / 180.0;  ///< rad
  /// Tell our localizer that the part lies on the table (LocateOptions::resting_on_support),
  /// as every generated part does; false searches free poses in the V-area.
  bool resting_on_support = true;
  /// A wrong pose whose noise-free map differs from the truth's in at most this many pixels
  /// (beyond a one-pixel shift) is reported as indistinguishable from it.
  int indistinguishable_pixels = 2;
  /// Where ours reports alternatives, take a second look with the part turned before the range
  /// finder (BenchSceneResult::two_looks), held above the V-area's centre this high above the
  /// highest thing the first map saw there (m).
  bool second_look = true;
  double show_clearance = 0.12;
  int max_looks = 3;
};

struct LocateBenchReport {
  LocateBenchOptions options;
  std::vector<BenchSceneResult> scenes;
  MethodSummary ours;
  MethodSummary ppf;
  MethodSummary two_looks;        ///< ours with the second looks
  int second_looks = 0;           ///< scenes where at least one more map was taken
  int second_looks_decisive = 0;  ///< ... and the looks left one distinct pose
  /// PPF training, per part that appears in the PPF scenes (seconds, in part order).
  std::vector<std::pair<std::string, double>> ppf_training_s;
  std::vector<std::pair<std::string, int>> ppf_model_points;
  std::string ppf_settings;  ///< the steps used, for the report
  double generation_s = 0.0;
};

/// Summary over the scenes' outcomes of one method (ours: pick = &BenchSceneResult::ours).
MethodSummary summarize(const std::vector<BenchSceneResult>& results,
                        MethodOutcome BenchSceneResult::*pick);

/// Success criterion: within the tolerances of the options, up to the symmetries.
bool withinTolerance(const Pose& truth, const Pose& estimate, const std::vector<Pose>& symmetries,
                     const LocateBenchOptions& options, double* translation_error = nullptr,
                     double* rotation_error = nullptr);

/// Runs the benchmark: generates options.count scenes, runs our Localizer on each (one per
/// part, built once), and the PPF baseline (trained once per part) on the first ppf_count.
/// `progress` (may be empty) receives one line per scene.
LocateBenchReport runLocateBench(const Scene& base, const std::vector<BenchPart>& parts,
                                 const LocateBenchOptions& options,
                                 const std::function<void(const std::string&)>& progress = {});

}  // namespace handey
