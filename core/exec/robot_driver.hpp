#pragma once
// The hardware primitives of the paper behind one interface (MOVE-JOINT TO q1..q6, gripper
// open and close, acquire a depth map), so that a plan executes the same way on a simulated
// robot and on a real one.

#include <Eigen/Core>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/perception/depth_map.hpp"

namespace handey {

/// A primitive the robot could not carry out (a path that does not start where the arm is,
/// a joint outside its limits, an opening out of range, a hardware fault). Execution stops
/// and reports it.
class DriverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What one period of velocity servoing (RobotDriver::servo) did.
struct ServoStep {
  Eigen::VectorXd velocity;  ///< joint speeds after the step (rad/s)
  /// Why the arm does not follow the command: "" when it does; otherwise one sentence (a
  /// speed clamped to its limit, braking before a joint limit or before contact).
  std::string limited;
  bool contact_stop = false;  ///< braking (or held) because of contact ahead
};

class RobotDriver {
 public:
  virtual ~RobotDriver() = default;
  /// Names the robot in reports ("simulated puma560").
  virtual std::string name() const = 0;
  /// Follows the joint path, waypoint k reached at times[k] seconds after the start (the
  /// straight joint-space segments between them, as the plan was checked). Throws DriverError.
  virtual void moveJoints(const std::vector<Eigen::VectorXd>& path,
                          const std::vector<double>& times) = 0;
  /// Opens or closes the parallel-jaw gripper to `opening` (m). Throws DriverError.
  virtual void setGripper(double opening) = 0;
  /// One depth map from the range finder. Throws DriverError.
  virtual DepthMap acquireDepth() = 0;
  virtual Eigen::VectorXd currentJoints() const = 0;
  virtual double currentOpening() const = 0;
  /// Whether the gripper holds something now, where the robot can tell (a gripper that closed
  /// on an object and stopped short); nothing where it cannot.
  virtual std::optional<bool> holding() const { return std::nullopt; }
  /// False once the driver lost track of the robot (a link dropped mid-motion): where the arm
  /// is and what it holds are unknown until the driver reconnects, and nothing is executed.
  virtual bool stateKnown() const { return true; }
  /// One period `dt` (s) of velocity servoing (jogging) toward the joint speeds `target`
  /// (zero: stop), within the robot's own limits; the arm moves. Throws DriverError for a
  /// robot that cannot be servoed (the default) or a bad target.
  virtual ServoStep servo(const Eigen::VectorXd& target, double dt) {
    (void)target;
    (void)dt;
    throw DriverError("servo: this robot cannot be jogged");
  }
  /// The servo's joint speeds now (empty where the robot cannot be servoed).
  virtual Eigen::VectorXd servoVelocity() const { return {}; }
};

}  // namespace handey
