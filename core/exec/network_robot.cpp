#include "core/exec/network_robot.hpp"

#include <cmath>

#include "core/common/error.hpp"
#include "core/exec/robot_link.hpp"
#include "core/exec/tcp_line.hpp"

namespace handey {

NetworkRobot::NetworkRobot(NetworkRobotOptions options) : options_(std::move(options)) {
  if (const std::string weak = linkTokenProblem(options_.token); !weak.empty()) {
    throw InputError("", "token", weak);
  }
  if (!options_.allow_remote && !isLoopbackHost(options_.host)) {
    throw InputError(
        "", "host",
        "'" + options_.host + "' is not this machine: a remote controller needs allow_remote");
  }
  if (!std::isfinite(options_.motion_time_scale) || options_.motion_time_scale < 0) {
    throw InputError("", "motion_time_scale", "must be a number >= 0");
  }
  connect();
}

NetworkRobot::~NetworkRobot() = default;

std::string NetworkRobot::name() const {
  return "robot link " + options_.host + ":" + std::to_string(options_.port) +
         (robot_name_.empty() ? "" : " (" + robot_name_ + ")");
}

void NetworkRobot::connect() {
  state_known_ = false;
  try {
    link_ = std::make_unique<TcpLine>(
        TcpLine::connect(options_.host, options_.port, options_.connect_timeout));
  } catch (const LinkError& e) {
    link_.reset();
    throw DriverError(std::string("robot link: ") + e.what());
  }
  LinkRequest hello;
  hello.command = options_.observer ? LinkRequest::Command::State : LinkRequest::Command::Hello;
  const LinkReply reply = call(hello, std::chrono::milliseconds(0));
  robot_name_ = reply.robot;
  if (!options_.observer && reply.lease == "taken") {
    // Another client holds the arm: this workstation could read, not execute.
    link_.reset();
    state_known_ = false;
    throw DriverError(
        "robot link: another client holds the arm (the controller's lease); "
        "connect again once it has disconnected");
  }
}

void NetworkRobot::reconnect() { connect(); }

LinkReply NetworkRobot::call(LinkRequest request, std::chrono::milliseconds extra_wait) {
  const char* what = toString(request.command);
  if (!link_ || !link_->isOpen()) {
    state_known_ = false;
    throw DriverError(std::string("robot link is down (") + what +
                      " not sent): the robot's state is unknown; reconnect");
  }
  request.id = next_id_++;
  request.token = options_.token;
  const std::string line = formatLinkRequest(request);  // InputError for NaN: nothing sent
  LinkReply reply;
  try {
    link_->writeLine(line);
    const auto reply_line =
        link_->readLine(kRobotLinkMaxReplyBytes, options_.reply_timeout + extra_wait);
    if (!reply_line) throw LinkError("no reply within the timeout");
    reply = parseLinkReply(*reply_line, "robot link reply");
  } catch (const std::exception& e) {
    // A lost link, a timeout or a garbled reply mid-command: where the arm is now is unknown.
    link_.reset();
    state_known_ = false;
    throw DriverError(std::string("robot link lost during ") + what + ": " + e.what() +
                      "; the robot's state is unknown");
  }
  if (reply.id != request.id) {
    link_.reset();
    state_known_ = false;
    throw DriverError(std::string("robot link: the reply to ") + what + " has id " +
                      std::to_string(reply.id) + ", expected " + std::to_string(request.id) +
                      "; the robot's state is unknown");
  }
  if (!reply.ok) {
    if (reply.error.rfind("unauthorized", 0) == 0) {
      link_.reset();
      state_known_ = false;
    }
    throw DriverError("robot controller refused " + std::string(what) + ": " + reply.error);
  }
  q_ = reply.q;
  opening_ = reply.opening;
  holding_ = reply.holding;
  qdot_ = reply.qdot;
  servo_note_ = reply.servo_note;
  state_known_ = true;
  return reply;
}

void NetworkRobot::moveJoints(const std::vector<Eigen::VectorXd>& path,
                              const std::vector<double>& times) {
  if (path.empty() || times.size() != path.size()) {
    throw DriverError("move_joints: " + std::to_string(path.size()) + " waypoints and " +
                      std::to_string(times.size()) + " times");
  }
  LinkRequest request;
  request.command = LinkRequest::Command::MoveJoints;
  request.path = path;
  request.times = times;
  const double duration = std::max(0.0, times.back() - times.front());
  // Wait for the move itself, and for a controller up to twice as slow as announced.
  const auto wait = std::chrono::milliseconds(
      static_cast<long long>(std::ceil(2000.0 * duration * options_.motion_time_scale)));
  try {
    call(request, wait);
  } catch (const InputError& e) {
    throw DriverError(std::string("move_joints: ") + e.what());
  }
}

void NetworkRobot::setGripper(double opening) {
  LinkRequest request;
  request.command = LinkRequest::Command::Gripper;
  request.opening = opening;
  try {
    call(request, std::chrono::milliseconds(0));
  } catch (const InputError& e) {
    throw DriverError(std::string("gripper: ") + e.what());
  }
}

DepthMap NetworkRobot::acquireDepth() {
  LinkRequest request;
  request.command = LinkRequest::Command::AcquireDepth;
  LinkReply reply = call(request, std::chrono::milliseconds(0));
  if (!reply.depth) throw DriverError("acquire_depth: the controller's reply holds no depth map");
  return std::move(*reply.depth);
}

void NetworkRobot::servoJoints(const Eigen::VectorXd& qdot) {
  LinkRequest request;
  request.command = LinkRequest::Command::Servo;
  request.qdot = qdot;
  try {
    call(request, std::chrono::milliseconds(0));
  } catch (const InputError& e) {
    throw DriverError(std::string("servo: ") + e.what());
  }
}

void NetworkRobot::stopServo() {
  LinkRequest request;
  request.command = LinkRequest::Command::Stop;
  call(request, std::chrono::milliseconds(0));
}

void NetworkRobot::refreshState() {
  LinkRequest request;
  request.command = LinkRequest::Command::State;
  call(request, std::chrono::milliseconds(0));
}

}  // namespace handey
