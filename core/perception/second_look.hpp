#pragma once
// A second look at a part whose first depth map leaves several poses open: the detail that
// tells them apart (part B's groove, the end of a bar) faces away from the range finder or
// lies on the table, so that every candidate renders as the map shows. The arm lifts the part
// with a grasp on what the map saw (the candidates share it), turns it before the range finder
// so that the hidden side faces the sensor, and a second map settles which candidate it was.
// The paper plans a sensor for the same purpose: the relative position between the gripper and
// the part once grasped (section 3).
//
// Candidates a few millimetres or degrees apart are one pose (the first map's refinement
// variants): a look tells apart the distinct ones (a half turn, a part on another face).
// planSecondLook() chooses the turn, among quarter and half turns about the world's x and y axes
// and its horizontal diagonals and 45-degree tilts about x and y, that the arm can show (when
// told how to check), under which the most pairs of distinct candidates have predicted
// maps that differ. resolveSecondLook() fits each candidate to the look's map, weighs every two
// on the pixels where they differ and keeps those no other one explains clearly better. When
// more than one distinct pose remains (one turn cannot show every hidden side), another look
// with those is planned: lookAgain().

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/perception/depth_map.hpp"
#include "core/perception/localizer.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"

namespace handey {

/// Tolerances that make two candidates one pose (up to the part's symmetries).
struct SamePoseTolerance {
  double translation = 0.010;                               ///< m
  double rotation = 10.0 * 3.14159265358979323846 / 180.0;  ///< rad
};

struct SecondLookOptions {
  /// Where the part's centre is held for the look (world, m).
  Eigen::Vector3d show_point = Eigen::Vector3d::Zero();
  /// A turn tells two candidates apart when their noise-free maps differ in at least this many
  /// pixels (beyond a one-pixel shift, depth tolerance below).
  int min_difference_px = 30;
  double difference_tolerance = 0.003;  ///< m
  std::vector<Pose> symmetries;         ///< of the part (identity first), for SamePoseTolerance
  SamePoseTolerance same;
  /// What moves with the part, where the part lies (the world): the gripper holding it
  /// (gripperHolding). It hides some of the part in every look; empty: the part alone.
  std::vector<SimMesh> held;
  /// A turn is only considered when this accepts its motion of the part (e.g. the arm can
  /// hold the gripper there: inverse kinematics of motion * grip); empty: every turn. A turn
  /// refused at the show point is tried at the show point moved by each of `show_offsets` in
  /// turn (the part stays well inside the view; the wrist may reach a turn a little aside).
  std::function<bool(const Pose& motion)> feasible;
  std::vector<Eigen::Vector3d> show_offsets{{-0.08, 0.0, 0.0}, {0.08, 0.0, 0.0},
                                            {0.0, -0.08, 0.0}, {0.0, 0.08, 0.0},
                                            {0.0, 0.0, 0.10},  {-0.08, 0.0, 0.10}};
};

/// The turn chosen for a look.
struct SecondLookPlan {
  /// The turn tells apart at least one pair of distinct candidates (false when they are all
  /// one pose, or no turn shows what differs).
  bool informative = false;
  /// The rigid motion of the part in the world, from where it lay to where it is shown (the
  /// arm's grasp G and show pose S give it as S * G^-1, whatever the part's true pose).
  Pose motion = Pose::Identity();
  std::string turn;          ///< e.g. "quarter turn about world +x"
  int pairs = 0;             ///< pairs of distinct candidates
  int pairs_told_apart = 0;  ///< ... whose predictions differ enough under the turn
  int difference_px = 0;     ///< the smallest difference among those pairs
  int turns_considered = 0;
  int turns_infeasible = 0;  ///< refused by SecondLookOptions::feasible wherever shown
};

/// Where to hold the part for a look: above the middle of `region` (e.g. the V-area), `clearance`
/// above the highest return of `map` over the region's footprint, so that nothing the sensor
/// sees there is between it and the part. Throws InputError for a map without valid pixels.
Eigen::Vector3d showPointAbove(const DepthMap& map, const SearchRegion& region, double clearance);

/// The options of a look in a workcell: held above what `map` saw in `region` (showPointAbove,
/// 12 cm), the part's symmetries, the scene's gripper holding it as `answer` (world) has it,
/// and only the turns the scene's arm reaches (inverse kinematics of the turned gripper; no
/// check when the scene has no robot). `ik`: the scene's arm's solver when the caller has one
/// (a workcell model's); null: the arm is loaded. Throws InputError for a robot that does not
/// load.
SecondLookOptions lookOptionsFor(const Scene& scene, const Localizer& localizer,
                                 const DepthMap& map, const SearchRegion& region,
                                 const Pose& answer, IkSolverPtr ik = nullptr);

/// Chooses the turn for candidates (the part's frame in the world where it lay, first the
/// localizer's answer). Two candidates are told apart by a turn when, with one refined on the
/// other's predicted map (as resolveSecondLook() refines them), their maps still differ.
/// Throws InputError for a null model, no candidate, a non-finite candidate or show point.
SecondLookPlan planSecondLook(const Localizer& localizer, const std::vector<Pose>& candidates,
                              const CameraModel& camera, const SecondLookOptions& options);

struct ResolveOptions {
  double noise_sigma = 0.001;  ///< the sensor's depth noise (m)
  /// What is left of a candidate's pose error after refinement, as a depth spread (m): residuals
  /// are weighed with hypot(noise_sigma, pose_spread).
  double pose_spread = 0.0015;
  double cap_sigmas = 4.0;  ///< residuals are capped at this many sigmas (outliers, occluders)
  /// Two distinct candidates are weighed on the pixels where their predictions differ (beyond
  /// a one-pixel shift and this depth tolerance), when there are at least min_difference_px of
  /// them; the one that explains them worse by decisive_gap (twice a log-likelihood ratio under
  /// Gaussian noise) is ruled out.
  double difference_tolerance = 0.003;  ///< m
  int min_difference_px = 30;
  double decisive_gap = 40.0;
  SamePoseTolerance same;
};

/// What a look says of the candidates.
struct SecondLookVerdict {
  /// The candidates no other one ruled out (by index, ascending), one per distinct pose: the
  /// lowest index of its group, the first map's ranking.
  std::vector<int> remaining;
  int chosen = -1;  ///< the one of them whose best member costs least
  /// One distinct pose remains.
  bool decisive = false;
  /// Per candidate: the robust squared residual (in units of sigma^2, each pixel capped at
  /// `cap_sigmas`^2) of the map against its prediction, over the pixels where any candidate
  /// predicts the part. Lower is better.
  std::vector<double> cost;
  /// Per candidate: its pose in the map (the part's frame in the world): the predicted one or
  /// the one fitted to the map's points, whichever costs less (a candidate a degree or two off
  /// would otherwise lose to a wrong one that happens to be closer).
  std::vector<Pose> shown;
  int pixels = 0;  ///< pixels compared
};

/// Says which candidates (the part's frame in the world where it lay), moved by `motion` (with
/// `held`, as SecondLookOptions::held), the map shows. Throws InputError for no candidate, a
/// non-finite motion, or a map without valid pixels.
SecondLookVerdict resolveSecondLook(const Localizer& localizer, const std::vector<Pose>& candidates,
                                    const Pose& motion, const DepthMap& map,
                                    const ResolveOptions& options = {},
                                    const std::vector<SimMesh>& held = {});

/// The workcell's gripper holding a part lying at `part_pose`, as solids in the world: from
/// above, its jaws across the part's narrowest horizontal extent that the opening admits
/// (across its edges seen from above, and every 15 degrees), the grip point over the centre of that
/// extent, finger tips down to the part's middle height. Not ok (no solids) when no extent fits
/// between the jaws. For the simulated looks, where the gripper hides part of what is shown.
struct GripperHold {
  bool ok = false;                  ///< some extent fits between the jaws
  Pose gripper = Pose::Identity();  ///< the gripper frame G in the world
  double opening = 0.0;             ///< m
  std::vector<SimMesh> solids;      ///< its boxes in the world (Gripper::boxes order)
};
GripperHold gripperHolding(const Gripper& gripper, const Polyhedron& model, const Pose& part_pose);

/// Whether two poses of a part are the same within the tolerance, up to its symmetries.
bool samePose(const Pose& a, const Pose& b, const std::vector<Pose>& symmetries,
              const SamePoseTolerance& tolerance);

/// The poses a look chooses among: the localizer's answer, then its alternatives (world).
std::vector<Pose> lookCandidates(const LocateReport& report);

/// How many distinct poses the candidates hold (poseGroups' groups).
int distinctPoses(const std::vector<Pose>& candidates, const std::vector<Pose>& symmetries,
                  const SamePoseTolerance& tolerance = {});

/// The candidates grouped into distinct poses: group[i] is the lowest index j with candidate j
/// the same pose as candidate i (j's own group being j).
std::vector<int> poseGroups(const std::vector<Pose>& candidates,
                            const std::vector<Pose>& symmetries,
                            const SamePoseTolerance& tolerance);

/// Looks until one distinct pose remains, at most `max_looks` times: plans a turn, `acquire`
/// returns the map of the part moved by it, resolves, and goes on with the candidates left.
struct LookSequence {
  int looks = 0;         ///< maps taken
  int answer = 0;        ///< index into the candidates
  bool settled = false;  ///< one distinct pose remains (or the candidates were all one)
  std::vector<int> remaining;
  std::vector<std::string> turns;
  int turns_infeasible = 0;  ///< over the looks planned, refused by SecondLookOptions::feasible
};
LookSequence lookAgain(const Localizer& localizer, const std::vector<Pose>& candidates,
                       const CameraModel& camera, const SecondLookOptions& plan_options,
                       const ResolveOptions& resolve_options, int max_looks,
                       const std::function<DepthMap(const Pose& motion)>& acquire);

}  // namespace handey
