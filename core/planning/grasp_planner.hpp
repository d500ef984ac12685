#pragma once
// The parallel-jaw grasp planner (paper section 4.6.1): two candidate grasps per locally convex
// edge of a part, each checked for an opposite parallel face with mutual visibility, a
// non-empty grasping range (rotations about the grasp axis free of collision) and reachability.

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/common/contract.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/polyhedron.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// A body the gripper must not touch while grasping (the table, other parts, back-projected
/// bodies of the assembly).
struct GraspObstacle {
  std::string name;
  PolyhedronPtr shape;
  Pose pose = Pose::Identity();  ///< in the world
  /// A body of the final assembly carried into the part's current frame (backProject): a
  /// grasp it blocks is rejected as "blocks the assembly".
  bool assembly = false;
};

struct GraspRequest {
  PolyhedronPtr part;                 ///< must be closed
  std::string part_name = "part";     ///< names the part in rejection details
  Pose part_pose = Pose::Identity();  ///< in the world
  GripperSpec gripper;
  /// Distance of the grasping point from its edge, along the face. Zero or negative: the
  /// default, 0.6 x gripper.grip_depth, which keeps the finger pad (grip_depth long, centred
  /// on the grasping point) clear of the edge by a tenth of the grip depth.
  double edge_offset = 0.0;
  double range_step = 2.0 * 3.14159265358979323846 / 180.0;  ///< sampling of the range (rad)
  /// Also one candidate per edge and face with the grasping point halfway across the face
  /// from the edge: the pad, far from the edges, fits at more rotations (the regrasp planner
  /// turns grasps about their axis).
  bool centred = false;
  /// Also, on an edge long enough, candidates with the grasping point moved along the edge
  /// toward either end, as far as the finger keeps a tenth of the grip depth from the end:
  /// a part put down on another side is held farther from the table (the regrasp planner).
  bool along_edge = false;
  std::vector<GraspObstacle> obstacles;
  /// The height (world z) of what the part rests on, when it rests: every rotation of a grasp
  /// keeps the gripper kFingertipClearance above it.
  std::optional<double> floor_z;
  /// Also, with floor_z or this, a shallower twin of every grasp whose finger tips would reach
  /// past the far side of its face (see Grasp::shallow): how a low part lying flat is held.
  bool shallow = false;
  /// Optional inverse-kinematics test of a pose of the gripper frame G in the world; empty:
  /// every pose counts as reachable.
  std::function<bool(const Pose& gripper_in_world)> reachable;
  /// Checked before each edge of the part: a stopped plan reports Timeout or Cancelled and the
  /// grasps of the edges done so far.
  StopCondition stop;
};

enum class GraspRejection {
  None,                ///< valid
  NoOppositeFace,      ///< no face of the part is parallel to this one and facing away from it
  NoMutualVisibility,  ///< the finger pad does not fit inside this face and an opposite one
  TooWide,             ///< the faces are farther apart than the gripper opens
  TooNarrow,           ///< the faces are closer than the gripper's smallest opening
  RangeEmpty,          ///< every rotation about the axis collides (detail: the body hit most)
  NoIk,                ///< no rotation of the grasping range is reachable
  BlocksAssembly,      ///< the range is emptied by a body of the final assembly (detail: which)
};

/// "no opposite face", "no mutual visibility", "too wide", "too narrow", "range empty",
/// "no IK", "blocks the assembly", "" for None.
const char* toString(GraspRejection reason);

/// An angular interval [lo, hi] of rotations about the grasp axis (rad). lo is in [-pi, pi);
/// an interval that wraps past pi has hi > pi. Both ends are free samples.
struct AngleInterval {
  double lo = 0.0;
  double hi = 0.0;
  bool contains(double theta) const;
};

/// One candidate grasp, in the part's frame.
struct Grasp {
  int edge = -1;
  int face = -1;         ///< the face the grasping point lies on
  bool centred = false;  ///< halfway across the face from the edge (GraspRequest::centred)
  /// How far the grasping point is moved along its edge from the edge's middle (m; see
  /// GraspRequest::along_edge), toward p1 when positive.
  double along_edge = 0.0;
  /// A low part's grasp: the point raised so that the finger tips stay kFingertipClearance
  /// short of the face's far side, its pad cut at the edge (at least kMinPadContact on it).
  bool shallow = false;
  /// Where the pad lies along the approach, from the grasping point (m): [pad_lo, pad_hi];
  /// and its width across it (the finger's, or less on a face narrower than the finger).
  double pad_lo = 0.0, pad_hi = 0.0;
  double pad_width = 0.0;
  int opposite_face = -1;                           ///< -1 when none was found
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< grasping point, on `face`
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();   ///< closing direction: minus face normal
  /// Unit, along the face, perpendicular to the edge, from the edge into the face: the
  /// direction the gripper moves in at theta = 0.
  Eigen::Vector3d approach = Eigen::Vector3d::Zero();
  double width = 0.0;                ///< distance between the face and the opposite face
  std::vector<AngleInterval> range;  ///< grasping range (rad about `axis`)
  /// The rotation chosen in the range: the most downward approach in the world that is
  /// reachable. Meaningful when valid.
  double theta = 0.0;
  /// World z component of the approach at `theta`: -1 is straight down (the best).
  double approach_z = 0.0;
  bool valid = false;
  GraspRejection reason = GraspRejection::None;
  std::string detail;  ///< e.g. the body that empties the range, the widths compared

  /// Pose of the gripper frame G (z = approach rotated by theta about `axis`, y = `axis`) in
  /// the part's frame, with the gripper's grip point midway between the two faces under
  /// `point`.
  Pose gripperPose(double theta_about_axis, const GripperSpec& gripper) const;
  /// Total angle of the range (rad).
  double rangeSize() const;
};

struct GraspReport {
  /// All candidates: the valid ones first, those with the full finger pad before those with a
  /// narrower or shallower one, each sorted by approach_z (most downward first), then the
  /// rejected ones in edge order.
  std::vector<Grasp> grasps;
  int valid_count = 0;
  /// Ok with at least one valid grasp, NoSolution without; Timeout or Cancelled. Every rejected
  /// candidate is in rejections too ("grasp", "edge E face F", its reason and detail).
  StageReport stage;
};

/// Plans every candidate grasp of the request. Throws InputError for a part that is missing
/// or not closed, a bad gripper spec (e.g. opening_max <= 0), a non-finite pose, an obstacle
/// without a shape, or a non-positive or non-finite range_step.
GraspReport planGrasps(const GraspRequest& request);

/// How many grasps the interpreter tries, best first, before it plans a regrasp.
constexpr int kGraspTries = 5;

/// The grasps to try in order for backtracking: the first `limit` valid ones of the report.
std::vector<Grasp> graspsToTry(const GraspReport& report, int limit = kGraspTries);

}  // namespace handey
