#pragma once
// Jogging the connected robot: each control period the workstation's
// look-ahead (the Jogger, on the operator's model kept where the controller reports the arm)
// decides the step, slowing near singularities and limits and stopping before contact; the
// joint motion of that step over the period is streamed to the controller as servo speeds
// (robot_link.hpp, "servo"), whose own limits and deadman stay the last word. A step the
// look-ahead stops is never sent: a zero speed is.

#include <Eigen/Core>
#include <string>

#include "core/exec/jog.hpp"
#include "core/world/scene.hpp"

namespace handey {

class NetworkRobot;

/// One control period of a jog of the connected robot.
struct RobotJogTick {
  JogResult look_ahead;        ///< what the workstation's look-ahead decided
  Eigen::VectorXd sent_qdot;   ///< the servo speeds sent (zero when the look-ahead stopped)
  Eigen::VectorXd reported_q;  ///< the controller's joints in its reply
  Eigen::VectorXd reported_qdot;
  std::string controller_note;  ///< why the controller does not follow ("" when it does)
};

class RobotJogStream {
 public:
  /// Jogs `robot` (connected, holding the lease) with `scene` as the operator's model; the
  /// model's arm starts where the controller reports it. Throws InputError for a scene whose
  /// robot does not load, DriverError when the controller's state cannot be read.
  RobotJogStream(const Scene& scene, NetworkRobot& robot, const JogOptions& options = {});
  ~RobotJogStream();
  RobotJogStream(const RobotJogStream&) = delete;
  RobotJogStream& operator=(const RobotJogStream&) = delete;

  /// One period `dt` (s) of a joint jog (speed a share of the joint's velocity limit) or a
  /// Cartesian one, streamed. Throws InputError for bad arguments (as Jogger) and DriverError
  /// when the controller refuses or the link is lost.
  RobotJogTick jogJoint(const std::string& joint, double speed, double dt);
  RobotJogTick jogCartesian(const JogTwist& twist, double dt);
  /// The key released: the controller is told to stop now.
  void stop();
  /// The operator's model as the last reported state left it.
  const Jogger& model() const { return jogger_; }

 private:
  RobotJogTick send(JogResult look, double dt);

  NetworkRobot& robot_;
  Jogger jogger_;
};

}  // namespace handey
