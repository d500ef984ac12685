#pragma once
// The parallel-jaw gripper of the workcell (force sensor, cross-piece, two fingers) as boxes
// in its own frame G, mounted on the tool link. Immutable: the opening is state that every
// call takes as an argument, so one Gripper is shared by all planner threads.

#include <Eigen/Core>
#include <array>
#include <string>

#include "core/common/pose.hpp"
#include "core/world/scene.hpp"

namespace handey {

/// How far the finger tips stay above the surface a part rests on when they grasp it (the
/// grasp planner's and the regrasp planner's minimum alike).
constexpr double kFingertipClearance = 0.0015;
/// The least length (along the approach) of a finger pad on the faces it grips: a low part's
/// grasp may have its pad cut at the part's edge down to this.
constexpr double kMinPadContact = 0.008;
/// The least width (across the approach) of a finger pad on a face narrower than the finger.
constexpr double kMinPadWidth = 0.01;

/// One box of the gripper: full size, and the pose of its centre in the gripper frame G.
struct GripperBox {
  std::string name;  ///< "gripper/force_sensor", "gripper/cross_piece", "gripper/finger_left"...
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Pose pose = Pose::Identity();
};

class Gripper {
 public:
  /// Box names in the order boxes() returns them. The left finger is the one on +y of G.
  static constexpr int kForceSensor = 0;
  static constexpr int kCrossPiece = 1;
  static constexpr int kFingerLeft = 2;
  static constexpr int kFingerRight = 3;
  static const std::array<const char*, 4> kBoxNames;

  /// Validates the spec (finite mount pose, positive finite box sizes, 0 <= opening_min <=
  /// opening_max, 0 <= grip_depth <= finger length). Throws InputError naming the field
  /// ("gripper.finger[1]", "gripper.opening", ...) and the value.
  explicit Gripper(const GripperSpec& spec);

  const GripperSpec& spec() const { return spec_; }
  double openingMin() const { return spec_.opening_min; }
  double openingMax() const { return spec_.opening_max; }

  /// The opening moved into [opening_min, opening_max]; a negative opening means fully open
  /// (the scene file's convention for RobotState::gripper_opening). Throws InputError on NaN.
  double clampOpening(double opening) const;
  /// Throws InputError(field) unless the opening is finite and inside the range (within
  /// 1e-9 m); negative means fully open. Returns the opening to use.
  double validatedOpening(double opening, const std::string& field = "opening") const;

  /// The four boxes at the given opening (clamped into the range), in the gripper frame G.
  std::array<GripperBox, 4> boxes(double opening) const;
  /// Pose of box `index` (kForceSensor...) at the given opening (clamped), without names.
  Pose boxPose(int index, double opening) const;
  /// Full size of box `index`.
  const Eigen::Vector3d& boxSize(int index) const { return sizes_[static_cast<size_t>(index)]; }

  /// The grip point (on the z axis, grip_depth above the finger tips), axes parallel to G.
  Pose gripPoint() const;
  /// Pose of the gripper frame G in the tool link frame.
  const Pose& mountPose() const { return spec_.mount_pose; }
  /// The grip point in the tool link frame (mountPose() * gripPoint()).
  Pose gripPointInTool() const { return spec_.mount_pose * gripPoint(); }
  /// Distance from the flange (z = 0 of G) to the finger tips.
  double length() const;
  /// z of the finger tips in G (== length()).
  double fingerTipZ() const { return length(); }

 private:
  GripperSpec spec_;
  std::array<Eigen::Vector3d, 4> sizes_;
};

}  // namespace handey
