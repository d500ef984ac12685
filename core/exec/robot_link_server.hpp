#pragma once
// The controller side of the robot link: serves a RobotDriver (in handey-robotd, a simulated
// robot with its own world model) over the line protocol of robot_link.hpp, one client at a
// time. Loopback only unless asked otherwise; every request must carry the shared token.

#include <atomic>
#include <functional>
#include <memory>
#include <string>

#include "core/exec/robot_driver.hpp"

namespace handey {

class TcpListener;

struct RobotServerOptions {
  std::string host = "127.0.0.1";
  int port = 30100;  ///< 0: any free port (see RobotServer::port())
  std::string token;  ///< required, at least 8 characters
  /// Listening on an address that is not this machine's needs this (a real cell's network).
  bool allow_remote = false;
  /// Wall-clock seconds a move takes per second of robot time (0: at once). A move is replied
  /// to when it is over, as a controller would.
  double time_scale = 1.0;
  /// Receives one line per event (client connected, refused request, move done...).
  std::function<void(const std::string&)> log;
};

class RobotServer {
 public:
  /// Binds the port. Throws InputError for a missing or short token, a remote address without
  /// allow_remote or a negative time scale, and LinkError when the port cannot be bound.
  RobotServer(RobotDriver& robot, RobotServerOptions options);
  ~RobotServer();
  RobotServer(const RobotServer&) = delete;
  RobotServer& operator=(const RobotServer&) = delete;

  /// The port listened on.
  int port() const;
  /// Accepts clients one after another and answers their requests until `stop` is raised
  /// (checked every 50 ms, also during a move).
  void serve(const std::atomic<bool>& stop);
  /// The reply line to one request line; sets `close` when the connection must be closed
  /// (a wrong token). Never throws: a bad line gets an error reply naming the field.
  std::string handle(const std::string& line, bool& close, const std::atomic<bool>* stop = nullptr);

 private:
  void log(const std::string& message) const;

  RobotDriver& robot_;
  RobotServerOptions options_;
  std::unique_ptr<TcpListener> listener_;
};

}  // namespace handey
