#pragma once
// The approximate arm of the paper's 3+3 planner (section 4.5): the links up to some joint and
// boxes standing for what lies beyond them (the wrist links, the hand, the held part) over a
// range of motions. The planner's own approximation: this file decides where a box is checked
// (where the full model checks what it stands for), the collision module checks the shapes
// (CollisionPieces, core/collision/collision_pieces.hpp).

#include <Eigen/Core>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/collision/collision_pieces.hpp"
#include "core/collision/collision_world.hpp"
#include "core/common/pose.hpp"

namespace handey {

/// A box rigidly attached to a link: the paper's approximate arm keeps the links up to some
/// joint and replaces everything beyond by a box that encloses it over a range of motions.
struct ProxyBox {
  std::string name;                                ///< reported in collision pairs
  int link = 0;                                    ///< index in ArmModel::links()
  Pose pose = Pose::Identity();                    ///< box centre and axes in that link's frame
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< full size
  /// The moving objects the box stands for (names as CollisionWorld::distalObjects() gives
  /// them). The box is then checked against a body or a link exactly where the full model
  /// checks one of them, and a part among them leaves the environment as when held. Empty:
  /// every body, and every link except its own and the two adjacent to it.
  std::vector<std::string> stands_for;
};

/// The approximate arm (links 0..lastLink() and proxy boxes) prepared once for many checks:
/// shapes, pair tables and lever arms. Made by makeProxy and usable only with that world (and
/// its copies); immutable, so threads may share it.
class ProxyArm {
 public:
  ProxyArm(const ProxyArm&) = delete;
  ProxyArm& operator=(const ProxyArm&) = delete;
  int lastLink() const { return last_link_; }
  const std::vector<ProxyBox>& boxes() const { return boxes_; }
  /// Per joint (size dof): bound on the distance from the joint's axis of any point of the
  /// approximate arm that the joint moves; 0 for the joints beyond lastLink().
  const Eigen::VectorXd& leverArms() const { return pieces_->leverArms(); }
  /// Pairs checked, as (moving object, other) names, for display and tests.
  std::vector<std::pair<std::string, std::string>> selfPairs() const {
    return pieces_->selfPairs();
  }
  /// The links and boxes as the collision module checks them.
  const CollisionPieces& pieces() const { return *pieces_; }

 private:
  friend std::shared_ptr<const ProxyArm> makeProxy(const CollisionWorld& world, int last_link,
                                                   const std::vector<ProxyBox>& boxes);
  ProxyArm() = default;
  int last_link_ = 0;
  std::vector<ProxyBox> boxes_;
  CollisionPiecesPtr pieces_;
};
using ProxyArmPtr = std::shared_ptr<const ProxyArm>;

/// Prepares links 0..last_link of `world` plus the boxes. Environment pairs: those of the
/// links, and those of each box (see ProxyBox::stands_for). Self pairs: the full model's pairs
/// among links 0..last_link; a box against the links (and boxes on other links) as stands_for
/// says, never against its own link (they are rigidly joined: check those pairs with
/// CollisionWorld::checkDistalSelfSegment). Throws InputError for a link index out of range, a
/// box size that is not positive, a pose that is not finite, an unknown stands_for name.
ProxyArmPtr makeProxy(const CollisionWorld& world, int last_link,
                      const std::vector<ProxyBox>& boxes);
/// CollisionWorld::check for the approximate arm in `world`'s state; only the joints up to
/// last_link matter (q still has dof entries). Honours every CollisionQuery field. A proxy made
/// by a world of another model is a ContractViolation.
CollisionReport checkProxy(const CollisionWorld& world, const Eigen::VectorXd& q,
                           const ProxyArm& proxy, const CollisionQuery& query = {});
/// Same, preparing the proxy on each call (convenient, slower).
CollisionReport checkProxy(const CollisionWorld& world, const Eigen::VectorXd& q, int last_link,
                           const std::vector<ProxyBox>& boxes, const CollisionQuery& query = {});
/// CollisionWorld::checkSegment for the approximate arm: the resolution bounds the displacement
/// of any point of links 1..last_link and the boxes (ProxyArm::leverArms()) between samples.
SegmentReport checkProxySegment(const CollisionWorld& world, const Eigen::VectorXd& q_a,
                                const Eigen::VectorXd& q_b, const ProxyArm& proxy,
                                const SegmentQuery& query = {});

}  // namespace handey
