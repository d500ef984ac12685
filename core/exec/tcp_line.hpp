#pragma once
// A TCP connection that exchanges newline-terminated lines, with timeouts and a line-length
// limit, for the robot link (POSIX sockets; the workstation runs on Linux). Errors are
// LinkError: the peer went away, a timeout, a refused connection, a line too long.

#include <chrono>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>

namespace handey {

class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class TcpLine {
 public:
  TcpLine() = default;
  explicit TcpLine(int fd) : fd_(fd) {}
  ~TcpLine();
  TcpLine(TcpLine&& other) noexcept;
  TcpLine& operator=(TcpLine&& other) noexcept;
  TcpLine(const TcpLine&) = delete;
  TcpLine& operator=(const TcpLine&) = delete;

  /// Connects to host:port (IPv4 dotted quad or a name). Throws LinkError.
  static TcpLine connect(const std::string& host, int port, std::chrono::milliseconds timeout);

  bool isOpen() const { return fd_ >= 0; }
  void close();
  /// Sends `line` and a newline. Throws LinkError when the peer is gone.
  void writeLine(const std::string& line);
  /// The next line without its newline; nullopt when nothing arrived within `timeout`.
  /// Throws LinkError when the peer closed the connection or the line exceeds `max_bytes`
  /// (the rest of that line is not read: the caller should close).
  std::optional<std::string> readLine(std::size_t max_bytes, std::chrono::milliseconds timeout);

 private:
  int fd_ = -1;
  std::string buffer_;  ///< bytes received after the last line returned
};

/// A listening socket.
class TcpListener {
 public:
  /// Binds host:port (port 0: any free port) and listens. Throws LinkError.
  TcpListener(const std::string& host, int port);
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;

  int port() const { return port_; }
  /// A connection accepted within `timeout`, or nullopt.
  std::optional<TcpLine> accept(std::chrono::milliseconds timeout);
  /// The listening socket, for a caller's poll().
  int fd() const { return fd_; }
  /// A connection that is waiting, without blocking: its socket (non-blocking, close-on-exec,
  /// TCP_NODELAY) and the peer's numeric address in `peer`; -1 when none waits. Throws
  /// LinkError for a failure other than none waiting.
  int acceptWaiting(std::string* peer);

 private:
  int fd_ = -1;
  int port_ = 0;
};

}  // namespace handey
