#include "core/exec/tcp_line.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace handey {
namespace {

std::string errnoText() { return std::strerror(errno); }

// Waits until the socket is ready for `events`; false on timeout.
bool waitFor(int fd, short events, std::chrono::milliseconds timeout) {
  pollfd p{fd, events, 0};
  for (;;) {
    const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (r > 0) return true;
    if (r == 0) return false;
    if (errno != EINTR) throw LinkError("poll failed: " + errnoText());
  }
}

}  // namespace

TcpLine::~TcpLine() { close(); }

TcpLine::TcpLine(TcpLine&& other) noexcept : fd_(other.fd_), buffer_(std::move(other.buffer_)) {
  other.fd_ = -1;
}

TcpLine& TcpLine::operator=(TcpLine&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = other.fd_;
    buffer_ = std::move(other.buffer_);
    other.fd_ = -1;
  }
  return *this;
}

void TcpLine::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  buffer_.clear();
}

TcpLine TcpLine::connect(const std::string& host, int port, std::chrono::milliseconds timeout) {
  if (port < 1 || port > 65535) throw LinkError("port " + std::to_string(port) + " is invalid");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  // "localhost" is this machine's loopback, not whatever a resolver says it is.
  const std::string address = host == "localhost" ? "127.0.0.1" : host;
  addrinfo* found = nullptr;
  if (const int rc = ::getaddrinfo(address.c_str(), std::to_string(port).c_str(), &hints, &found)) {
    throw LinkError("cannot resolve '" + host + "': " + ::gai_strerror(rc));
  }
  std::string last_error = "no address";
  for (addrinfo* a = found; a != nullptr; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last_error = errnoText();
      continue;
    }
    // Non-blocking connect, so an unreachable controller costs `timeout`, not minutes.
    const int flags = ::fcntl(fd, F_GETFL, 0);
    ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc < 0 && errno == EINPROGRESS) {
      if (waitFor(fd, POLLOUT, timeout)) {
        int err = 0;
        socklen_t len = sizeof err;
        ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
        rc = err == 0 ? 0 : -1;
        errno = err;
      } else {
        errno = ETIMEDOUT;
      }
    }
    if (rc == 0) {
      ::fcntl(fd, F_SETFL, flags);
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      ::freeaddrinfo(found);
      return TcpLine(fd);
    }
    last_error = errnoText();
    ::close(fd);
  }
  ::freeaddrinfo(found);
  throw LinkError("cannot connect to " + host + ":" + std::to_string(port) + ": " + last_error);
}

void TcpLine::writeLine(const std::string& line) {
  if (fd_ < 0) throw LinkError("the connection is closed");
  const std::string data = line + "\n";
  std::size_t sent = 0;
  while (sent < data.size()) {
    // MSG_NOSIGNAL: a peer that went away is an error here, not a SIGPIPE that kills us.
    const ssize_t n = ::send(fd_, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw LinkError("the connection was lost while sending: " + errnoText());
    }
    sent += static_cast<std::size_t>(n);
  }
}

std::optional<std::string> TcpLine::readLine(std::size_t max_bytes,
                                             std::chrono::milliseconds timeout) {
  if (fd_ < 0) throw LinkError("the connection is closed");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const std::size_t nl = buffer_.find('\n');
    if (nl != std::string::npos) {
      std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.size() > max_bytes) {
        throw LinkError("a line of " + std::to_string(line.size()) +
                        " bytes is longer than the limit of " + std::to_string(max_bytes));
      }
      return line;
    }
    if (buffer_.size() > max_bytes) {
      throw LinkError("a line longer than the limit of " + std::to_string(max_bytes) + " bytes");
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0 || !waitFor(fd_, POLLIN, left)) return std::nullopt;
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n == 0) throw LinkError("the peer closed the connection");
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      throw LinkError("the connection was lost: " + errnoText());
    }
    buffer_.append(chunk, static_cast<std::size_t>(n));
  }
}

TcpListener::TcpListener(const std::string& host, int port) {
  if (port < 0 || port > 65535) throw LinkError("port " + std::to_string(port) + " is invalid");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* found = nullptr;
  if (const int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found)) {
    throw LinkError("cannot resolve '" + host + "': " + ::gai_strerror(rc));
  }
  std::string last_error = "no address";
  for (addrinfo* a = found; a != nullptr && fd_ < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last_error = errnoText();
      continue;
    }
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, 256) == 0) {
      fd_ = fd;
      // Accepting never blocks: a client that connects and resets before accept() is not a
      // hang (the callers poll first).
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL, 0) | O_NONBLOCK);
      sockaddr_storage bound{};
      socklen_t len = sizeof bound;
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
      port_ = bound.ss_family == AF_INET6
                  ? ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port)
                  : ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
    } else {
      last_error = errnoText();
      ::close(fd);
    }
  }
  ::freeaddrinfo(found);
  if (fd_ < 0) {
    throw LinkError("cannot listen on " + host + ":" + std::to_string(port) + ": " + last_error);
  }
}

TcpListener::~TcpListener() {
  if (fd_ >= 0) ::close(fd_);
}

std::optional<TcpLine> TcpListener::accept(std::chrono::milliseconds timeout) {
  if (!waitFor(fd_, POLLIN, timeout)) return std::nullopt;
  const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) {
    if (errno == EINTR || errno == EAGAIN || errno == ECONNABORTED) return std::nullopt;
    throw LinkError("accept failed: " + errnoText());
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return TcpLine(fd);
}

int TcpListener::acceptWaiting(std::string* peer) {
  sockaddr_storage from{};
  socklen_t len = sizeof from;
  const int fd =
      ::accept4(fd_, reinterpret_cast<sockaddr*>(&from), &len, SOCK_CLOEXEC | SOCK_NONBLOCK);
  if (fd < 0) {
    if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK || errno == ECONNABORTED) {
      return -1;
    }
    throw LinkError("accept failed: " + errnoText());
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  if (peer != nullptr) {
    char text[INET6_ADDRSTRLEN] = "?";
    if (from.ss_family == AF_INET) {
      ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&from)->sin_addr, text, sizeof text);
    } else if (from.ss_family == AF_INET6) {
      ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&from)->sin6_addr, text, sizeof text);
    }
    *peer = text;
  }
  return fd;
}

}  // namespace handey
