#pragma once
// The robot link's line protocol: one JSON object per line over TCP, a
// request from the workstation and one reply from the robot controller, for the paper's
// primitives (MOVE-JOINT TO, gripper, acquire a depth map) and a state query. Every request
// carries the shared token. README "Robot link" documents the messages.
//
// Parsing is strict (unknown keys, wrong types, NaN, oversized arrays are refused with the
// field named) because a malformed line must never move an arm.

#include <Eigen/Core>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/perception/depth_map.hpp"

namespace handey {

/// The protocol's name and version, sent in every reply to "hello".
inline constexpr const char* kRobotLinkProtocol = "handey-link/1";
/// The default TCP port of handey-robotd.
inline constexpr int kRobotLinkDefaultPort = 30100;
/// A request line longer than this is refused before it is parsed.
inline constexpr std::size_t kRobotLinkMaxRequestBytes = std::size_t{1} << 20;
/// A reply line (a depth map is the largest) longer than this is refused.
inline constexpr std::size_t kRobotLinkMaxReplyBytes = std::size_t{64} << 20;
/// A move's waypoint times (s from its start) at most this: a longer move is refused, not
/// answered at once or waited for for ever.
inline constexpr double kRobotLinkMaxMoveSeconds = 3600.0;
/// At most this many waypoints in one move.
inline constexpr std::size_t kRobotLinkMaxWaypoints = 100000;
/// A servo command's joint speeds are at most this (rad/s): a bigger one is refused as
/// malformed (the controller clamps to its own, lower, limits).
inline constexpr double kRobotLinkMaxServoSpeed = 10.0;
/// A shared token must carry at least this many bits (linkTokenProblem()).
inline constexpr int kRobotLinkMinTokenBits = 128;

struct LinkRequest {
  enum class Command {
    Hello,         ///< opens a session: the reply names the robot and its state
    State,         ///< joints and opening now
    MoveJoints,    ///< follow `path` with waypoint k at `times[k]` s; the reply comes at the end
    Gripper,       ///< open or close to `opening` (m)
    AcquireDepth,  ///< one depth map of the range finder
    /// Velocity servoing (a jog): follow the joint speeds `qdot` (rad/s) until the next servo
    /// command; with none within the controller's servo timeout the arm stops by itself.
    Servo,
    Stop,  ///< stop servoing now (decelerating within the limits)
  };
  long long id = 0;  ///< echoed in the reply
  std::string token;
  Command command = Command::State;
  std::vector<Eigen::VectorXd> path;  ///< MoveJoints
  std::vector<double> times;          ///< MoveJoints
  double opening = 0.0;               ///< Gripper
  Eigen::VectorXd qdot;               ///< Servo: joint speeds (rad/s)
};

/// "hello", "state", "move_joints", "gripper", "acquire_depth", "servo", "stop".
const char* toString(LinkRequest::Command command);

struct LinkReply {
  long long id = 0;
  bool ok = false;
  std::string error;     ///< why not ok
  std::string robot;     ///< Hello: the robot's name
  Eigen::VectorXd q;     ///< the joints after the command (every ok reply)
  double opening = 0.0;  ///< the opening after the command (every ok reply)
  /// Whether the gripper holds something (ok replies of a controller that can tell).
  std::optional<bool> holding;
  std::optional<DepthMap> depth;  ///< AcquireDepth
  /// Whose the arm is (ok replies of a controller that serves several clients): "held" (this
  /// connection's: it may move), "taken" (another client's: this one may read the state and
  /// take depth maps), "free"; empty when the controller does not say.
  std::string lease;
  /// Servo, Stop and State replies of a controller that servos: the joint speeds now (rad/s),
  /// and why the arm does not follow the last command ("" when it does: a speed clamped,
  /// braking before a joint limit or before contact, stopped for want of a fresh command).
  Eigen::VectorXd qdot;
  std::string servo_note;
};

/// One line of text (no newline) for a request / a reply. Throws InputError for a non-finite
/// number (nothing NaN goes on the wire).
std::string formatLinkRequest(const LinkRequest& request);
std::string formatLinkReply(const LinkReply& reply);

/// Parses one line (without its newline). Throws InputError(source, field, message) for
/// malformed JSON, an unknown command or key, a missing or mistyped field, a non-finite or
/// out-of-range number, a path whose waypoints differ in size, times that are not one per
/// waypoint, or a line longer than the limit.
LinkRequest parseLinkRequest(const std::string& line, const std::string& source = "robot link");
LinkReply parseLinkReply(const std::string& line, const std::string& source = "robot link");

/// True for an address that names this machine (127.0.0.0/8, ::1, "localhost").
bool isLoopbackHost(const std::string& host);

/// Why `token` is too weak for the link, or "" when it is not: an estimate of its bits from
/// its length and the classes of characters it uses (lower case, upper case, digits, others:
/// log2 of their total size per character), which must reach kRobotLinkMinTokenBits, and at
/// least 8 distinct characters. newLinkToken() makes one that passes.
std::string linkTokenProblem(const std::string& token);

/// A new token from the system's random source: 256 bits as 43 characters of base64url.
/// Throws LinkError when no random source can be read.
std::string newLinkToken();

/// The shared token: the first line of `path`, trailing white space dropped. Throws
/// InputError(path, field, ...) when the file cannot be read or the line is empty.
std::string readLinkToken(const std::string& path, const std::string& field = "--token-file");

/// "HOST:PORT" (the last colon splits, so "[::1]:30100" and "::1:30100" work) into its host and
/// port. Throws InputError("", field, ...) naming the text when either part is missing or the
/// port is not an integer in 1..65535.
std::pair<std::string, int> parseRobotAddress(const std::string& text,
                                              const std::string& field = "--robot");

}  // namespace handey
