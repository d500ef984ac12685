#pragma once
// The controller side of the robot link: serves a RobotDriver (in handey-robotd, a simulated
// robot with its own world model) over the line protocol of robot_link.hpp. Loopback only
// unless asked otherwise; every request must carry the shared token.
//
// One thread serves every connection from one poll() loop, so no client can hold up another:
//  * several clients are served at once, but one holds the arm (the lease): the first to say
//    hello or to move. The others may read the state and take depth maps; a move or a gripper
//    command from them is refused, and every ok reply says whose the lease is ("lease":
//    "held", "taken" or "free"). The lease ends when its holder's connection does.
//  * every connection has a handshake timeout (a request with the right token within it), an
//    idle timeout, and a write timeout: replies are sent without blocking, and a client that
//    does not read what it is sent is dropped, not waited for. While a reply waits to be read,
//    no further request of that client is read (a flood of requests fills its own queue).
//  * a wrong token is answered only after a delay, then the connection is closed; beyond a
//    number of wrong tokens per minute from one address, tokens from it are not even compared
//    until the minute has passed (connections that showed the right token before go on).
//  * a move's reply comes when the move is over, as a controller's would; other clients are
//    served meanwhile.
//  * the arm can be jogged: "servo" commands set joint speeds that the controller follows
//    within its limits (SimulatedRobot::servo: acceleration, speed, joint limits, stopping
//    before contact), stepped every 5 ms; with no fresh command within the servo timeout
//    (100 ms), or when the jogging client's connection ends, or on "stop", it brakes to a stop.
//  * stopping (the flag serve() watches) takes at most one poll period (50 ms).

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "core/exec/robot_driver.hpp"

namespace handey {

class TcpListener;

struct RobotServerOptions {
  std::string host = "127.0.0.1";
  int port = 30100;  ///< 0: any free port (see RobotServer::port())
  /// Required; must carry at least kRobotLinkMinTokenBits (linkTokenProblem()).
  std::string token;
  /// Listening on an address that is not this machine's needs this (a real cell's network).
  bool allow_remote = false;
  /// Wall-clock seconds a move takes per second of robot time (0: at once). A move is replied
  /// to when it is over, as a controller would.
  double time_scale = 1.0;
  /// Seconds from connecting to the first request with the right token.
  double handshake_timeout = 5.0;
  /// Seconds without a request before a connection is closed (a move in progress counts as
  /// activity).
  double idle_timeout = 600.0;
  /// Seconds a reply may wait, unread, for the client to take any of it.
  double write_timeout = 5.0;
  /// Seconds after the last servo command before the controller stops a jogged arm by itself
  /// (the deadman); it stops too when the jogging client's connection ends, or on "stop".
  double servo_timeout = 0.1;
  /// Connections served at once; one more is told so and closed.
  int max_clients = 128;
  /// Seconds before a wrong token is answered (and the connection closed).
  double wrong_token_delay = 1.0;
  /// Wrong tokens per minute from one address before its tokens are not compared any more
  /// (until the minute has passed).
  int wrong_tokens_per_minute = 20;
  /// Receives one line per event (client connected, refused request, move done...). No token
  /// ever reaches it.
  std::function<void(const std::string&)> log;
};

class RobotServer {
 public:
  /// Binds the port. Throws InputError for a missing or weak token, a remote address without
  /// allow_remote, a negative time scale or timeout, and LinkError when the port cannot be
  /// bound.
  RobotServer(RobotDriver& robot, RobotServerOptions options);
  ~RobotServer();
  RobotServer(const RobotServer&) = delete;
  RobotServer& operator=(const RobotServer&) = delete;

  /// The port listened on.
  int port() const;
  /// Serves every client until `stop` is raised (checked every 50 ms), then closes them all.
  void serve(const std::atomic<bool>& stop);
  /// The reply line to one request line of a session that holds the lease, at once (a move
  /// is not waited for); sets `close` when the connection must be closed (a wrong token).
  /// Never throws: a bad line gets an error reply naming the field.
  std::string handle(const std::string& line, bool& close);

  /// Connections open now (for tests and the log).
  std::size_t clients() const;

 private:
  struct Impl;
  void log(const std::string& message) const;

  RobotDriver& robot_;
  RobotServerOptions options_;
  std::unique_ptr<TcpListener> listener_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handey
