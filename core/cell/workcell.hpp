#pragma once
// The workcell model, built once per scene load and shared read-only by every stage, beside a
// plain value for the cell's state. The model (Workcell) holds the scene as read, the arm and
// its IK, the gripper, the collision worlds (geometry, pair tables, lever arms) and, built on
// first use, each part's localizer and stable placements. The state (CellState) holds what
// changes while the cell works: joints, opening, held part, the bodies that moved and what
// the range finder saw. A stage takes both; for collision queries it takes a copy of the
// model's world (two reference counts) and moves the state's bodies in that copy, so any
// number of threads plan and check against one model.

#include <Eigen/Core>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/collision/collision_world.hpp"
#include "core/common/pose.hpp"
#include "core/geometry/placements.hpp"
#include "core/perception/localizer.hpp"
#include "core/robot/arm_model.hpp"
#include "core/robot/gripper.hpp"
#include "core/robot/ik.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// How far the gross-motion world grows the boxes and parts (m): gross motions go there first,
/// so that a part held a little off where it is believed still passes the table and walls.
constexpr double kGrossMargin = 0.003;

/// What changes while the cell works; the model stays as it was built.
struct CellState {
  Eigen::VectorXd q;      ///< the arm's joints (empty: the scene's state or home)
  double opening = -1.0;  ///< the gripper's opening (m); negative: fully open
  std::optional<HeldPart> held;
  /// Modelled bodies not where the scene put them (parts located, placed, put down).
  std::map<std::string, Pose> moved;
  /// What the range finder saw since the scene was read (nothing: the scene's own `sensed`).
  std::optional<SensedOccupancy> sensed;
};

class Workcell;
using WorkcellPtr = std::shared_ptr<const Workcell>;

class Workcell {
 public:
  /// Builds the model of a scene: loads the arm (URDF and meshes) and the gripper, builds the
  /// collision world. Throws InputError naming the file and field (no robot, a body without
  /// geometry, a mesh that does not load).
  static WorkcellPtr build(const Scene& scene);

  Workcell(const Workcell&) = delete;
  Workcell& operator=(const Workcell&) = delete;
  ~Workcell();

  const Scene& scene() const { return scene_; }
  const ArmModel& arm() const { return *arm_; }
  const ArmModelPtr& armPtr() const { return arm_; }
  const IkSolverPtr& ik() const { return ik_; }
  const Gripper& gripper() const { return gripper_; }
  /// The modelled bodies where the scene puts them, the scene's sensed occupancy.
  const CollisionWorld& collision() const { return collision_; }
  /// The same world with boxes and parts grown by kGrossMargin (built on first use).
  const CollisionWorld& padded() const;
  /// The world with the scene's clutter as obstacles too: what the real arm would hit, for the
  /// simulated robot and the jog's contact stop (built on first use).
  const CollisionWorld& solid() const;

  /// The localizer of a part of the scene (built on first use, shared). Throws InputError for
  /// a name that is no part with geometry.
  const Localizer& localizer(const std::string& part) const;
  /// The part's stable placements on the table (computePlacements's order; built on first use).
  const std::vector<Placement>& placements(const std::string& part) const;

  /// The state the scene describes: its joints (state.q or home), opening, held part.
  CellState initialState() const;
  /// A copy of `world` (one of this model's) with the state's bodies moved and its sensed
  /// occupancy, ready for queries on this thread.
  CollisionWorld in(const CellState& state, const CollisionWorld& world) const;
  /// collision() in the state.
  CollisionWorld collisionIn(const CellState& state) const { return in(state, collision_); }
  /// The scene as the state leaves it (bodies moved, sensed occupancy, joints, opening).
  Scene sceneIn(const CellState& state) const;
  /// True when `world` is a state of this model: the same robot (URDF, packages, base,
  /// tool link, SRDF), gripper and bodies (names, roles, geometry), whatever their poses, the
  /// joints or what was sensed.
  bool fits(const Scene& world) const;
  /// `hint` when the scene fits it, otherwise a model built from the scene.
  static WorkcellPtr forScene(const Scene& world, const WorkcellPtr& hint);

  /// The state that takes the model's scene to `world` (a scene of the same bodies): every
  /// body whose pose differs, the sensed occupancy when it differs, its joints and opening.
  /// Throws InputError when `world` has a body the model does not.
  CellState stateOf(const Scene& world) const;

 private:
  explicit Workcell(const Scene& scene);
  struct Lazy;  // what is built on first use, once, under a lock
  Scene scene_;
  ArmModelPtr arm_;
  IkSolverPtr ik_;
  Gripper gripper_;
  CollisionWorld collision_;
  std::unique_ptr<Lazy> lazy_;
};

}  // namespace handey
