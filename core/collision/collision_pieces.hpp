#pragma once
// Pieces that follow the arm's links, checked in a collision world: links 0..last_link with
// their own shapes and boxes rigidly attached to them, under pair tables of the caller's
// choosing. What a planner builds an approximation of the arm on (the 3+3 planner's links 0-3
// and wrist box, core/planning/proxy_arm.hpp) without reaching into the world: the shapes, the
// bodies and a handle's state stay inside the collision module; the caller reads the model's
// names and pair tables (CollisionModelView) and hands back tables in the same indices.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/pose.hpp"

namespace handey {

/// A world's model as indices, names and the full model's pair tables, read only; valid while
/// the world it was made from lives. Moving objects: the links (index = index in
/// ArmModel::links()), then the four gripper boxes (Gripper::kBoxNames). Bodies: the modelled
/// bodies, then the sensed occupancy (kSensedBodyName); every table counts them so.
class CollisionModelView {
 public:
  explicit CollisionModelView(const CollisionWorld& world);
  int linkCount() const;
  int objectCount() const;
  const std::string& objectName(int object) const;
  /// False for a link without collision geometry, and for the gripper boxes of a world without
  /// gripper: such an object is in no pair.
  bool objectHasGeometry(int object) const;
  /// The parts a hand may hold (the bodies of role part).
  int partCount() const;
  const std::string& partName(int part) const;
  /// The body the part is while it lies in the world.
  int partBody(int part) const;
  int bodyCount() const;
  /// The object pairs the full model checks against each other, the moving one first.
  const std::vector<std::pair<int, int>>& selfPairs() const;
  /// The objects the full model checks a held part against.
  const std::vector<int>& heldPartners() const;
  /// Whether the full model checks the object against the body.
  bool environmentChecked(int object, int body) const;

 private:
  const CollisionWorld* world_;
};

/// A box rigidly attached to a link.
struct AttachedBox {
  std::string name;                                ///< reported in collision pairs
  int link = 0;                                    ///< index in ArmModel::links()
  Pose pose = Pose::Identity();                    ///< box centre and axes in that link's frame
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< full size
};

/// Links 0..last_link of a world and boxes attached to them, prepared once for many checks
/// (shapes, pair tables, lever arms) and usable only in a world of the model that made them
/// (that world and its copies); immutable, so threads may share them. Slot k <= last_link is
/// link k with its own shapes, slot last_link + 1 + b is boxes[b].
class CollisionPieces {
 public:
  /// Which pairs a check tests, in slots and in CollisionModelView's body indices.
  struct Tables {
    /// [slot * bodyCount + body]: the slot is checked against the body.
    std::vector<char> environment;
    /// Per body: left out of every check (a part the pieces stand for, as when held).
    std::vector<char> bodies_out;
    /// Slot pairs checked against each other, in this order; a report names the first first.
    std::vector<std::pair<int, int>> self_pairs;
  };
  /// The caller checks its input: a last_link or box link out of range, a box size that is not
  /// positive, a pose that is not finite or tables of the wrong size are a ContractViolation.
  static std::shared_ptr<const CollisionPieces> make(const CollisionWorld& world, int last_link,
                                                     const std::vector<AttachedBox>& boxes,
                                                     Tables tables);
  ~CollisionPieces();
  CollisionPieces(const CollisionPieces&) = delete;
  CollisionPieces& operator=(const CollisionPieces&) = delete;

  /// True when `world` is of the model that made the pieces (it or a copy of it).
  bool madeBy(const CollisionWorld& world) const;
  /// Per joint (size dof): bound on the distance from the joint's axis of any point of the
  /// pieces that the joint moves (a link's points as CollisionWorld::leverArms counts them,
  /// the boxes' corners); 0 for the joints beyond last_link.
  const Eigen::VectorXd& leverArms() const;
  /// Tables::self_pairs as names (link names, box names), for display and tests.
  std::vector<std::pair<std::string, std::string>> selfPairs() const;

  /// CollisionWorld::check for the pieces at q (dof entries; only the joints up to last_link
  /// matter) in `world`'s state (its moved bodies, its sensed occupancy): the environment (the
  /// boxes first), then the self pairs; every CollisionQuery field. Throws InputError for a q
  /// of the wrong size or with NaN, an unknown ignored body; ContractViolation unless
  /// madeBy(world).
  CollisionReport check(const CollisionWorld& world, const Eigen::VectorXd& q,
                        const CollisionQuery& query = {}) const;
  /// CollisionWorld::checkSegment for the pieces: the resolution bounds the displacement of any
  /// point of the pieces (leverArms()) between samples, each sample is check()ed.
  SegmentReport checkSegment(const CollisionWorld& world, const Eigen::VectorXd& q_a,
                             const Eigen::VectorXd& q_b, const SegmentQuery& query = {}) const;

 private:
  struct Impl;
  CollisionPieces();
  std::unique_ptr<Impl> impl_;
};
using CollisionPiecesPtr = std::shared_ptr<const CollisionPieces>;

}  // namespace handey
