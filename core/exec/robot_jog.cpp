#include "core/exec/robot_jog.hpp"

#include "core/common/error.hpp"
#include "core/exec/network_robot.hpp"

namespace handey {

RobotJogStream::RobotJogStream(const Scene& scene, NetworkRobot& robot, const JogOptions& options)
    : robot_(robot), jogger_(scene, options) {
  robot_.refreshState();
  jogger_.moveModelTo(robot_.currentJoints());
}

RobotJogStream::~RobotJogStream() = default;

RobotJogTick RobotJogStream::jogJoint(const std::string& joint, double speed, double dt) {
  jogger_.moveModelTo(robot_.currentJoints());
  return send(jogger_.jogJoint(joint, speed, dt), dt);
}

RobotJogTick RobotJogStream::jogCartesian(const JogTwist& twist, double dt) {
  jogger_.moveModelTo(robot_.currentJoints());
  return send(jogger_.jogCartesian(twist, dt), dt);
}

RobotJogTick RobotJogStream::send(JogResult look, double dt) {
  RobotJogTick tick;
  const Eigen::VectorXd from = robot_.currentJoints();
  // The look-ahead's step as speeds over the period; a stopped step sends none.
  tick.sent_qdot = (look.q - from) / dt;
  if (look.status == JogResult::Status::Stopped && look.fraction <= 0.0) {
    tick.sent_qdot.setZero();
  }
  robot_.servoJoints(tick.sent_qdot);
  tick.look_ahead = std::move(look);
  tick.reported_q = robot_.currentJoints();
  tick.reported_qdot = robot_.reportedVelocity();
  tick.controller_note = robot_.servoNote();
  return tick;
}

void RobotJogStream::stop() { robot_.stopServo(); }

}  // namespace handey
