#pragma once
// The workstation side of the robot link: a RobotDriver that sends the paper's primitives to a
// robot controller (handey-robotd, or a real cell's bridge) over the line protocol of
// robot_link.hpp. When the controller dies or the link drops, the driver stops trusting what
// it knows of the arm (stateKnown() false), so no plan runs on until it has reconnected and
// the operator has approved again.

#include <chrono>
#include <memory>
#include <string>

#include "core/exec/robot_driver.hpp"

namespace handey {

class TcpLine;
struct LinkReply;
struct LinkRequest;

struct NetworkRobotOptions {
  std::string host = "127.0.0.1";
  int port = 30100;
  std::string token;
  /// Connecting to an address that is not this machine needs this.
  bool allow_remote = false;
  std::chrono::milliseconds connect_timeout{2000};
  /// How long a reply may take beyond the move itself.
  std::chrono::milliseconds reply_timeout{5000};
  /// The controller's wall-clock seconds per robot second of a move (to know how long to
  /// wait for a move's reply; a slower controller is waited for up to twice that).
  double motion_time_scale = 1.0;
  /// Watch only (a monitor): the connection asks for the state instead of saying hello, so it
  /// never takes the controller's lease, and connects while another client holds the arm.
  bool observer = false;
};

class NetworkRobot : public RobotDriver {
 public:
  /// Connects and says hello. Throws InputError for bad options (no token, a remote host
  /// without allow_remote) and DriverError when the controller cannot be reached or refuses.
  explicit NetworkRobot(NetworkRobotOptions options);
  ~NetworkRobot() override;

  std::string name() const override;
  void moveJoints(const std::vector<Eigen::VectorXd>& path,
                  const std::vector<double>& times) override;
  void setGripper(double opening) override;
  DepthMap acquireDepth() override;
  /// The joints and opening of the controller's last reply.
  Eigen::VectorXd currentJoints() const override { return q_; }
  double currentOpening() const override { return opening_; }
  /// As the controller last reported it (nothing from a controller that does not say).
  std::optional<bool> holding() const override { return holding_; }
  bool stateKnown() const override { return state_known_; }
  /// Connects again and queries the state. Throws DriverError when it cannot.
  void reconnect();

  // --- jogging (velocity servoing on the controller) ---
  /// Sends the joint speeds `qdot` (rad/s) for the controller to follow until the next
  /// command; it stops the arm by itself when none comes within its servo timeout (send at
  /// 50 Hz or more). The reply's state (joints, speeds, why the arm does not follow) is kept.
  /// Throws DriverError when the controller refuses or the link is lost.
  void servoJoints(const Eigen::VectorXd& qdot);
  /// Asks the controller to stop the jog now (it brakes within its limits).
  void stopServo();
  /// Reads the controller's state now (joints, opening, servo speeds and note).
  void refreshState();
  /// The joint speeds and the servo note of the controller's last reply (see LinkReply).
  const Eigen::VectorXd& reportedVelocity() const { return qdot_; }
  const std::string& servoNote() const { return servo_note_; }

 private:
  LinkReply call(LinkRequest request, std::chrono::milliseconds extra_wait);
  void connect();

  NetworkRobotOptions options_;
  std::unique_ptr<TcpLine> link_;
  std::string robot_name_;
  Eigen::VectorXd q_;
  double opening_ = 0.0;
  std::optional<bool> holding_;
  Eigen::VectorXd qdot_;
  std::string servo_note_;
  bool state_known_ = false;
  long long next_id_ = 1;
};

}  // namespace handey
