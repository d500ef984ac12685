#pragma once
// A simulated robot cell behind the RobotDriver interface: it keeps its own copy of the world
// (clutter included) up to date as the arm moves, grips a part when the fingers close on it
// and lets it go where it is when they open, and renders the range finder's depth maps of the
// world as it is now.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/cell/workcell.hpp"
#include "core/exec/robot_driver.hpp"
#include "core/perception/range_finder_sim.hpp"
#include "core/world/scene.hpp"

namespace handey {

class CollisionWorld;

/// The controller's limits on a velocity-servoed (jogged) arm.
struct ServoLimits {
  double max_acceleration = 4.0;  ///< rad/s^2, every joint (speeding up and braking)
  /// Joint speeds are at most this fraction of each joint's URDF velocity limit.
  double speed_fraction = 1.0;
  /// The arm is stopped before any link, the gripper or the held part comes nearer than this
  /// to a body of the world, clutter included (m); braking starts when the stopping point,
  /// at max_acceleration, would.
  double contact_margin = 0.005;
};

struct SimulatedRobotOptions {
  /// Depth maps: acquisition k (from 0) uses seed range.seed + k, so runs are reproducible.
  RangeSimOptions range;
  /// Joints must match between the end of one move and the start of the next (rad).
  double continuity_tolerance = 1e-6;
  /// The limits of velocity servoing (servo()).
  ServoLimits servo;
  /// The workcell model the simulated world is a state of (the window's, the executor's): its
  /// arm and collision worlds are used instead of building them; null or one the world does
  /// not fit: built.
  WorkcellPtr model;
};

class SimulatedRobot : public RobotDriver {
 public:
  /// Simulates `world` (a copy is kept): the arm starts at its state (state.q, else home),
  /// the gripper at state.gripper_opening, holding the part the scene holds. Throws InputError
  /// for a scene whose robot cannot be loaded or whose state is outside the joint limits.
  explicit SimulatedRobot(Scene world, const SimulatedRobotOptions& options = {});
  ~SimulatedRobot() override;
  SimulatedRobot(const SimulatedRobot&) = delete;
  SimulatedRobot& operator=(const SimulatedRobot&) = delete;

  std::string name() const override;
  /// Checks the path (sizes, finite, inside the joint limits, starting where the arm is, one
  /// non-decreasing time per waypoint) and puts the arm at its end, the held part with it.
  void moveJoints(const std::vector<Eigen::VectorXd>& path,
                  const std::vector<double>& times) override;
  /// Closing onto a part (both fingers in it 2 mm narrower than the opening) grips it;
  /// opening wider releases the held part where it is.
  void setGripper(double opening) override;
  DepthMap acquireDepth() override;
  Eigen::VectorXd currentJoints() const override { return q_; }
  double currentOpening() const override { return opening_; }
  std::optional<bool> holding() const override { return world_.held().has_value(); }

  /// One period `dt` (s) of velocity servoing toward `target` (rad/s per joint; zero: stop),
  /// within options.servo: the speeds follow within the acceleration limit, are clamped to
  /// the joints' velocity limits, brake to stop at the joint limits and before contact (the
  /// world as solid as it is, clutter included), and the arm (and the held part) moves.
  /// Throws DriverError for a target of the wrong size or not finite, or dt not in (0, 1] s.
  ServoStep servo(const Eigen::VectorXd& target, double dt) override;
  /// The joint speeds of the servo now (zero when it is not moving).
  Eigen::VectorXd servoVelocity() const override;

  /// The simulated world as it is now (tool pose, held part, every body's pose, state).
  const Scene& world() const { return world_; }
  /// Seconds of robot motion so far (sum of the moves' durations).
  double clock() const { return clock_; }
  int depthMapsAcquired() const { return depth_maps_; }

 private:
  Scene world_;
  SimulatedRobotOptions options_;
  WorkcellPtr model_;
  std::unique_ptr<CollisionWorld> collision_;  ///< finds what the fingers close on
  /// The world as solid as it is, clutter included (contact stops of the servo); taken from
  /// the model on the first servo step.
  std::unique_ptr<CollisionWorld> solid_;
  Eigen::VectorXd q_;
  Eigen::VectorXd qdot_;
  double opening_ = 0.0;
  double clock_ = 0.0;
  int depth_maps_ = 0;
};

}  // namespace handey
