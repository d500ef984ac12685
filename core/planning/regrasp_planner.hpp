#pragma once
// The regrasp planner (paper section 4.7): when no grasp that picks the part up also lets it
// be assembled, the part is put down in the scene's regrasp area and picked up again, perhaps
// several times. Placements (stable faces of the hull, turned by phi about the vertical) and
// grasps (turned by theta about the grasp axis) give, for every pair, a theta-phi map of the
// (theta, phi) at which the arm holds the part there without collision; the maps make the
// regrasp graph, and a search in it gives the sequence of put-downs and pick-ups.

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/contract.hpp"
#include "core/common/pose.hpp"
#include "core/planning/grasp_planner.hpp"
#include "core/planning/placements.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct RegraspOptions {
  /// Sampling of theta and of phi over [0, 2 pi) (rad); 2 pi must be a whole number of steps
  /// within 1e-9 (10 degrees gives 36 x 36 samples per map).
  double resolution = 10.0 * 3.14159265358979323846 / 180.0;
  /// Height (m) above its resting place at which the arm holds the part in a map: resting
  /// contact is not a collision. The configurations of the maps hold the part there (it is
  /// put down and picked up from there).
  double lift = 0.001;
  /// With the part resting on the table, the gripper must stay this far above the table top
  /// (m): the grasp planner's minimum, kFingertipClearance.
  double table_clearance = kFingertipClearance;
  /// Also the grasps moved along their edges toward either end (GraspRequest::along_edge):
  /// about half as many grasps again, which hold a part put down on another side farther from
  /// the table. The interpreter builds this denser graph when the first finds no sequence.
  bool along_edge = false;
};

/// The valid (theta, phi) samples of one placement-grasp pair and, for each, the arm
/// configuration (the first collision-free IK branch). A sample is valid when theta lies in
/// the grasp's range (the fingers miss the part), the part resting there fits in the regrasp
/// area, the gripper clears the table, IK has a solution and the arm holding the part
/// collides with nothing modelled (self-collision included).
struct ThetaPhiMap {
  int placement = -1;
  int grasp = -1;
  int n_theta = 0;
  int n_phi = 0;
  /// n_phi x n_theta, row per phi: index into `configurations`, -1 where invalid.
  std::vector<int> cell;
  std::vector<IkJoints> configurations;
  /// Per phi: the representative theta sample (the middle of its longest run of valid ones),
  /// -1 when no theta is valid at that phi.
  std::vector<int> best_theta;

  bool valid(int phi, int theta) const {
    return cell[static_cast<size_t>(phi * n_theta + theta)] >= 0;
  }
  bool phiValid(int phi) const { return best_theta[static_cast<size_t>(phi)] >= 0; }
  int validCount() const { return static_cast<int>(configurations.size()); }
  bool empty() const { return configurations.empty(); }
  /// Configuration at a valid sample.
  const IkJoints& at(int phi, int theta) const {
    return configurations[static_cast<size_t>(cell[static_cast<size_t>(phi * n_theta + theta)])];
  }
};

/// Why a placement takes no part in regrasping (empty when it does).
struct PlacementUse {
  bool fits = false;     ///< the part stays inside the regrasp area at some phi
  int fitting_phis = 0;  ///< how many phi samples keep it inside
  std::string reason;    ///< e.g. "does not fit in the regrasp area (height 0.06 > 0.05)"
};

/// Placements, grasps, the theta-phi map of every pair and the graph they make. Immutable
/// once built; shared between tasks through RegraspCache.
class RegraspGraph {
 public:
  struct PlacementEdge {
    int from = -1, to = -1;  ///< placements
    int grasp = -1;          ///< a grasp valid on both (the first)
  };
  struct GraspEdge {
    int from = -1, to = -1;  ///< grasps
    int placement = -1;      ///< a placement where both are valid at one phi (the first)
    int phi = -1;            ///< that phi sample
  };
  struct Stats {
    int64_t cells = 0;  ///< (theta, phi) samples considered
    int64_t ik_calls = 0;
    int64_t collision_checks = 0;
    int64_t valid_cells = 0;
    double build_ms = 0.0;
  };

  const std::string& part() const { return part_; }
  const std::vector<Placement>& placements() const { return placements_; }
  const std::vector<PlacementUse>& placementUse() const { return use_; }
  /// Some placement fits in the regrasp area (else no regrasp can be made, however dense).
  bool anyPlacementFits() const;
  /// The part's grasps with a non-empty grasping range on the free part (the range holds the
  /// theta at which the gripper misses the part itself).
  const std::vector<Grasp>& grasps() const { return grasps_; }
  const ThetaPhiMap& map(int placement, int grasp) const;
  int thetaCount() const { return n_theta_; }
  int phiCount() const { return n_phi_; }
  double resolution() const { return resolution_; }
  const RegraspOptions& options() const { return options_; }
  /// Vertices of the part's convex hull (part frame).
  const std::vector<Eigen::Vector3d>& hullVertices() const { return hull_vertices_; }
  double thetaAt(int k) const;  ///< theta of sample k, in [-pi, pi)
  double phiAt(int k) const;    ///< phi of sample k, in [0, 2 pi)
  /// The point of the table top where every placement puts the part's com_foot.
  const Eigen::Vector3d& spot() const { return spot_; }
  /// World pose of the part on placement i at phi sample k.
  Pose partPose(int placement, int phi) const;
  /// Vertices of the graph: pairs (placement, grasp) with a non-empty map.
  std::vector<std::pair<int, int>> vertices() const;
  std::vector<PlacementEdge> placementEdges() const;
  std::vector<GraspEdge> graspEdges() const;
  const Stats& stats() const { return stats_; }
  /// The fingerprint of what the graph was built from (see regraspFingerprint).
  const std::string& fingerprint() const { return fingerprint_; }

 private:
  friend std::shared_ptr<const RegraspGraph> buildRegraspGraph(const Scene&, const std::string&,
                                                               const CollisionWorld&,
                                                               const IkSolver&,
                                                               const RegraspOptions&);
  std::string part_;
  std::vector<Placement> placements_;
  std::vector<PlacementUse> use_;
  std::vector<Grasp> grasps_;
  std::vector<ThetaPhiMap> maps_;  // placement-major
  int n_theta_ = 0;
  int n_phi_ = 0;
  double resolution_ = 0.0;
  RegraspOptions options_;
  std::vector<Eigen::Vector3d> hull_vertices_;
  Eigen::Vector3d spot_ = Eigen::Vector3d::Zero();
  Stats stats_;
  std::string fingerprint_;
};
using RegraspGraphPtr = std::shared_ptr<const RegraspGraph>;

/// Builds the graph of `part` (a body of role part) for the world's arm and gripper, with the
/// part put down at the centre of the scene's regrasp area, on its floor. Throws InputError for
/// an unknown part, a part whose mesh is not closed or inconsistent, an empty regrasp area
/// (field "regrasp_area"), a resolution that is not positive or does not divide 2 pi (field
/// "resolution"), a lift that is negative or not finite.
RegraspGraphPtr buildRegraspGraph(const Scene& scene, const std::string& part,
                                  const CollisionWorld& world, const IkSolver& ik,
                                  const RegraspOptions& options = {});

/// What a graph depends on, as a digest: the part's geometry, the gripper, the robot (its
/// file, base, tool and joint limits), the regrasp area, every other modelled body (shape and
/// pose) and the options. Equal fingerprints: the graph can be reused.
std::string regraspFingerprint(const Scene& scene, const std::string& part,
                               const CollisionWorld& world, const RegraspOptions& options);

/// Graphs kept per fingerprint and reused across tasks; a change of the part, the gripper or
/// the workcell gives a new fingerprint and a new build. Thread-safe.
class RegraspCache {
 public:
  RegraspGraphPtr get(const Scene& scene, const std::string& part, const CollisionWorld& world,
                      const IkSolver& ik, const RegraspOptions& options = {});
  int builds() const;  ///< graphs built so far (not reused)
  int size() const;
  void clear();

 private:
  mutable std::mutex mutex_;
  std::map<std::string, RegraspGraphPtr> graphs_;
  int builds_ = 0;
};

/// A grasp with its rotation and the arm configuration that holds it.
struct GraspChoice {
  int grasp = -1;  ///< index into RegraspGraph::grasps()
  double theta = 0.0;
  IkJoints q = IkJoints::Zero();
};

/// One put-down and pick-up in the regrasp area.
struct RegraspStep {
  int placement = -1;
  double phi = 0.0;
  Pose part_world = Pose::Identity();  ///< where the part rests (on the table, no lift)
  GraspChoice put_down;                ///< the grasp it is put down with
  GraspChoice pick_up;                 ///< the grasp it is picked up with
};

struct RegraspQuery {
  /// The part resting at this world pose (e.g. where it was located) ...
  std::optional<Pose> start_pose;
  /// ... or held by a grasp of the graph (index and theta) at the start.
  std::optional<std::pair<int, double>> in_hand;
  /// Where the part must go (the relations' solution): a final grasp must hold it there
  /// with a collision-free arm.
  Pose goal_pose = Pose::Identity();
  /// Grasps not to start with (e.g. their approach failed among the clutter).
  std::vector<int> excluded_start_grasps;
  /// What failed when a sequence was carried out, left out of the next search: hand states
  /// (grasp, theta) to start or to end with, and put-downs or pick-ups of a hand state at a
  /// placement and phi. Thetas and phis match the graph's nearest samples.
  struct Hand {
    int grasp = -1;
    double theta = 0.0;
  };
  struct Rest {
    int placement = -1;
    double phi = 0.0;
    Hand hand;
  };
  std::vector<Hand> excluded_start_hands;
  std::vector<Hand> excluded_goal_hands;
  std::vector<Rest> excluded_rests;
  /// The hand states at the start and at the goal already computed (regraspChoicesAt with the
  /// same poses and clearance), to search again without sampling them; null: computed here.
  const std::vector<GraspChoice>* start_choices = nullptr;
  const std::vector<GraspChoice>* goal_choices = nullptr;
  /// Resting at start_pose, the gripper must stay this far above the part's lowest point (m),
  /// as the grasp planner keeps it.
  double start_clearance = kFingertipClearance;
  /// Checked before the start and final grasps and before the search: a stopped query
  /// reports Timeout or Cancelled and no plan.
  StopCondition stop;
};

struct RegraspPlan {
  enum class Status {
    Direct,      ///< a grasp that picks the part up also permits the assembly: no regrasp
    Found,       ///< steps holds the regrasps
    Impossible,  ///< see stage.reason
  };
  Status status = Status::Impossible;
  std::vector<RegraspStep> steps;  ///< one per regrasp
  GraspChoice start;               ///< the grasp the part is picked up (or held) with
  GraspChoice goal;                ///< the grasp that assembles it, at the goal pose
  /// Sum of joint-space distances (rad) between consecutive arm configurations: start pick-up,
  /// each put-down and pick-up, the configuration at the goal.
  double joint_motion = 0.0;
  /// Grasps that pick the part up where it starts (or the one in hand), and those that hold it
  /// at the goal with a collision-free arm (they permit the assembly).
  std::vector<int> start_grasps;
  std::vector<int> final_grasps;
  /// Ok for Direct and Found; NoSolution for Impossible, with why; Timeout or Cancelled. The
  /// timing's phases are "grasps" (the start and final grasps) and "search".
  StageReport stage;
};
const char* toString(RegraspPlan::Status status);

/// The grasp of the graph (index and theta) that puts the gripper frame G at `gripper_in_part`
/// (the part's frame), within 2 mm and 2 degrees; nothing when none does.
std::optional<std::pair<int, double>> matchGrasp(const RegraspGraph& graph,
                                                 const GripperSpec& gripper,
                                                 const Pose& gripper_in_part);

/// Every (grasp, theta sample) at which the arm holds the part at `part_world` with nothing
/// in collision, with the configuration; `resting_clearance`: the part rests there and the
/// gripper stays that far above its lowest point.
std::vector<GraspChoice> regraspChoicesAt(const RegraspGraph& graph, const CollisionWorld& world,
                                          const IkSolver& ik, const Pose& part_world,
                                          std::optional<double> resting_clearance);

/// Plans the regrasps of the graph's part: start and final grasps, then the search for the
/// fewest regrasps (breadth first over the grasps, two joined when some placement holds both
/// at one phi) and then the least arm motion (a layered search over placement and phi, each
/// map row standing for its representative theta, see ThetaPhiMap::best_theta). The world must be
/// the one the graph was built with (same scene). Throws InputError when the query has neither or
/// both starts, a non-finite pose, or an in-hand grasp that is not in the graph.
RegraspPlan planRegrasp(const RegraspGraph& graph, const CollisionWorld& world, const IkSolver& ik,
                        const RegraspQuery& query);

}  // namespace handey
