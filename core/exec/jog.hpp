#pragma once
// Teleoperation by jogging: the operator moves the arm one control step at a
// time, one joint or the tool in Cartesian directions, while the Jogger keeps the operator's
// model of the cell (arm, gripper, held part following the tool, parts released where they are).
// Near a singularity or a joint limit the motion slows down and says why instead of stopping
// dead (damped least squares); a step that would come closer than a stop distance to a modelled
// body is shortened to its last safe fraction.

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/cell/workcell.hpp"
#include "core/common/pose.hpp"
#include "core/world/scene.hpp"

namespace handey {

struct JogOptions {
  /// No step ends, or passes, closer than this to a modelled body (m). A step that starts
  /// closer (a part just released between the fingers) may only move away.
  double stop_distance = 0.005;
  /// Clearance beyond this is not computed exactly and reported as this value (m).
  double clearance_limit = 0.05;
  /// Below this smallest singular value of the tool point's Jacobian the damping grows from 0
  /// to max_damping (Nakamura and Hanafusa; Chiaverini) and the commanded speed is scaled by
  /// sigma_min / singularity_threshold (never below min_speed_scale).
  double singularity_threshold = 0.04;
  double max_damping = 0.04;
  double min_speed_scale = 0.2;
  /// Within this of a joint limit (rad), motion toward it is slowed in proportion.
  double joint_limit_margin = 0.0873;
  /// Bodies the operator means to come close to (e.g. the part about to be grasped): the stop
  /// distance does not apply to them, contact still does.
  std::vector<std::string> approach_bodies;
  /// The workcell model the jogged scene is a state of (the window's): its arm and collision
  /// world are used instead of building them; null or one the scene does not fit: built.
  WorkcellPtr model;
};

enum class JogFrame { Tool, World };
/// "tool" or "world"; std::nullopt for anything else.
std::optional<JogFrame> jogFrameFromString(const std::string& text);

/// A Cartesian jog command of the tool point (the gripper's grip point): translation (m/s)
/// and rotation about that point (rad/s), expressed in the tool frame or the world frame.
struct JogTwist {
  Eigen::Vector3d linear = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular = Eigen::Vector3d::Zero();
  JogFrame frame = JogFrame::Tool;
};

struct JogResult {
  enum class Status {
    Moved,    ///< the step as commanded
    Slowed,   ///< slower than commanded (singularity, joint limit, velocity limit): see reason
    Stopped,  ///< cut short (joint limit, contact ahead) or not taken
  };
  Status status = Status::Moved;
  Eigen::VectorXd q;         ///< the arm after the step
  double speed_scale = 1.0;  ///< share of the commanded speed carried out (0..1)
  double fraction = 1.0;     ///< share of the (scaled) step taken before a stop
  std::string reason;        ///< in words; "" when moved as commanded
  /// Distance to the nearest modelled body after the step (m, capped at clearance_limit), and
  /// the pair (moving object, body) attaining it ("" when nothing is within the cap).
  double clearance = 0.0;
  std::pair<std::string, std::string> nearest;
  Pose tool_pose = Pose::Identity();   ///< tool link in the world after the step
  Pose tool_point = Pose::Identity();  ///< the jogged tool point (grip point) in the world
  // --- Cartesian jogs ---
  /// World-frame twists [v; w] of the tool point: commanded, and achieved (from the joint
  /// motion actually taken, divided by dt).
  Eigen::Matrix<double, 6, 1> commanded = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> achieved = Eigen::Matrix<double, 6, 1>::Zero();
  /// |achieved - speed_scale * commanded| / |speed_scale * commanded| (linear and angular
  /// parts weighted alike): how far the tool strays from the commanded motion.
  double deviation = 0.0;
  double sigma_min = 0.0;           ///< smallest singular value of the tool point's Jacobian
  double damping = 0.0;             ///< the lambda used
  std::optional<std::string> held;  ///< the part in the gripper after the step
};
/// "moved", "slowed", "stopped".
const char* toString(JogResult::Status status);

class Jogger {
 public:
  /// Jogs in `scene` (the operator's model; a copy is kept): the arm starts at its state
  /// (state.q, else home), the gripper at state.gripper_opening, the scene's held part held.
  /// Throws InputError for a scene whose robot cannot be loaded, a state outside the joint
  /// limits, or bad options (NaN, negative distances).
  explicit Jogger(const Scene& scene, const JogOptions& options = {});
  ~Jogger();
  Jogger(const Jogger&) = delete;
  Jogger& operator=(const Jogger&) = delete;

  /// Turns joint `joint` (0-based) at `speed` times its velocity limit (-1..1, the sign is the
  /// direction) for dt seconds, stopping at the joint limit. Throws InputError for an unknown
  /// joint, a speed outside [-1, 1] or NaN, a dt that is not positive and finite.
  JogResult jogJoint(int joint, double speed, double dt);
  /// Same, the joint by URDF name or "joint N" (1-based).
  JogResult jogJoint(const std::string& joint, double speed, double dt);
  /// Moves the tool point by damped least squares for dt seconds. Throws InputError for NaN
  /// in the twist or a dt that is not positive and finite.
  JogResult jogCartesian(const JogTwist& twist, double dt);

  /// Opens the gripper fully: a held part is released where it is.
  JogResult openGripper();
  /// Closes the gripper until the fingers meet a part between them (it is then gripped and
  /// follows the tool) or, with nothing between them, fully.
  JogResult closeGripper();
  /// Sets the opening (m); closing onto a part grips it, opening releases it. Throws
  /// InputError for an opening outside the gripper's range or NaN.
  JogResult setGripper(double opening);

  /// Puts the model's arm at `q` (where a connected controller reports it), the held part
  /// following the tool. Throws InputError for a q of the wrong size, not finite or outside
  /// the joint limits.
  void moveModelTo(const Eigen::VectorXd& q);
  Eigen::VectorXd q() const;
  double opening() const;
  /// The model as the jogs left it (arm state, tool pose, held part, part poses).
  const Scene& world() const;
  const JogOptions& options() const { return options_; }
  /// The state as a result (status moved, clearance computed), e.g. before the first jog.
  JogResult current() const;

 private:
  struct Impl;
  JogResult take(const Eigen::VectorXd& dq, double scale, std::string reason, double dt,
                 const Eigen::Matrix<double, 6, 1>* commanded);
  std::unique_ptr<Impl> impl_;
  JogOptions options_;
};

}  // namespace handey
