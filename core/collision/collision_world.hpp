#pragma once
// The planner's collision world (FCL behind a pimpl): the arm's links, the gripper at its
// opening and the held part against every modelled body of the scene and the boxes of what
// the range finder saw of the rest (Scene::sensed; clutter bodies themselves are invisible to
// it), plus self-collision, clearance on request and joint-space segment checks with a
// resolution stated as a Cartesian displacement bound. Queries are const and thread-safe.

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/common/pose.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/gripper.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// A part carried by the gripper. Its geometry is the scene body's; the body itself is left
/// out of the environment while held (it moves with the gripper). It is checked against the
/// links, the force sensor and the cross-piece, not against the fingers that hold it.
struct HeldPart {
  std::string name;                 ///< a body of role "part" in the scene
  Pose in_tool = Pose::Identity();  ///< the part's frame in the tool link frame
};

struct CollisionQuery {
  bool self = true;             ///< links, gripper and held part against each other
  bool environment = true;      ///< against the modelled bodies of the scene
  bool want_clearance = false;  ///< compute the minimum distance (slower; meshes are costly)
  bool all_pairs = false;       ///< every colliding pair instead of stopping at the first
  /// Distances beyond this are not computed exactly: a clearance above it is reported as
  /// this value (planners only care about "close").
  double clearance_limit = std::numeric_limits<double>::infinity();
  /// Scene bodies left out of this query (e.g. the part about to be grasped).
  std::vector<std::string> ignore_bodies;
};

/// Names in pairs: arm link names (ArmModel::links()), "gripper/finger_left" etc. (see
/// Gripper::kBoxNames), the held part's name, scene body names. The moving object comes first.
struct CollisionReport {
  bool collision = false;
  /// The colliding pairs: the first found, or all of them with all_pairs.
  std::vector<std::pair<std::string, std::string>> pairs;
  /// With want_clearance: smallest distance over the checked pairs, 0 when colliding,
  /// clearance_limit when nothing is closer; otherwise infinity.
  double clearance = std::numeric_limits<double>::infinity();
  /// The pair attaining the clearance (a colliding pair when colliding); empty names when
  /// clearance was not asked for or nothing is within clearance_limit.
  std::pair<std::string, std::string> closest_pair;
};

/// A moving object inside a box of the sensed occupancy.
struct SensedContact {
  std::string object;  ///< link, gripper box or held part
  int box = -1;        ///< index in SensedOccupancy::boxes
  double depth = 0.0;  ///< how far its deepest vertex lies inside the box (m)
};

struct SegmentQuery {
  /// Bound on the Cartesian displacement (metres) of any point of the arm, gripper and held
  /// part between two consecutive checked configurations.
  double resolution = 0.005;
  bool check_endpoints = true;  ///< false when the caller already knows both ends are free
  /// false: stop at the first collision found in bisection order (fastest). true: report the
  /// colliding configuration closest to q_a among the checked ones.
  bool earliest = false;
  bool self = true;
  bool environment = true;
  std::vector<std::string> ignore_bodies;
};

struct SegmentReport {
  bool collision = false;
  double t = -1.0;                ///< q = q_a + t (q_b - q_a) of the colliding configuration
  Eigen::VectorXd q;              ///< the colliding configuration (empty when free)
  CollisionReport report;         ///< its collision report (first pair)
  int steps = 0;                  ///< number of intervals the segment was cut into
  int checked = 0;                ///< configurations actually checked
  double displacement_bound = 0;  ///< bound on any point's travel over the whole segment (m)
};

struct CollisionWorldOptions {
  /// Replace non-convex link meshes by their convex hulls: faster, conservative (may report
  /// collisions the exact meshes do not have). Off by default.
  bool link_convex_hulls = false;
  /// Test the convex hulls of two shapes, then of the pieces of detailed meshes, before their
  /// exact triangles (a pair whose hulls are apart is free; each hull encloses its mesh): the
  /// same answers, much faster for detailed meshes. false only to compare or measure.
  bool hull_pretest = true;
  /// Joint samples used at construction to find pairs that touch whatever the one joint
  /// between them does (a base on its pedestal, a force sensor in its flange).
  int always_touching_samples = 36;
  /// false: the scene's parallel-jaw gripper is left out (an arm whose URDF carries its own
  /// hand, e.g. the MotionBenchMaker UR5 with its Robotiq gripper merged into the last link).
  bool with_gripper = true;
  /// Extra pairs never checked (either order): two URDF link names (any link merged into one
  /// of ours counts as that link), or a link and a scene body, as a MoveIt allowed-collision
  /// matrix states them. Names that are neither are ignored.
  std::vector<std::pair<std::string, std::string>> disabled_pairs;
  /// Every box-shaped body of the scene grown by this much on each side (m): a world that keeps
  /// motions that far from the table, walls and boxes (gross motions carrying a part that may be
  /// held a little off where it is believed). 0: the bodies as they are.
  double box_margin = 0.0;
  /// A part lying in the world (not held) also as its bounding box (in its own frame) grown by
  /// this much on each side (m): gross motions that keep that far from a part put down, which
  /// may lie a little off where it is believed. The held part keeps its exact shape. 0: none.
  double part_margin = 0.0;
};

class CollisionPieces;
class CollisionModelView;

class CollisionWorld {
 public:
  /// Builds the FCL geometry of the links, the gripper, every part (as a possible held part)
  /// and every modelled body. Throws InputError when a scene body has no geometry.
  CollisionWorld(ArmModelPtr arm, Gripper gripper, const Scene& scene,
                 const CollisionWorldOptions& options = {});
  /// A world of `scene` for the arm and gripper of `like`, whose link shapes it shares (they
  /// are most of a world's construction) when the options build them the same way.
  CollisionWorld(const CollisionWorld& like, const Scene& scene,
                 const CollisionWorldOptions& options = {});
  ~CollisionWorld();
  /// A copy shares the model (geometry, pair tables, lever arms: immutable once built) and
  /// starts from the original's state; what either then moves or re-senses, the other does not
  /// see. Copying costs two reference counts, so each planner, validator or thread takes its
  /// own copy instead of building a world.
  CollisionWorld(const CollisionWorld&);
  CollisionWorld& operator=(const CollisionWorld&);
  CollisionWorld(CollisionWorld&&) noexcept;
  CollisionWorld& operator=(CollisionWorld&&) noexcept;

  const ArmModel& arm() const;
  const ArmModelPtr& armPtr() const;
  const Gripper& gripper() const;

  /// One configuration. Throws InputError for a q of the wrong size or with NaN (field "q"),
  /// a NaN opening, an unknown held part or ignored body. The opening is clamped into the
  /// gripper's range (negative = fully open).
  CollisionReport check(const Eigen::VectorXd& q, double opening,
                        const std::optional<HeldPart>& held = std::nullopt,
                        const CollisionQuery& query = {}) const;

  /// The straight joint-space segment from q_a to q_b, sampled so that no point moves more
  /// than query.resolution between consecutive samples; samples are checked in bisection
  /// order (ends, middle, quarters, ...) so a collision is usually found early.
  SegmentReport checkSegment(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b, double opening,
                             const std::optional<HeldPart>& held = std::nullopt,
                             const SegmentQuery& query = {}) const;

  /// Per-joint lever arms r_i (metres per radian): an upper bound, over all configurations,
  /// of the distance from joint i's axis of any point moved by joint i (links beyond it,
  /// gripper at full opening, held part). A point moves at most sum_i r_i |dq_i|.
  Eigen::VectorXd leverArms(const std::optional<HeldPart>& held = std::nullopt) const;
  /// sum_i r_i |q_b,i - q_a,i|.
  double displacementBound(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b,
                           const std::optional<HeldPart>& held = std::nullopt) const;

  // ---- What an approximate arm is built from ---------------------------------------------
  // The 3+3 planner's (core/planning/proxy_arm.hpp) replaces the objects beyond a link by a
  // box enclosing their corners, and checks the self pairs among them apart.

  /// Names of the moving objects beyond links()[link]: the links after it that have geometry,
  /// the gripper boxes (when the world has a gripper), the held part.
  std::vector<std::string> distalObjects(int link,
                                         const std::optional<HeldPart>& held = std::nullopt) const;
  /// Appends to `out` the corners of the broad-phase boxes (each encloses its geometry) of
  /// every object distalObjects() names, the gripper at `opening`, at configuration q, in the
  /// frame of links()[link]. They depend only on the joints beyond that link.
  void distalCorners(const Eigen::VectorXd& q, int link, double opening,
                     const std::optional<HeldPart>& held, std::vector<Eigen::Vector3d>& out) const;
  /// checkSegment() restricted to the self pairs among links()[link] and the objects beyond it
  /// (their relative poses depend only on the joints beyond that link); no environment.
  SegmentReport checkDistalSelfSegment(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b,
                                       int link, double opening,
                                       const std::optional<HeldPart>& held = std::nullopt,
                                       const SegmentQuery& query = {}) const;

  /// Moves a modelled body (e.g. after a part was placed) in this handle's state only: copies
  /// of the world, on this thread or others, are not affected. Not safe while queries run on
  /// this same handle.
  void setBodyPose(const std::string& body, const Pose& pose_world);

  /// Replaces what the sensor saw (built from the scene's `sensed` at construction): its boxes
  /// collide with every moving object but the root link, under the name kSensedBodyName, which
  /// ignore_bodies may name; in this handle only, like setBodyPose. Throws InputError for a box
  /// that is not finite or whose max is not above its min.
  void setSensed(const SensedOccupancy& sensed);
  int sensedBoxCount() const;
  /// The moving object that reaches deepest into a sensed box at q (nothing when none touches
  /// one): how a plan through sensed clutter is reported.
  std::optional<SensedContact> sensedContact(const Eigen::VectorXd& q, double opening,
                                             const std::optional<HeldPart>& held = {}) const;

  /// Names of the modelled bodies in the world (obstacles and parts, no clutter, not the
  /// sensed occupancy).
  std::vector<std::string> bodyNames() const;
  /// True when `name` is one of bodyNames().
  bool hasBody(const std::string& name) const;
  /// Pairs of (moving object, other) never checked, with the reason, for display and tests:
  /// adjacent links, ArmModel::disabledPairs(), the gripper on its tool link, pairs found
  /// touching at every sampled angle of the one joint between them.
  struct DisabledPair {
    std::string a, b, reason;
  };
  const std::vector<DisabledPair>& disabledPairs() const;
  /// True when the pair (either order) is never checked.
  bool isDisabled(const std::string& a, const std::string& b) const;
  /// Warnings raised at construction (e.g. the base link intersects the pedestal).
  const std::vector<std::string>& warnings() const;

 private:
  // The collision module's public view of the model and its check of a caller's pieces
  // (collision_pieces.hpp) read the model and a handle's state.
  friend class CollisionPieces;
  friend class CollisionModelView;
  struct Impl;
  struct Bodies;
  std::shared_ptr<const Impl> impl_;      // the model, shared by every copy
  std::shared_ptr<const Bodies> bodies_;  // the state: null until something moves
};

/// Loads the scene's arm (loadSceneArm) and gripper and builds the scene's collision world.
CollisionWorld makeCollisionWorld(const Scene& scene, const CollisionWorldOptions& options = {});

}  // namespace handey
